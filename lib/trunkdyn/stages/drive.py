"""Command ``trunkdyn cycle``: a movement's drive for the trunk model (:mod:`trunkdyn.drive`)
from a C3D recording or OpenSim coordinates, as a drive CSV (:mod:`trunkdyn.io.drive`) and a
JSON summary."""

from __future__ import annotations

import json

import numpy as np

from ..config import DEFAULTS, Preprocess

__all__ = ["cycle", "drive_summary"]


def drive_summary(ds) -> dict:
    """JSON summary of a drive: frames, rate, ranges (deg, m), what was read."""
    a = ds.attrs
    t = ds["time"].values
    deg = {v: ds[v].values * 180.0 / np.pi for v in ("pelvis_angle", "trunk_angle",
                                                      "lumbar_angle")}
    out = {"source": str(a.get("source", "")), "synthetic": bool(int(a.get("synthetic", 0))),
           "format": a.get("format", ""), "frames": int(t.size),
           "rate_hz": float(a["sampling_rate_hz"]), "start_s": float(t[0]), "end_s": float(t[-1]),
           "reference_posture": a.get("reference_posture", ""),
           "lumbar_rule": a.get("lumbar_rule", ""), "hands": a.get("hands", ""),
           "range_deg": {k.removesuffix("_angle"): [float(v.min()), float(v.max())]
                         for k, v in deg.items()},
           "pelvis_range_m": {k: [float(ds[k].min()), float(ds[k].max())]
                              for k in ("pelvis_y", "pelvis_z")}}
    if "hand_y" in ds:
        out["hand_range_m"] = {k: [float(ds[k].min()), float(ds[k].max())]
                               for k in ("hand_y", "hand_z")}
    for key in ("gaps_filled",):
        if key in a:
            out[key] = int(a[key])
    for key in ("gap_frames", "rigid_outlier_frames"):
        if key in a:
            out[key] = json.loads(a[key])
    return out


def cycle(path, out=None, *, standing=None, markers=None, fs: float | None = None,
          preprocess: Preprocess = DEFAULTS.preprocess, cutoff_hz: float | None = 6.0,
          sex: str = "male", l5s1_offset_m=None) -> tuple[dict, object]:
    """The drive of ``path`` (``.c3d``, or OpenSim's ``.mot``/``.sto``), written to ``out``
    (CSV, atomically) if given. Returns ``(summary, Dataset)``."""
    from ..drive import drive_of
    from ..io.drive import write_drive_file

    ds = drive_of(path, standing=standing, markers=markers, fs=fs,
                  max_gap_s=preprocess.max_gap_s,
                  rigid_tolerance_mm=preprocess.rigid_tolerance_mm, cutoff_hz=cutoff_hz,
                  sex=sex, l5s1_offset_m=l5s1_offset_m)
    summ = drive_summary(ds)
    if out is not None:
        write_drive_file(ds, out)
        summ["out"] = str(out)
    return summ, ds
