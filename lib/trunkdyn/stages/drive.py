"""Command ``trunkdyn cycle``: a movement's drive for the trunk model (:mod:`trunkdyn.drive`)
from a C3D recording or OpenSim coordinates, as a drive CSV (:mod:`trunkdyn.io.drive`) and a
JSON summary."""

from __future__ import annotations

import json
import os

import numpy as np

from ..config import DEFAULTS, Preprocess
from ..errors import InputError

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
    from .. import drive as dr
    from ..io.drive import write_drive_file

    suffix = os.path.splitext(str(path))[1].lower()
    if suffix == ".c3d":
        from ..io import read_c3d
        from ..segments import read_marker_map

        if l5s1_offset_m is not None:
            raise InputError("--l5s1-offset-m applies to OpenSim coordinates only (a C3D "
                             "file's lumbar joint centre comes from its pelvis markers)")
        if sex not in ("male", "female"):
            raise InputError(f"sex must be male or female, got {sex!r}")
        mapping = (read_marker_map(markers) if isinstance(markers, (str, os.PathLike))
                   else markers)
        ds = dr.recording_drive(read_c3d(path),
                                standing=None if standing is None else read_c3d(standing),
                                markers=mapping, fs=fs, max_gap_s=preprocess.max_gap_s,
                                rigid_tolerance_mm=preprocess.rigid_tolerance_mm,
                                cutoff_hz=cutoff_hz, sex=sex)
    elif suffix in (".mot", ".sto"):
        from ..io.opensim import read_storage

        for given, what in ((standing, "--standing"), (markers, "--markers"), (fs, "--fs")):
            if given is not None:
                raise InputError(f"{what} applies to C3D recordings, not to OpenSim "
                                 "coordinates", source=str(path))
        offset = dr.GAIT_BACK_OFFSET_M if l5s1_offset_m is None else tuple(l5s1_offset_m)
        ds = dr.mot_drive(read_storage(path), source=str(path), l5s1_offset_m=offset,
                          cutoff_hz=cutoff_hz)
    else:
        raise InputError(f"a drive is made from a .c3d recording or OpenSim coordinates "
                         f"(.mot, .sto); got a {suffix or 'file without a suffix'}",
                         source=str(path))
    summ = drive_summary(ds)
    if out is not None:
        write_drive_file(ds, out)
        summ["out"] = str(out)
    return summ, ds
