"""Command ``trunkdyn angles``: the thorax relative to the pelvis of one recording, as CSV.

A check of what the stability pipeline reads from a file of another lab: the recording
is read as the pipeline reads it (:func:`trunkdyn.segments.read_recording`: ROTATION
segments, sensor markers or Plug-in Gait/ISB markers, ends trimmed, short gaps filled) and
the angles of the thorax in the pelvis frame (:func:`trunkdyn.kinematics.trunk_angles`)
are written unfiltered, one row per frame, with ``#`` comment lines first that say what
was read:

.. code-block:: text

    # trunkdyn angles: thorax relative to pelvis, Z-Y'-X'' (flexion, lateral bend, axial rotation), deg
    # ...
    time_s,flexion_deg,lateral_bend_deg,axial_rotation_deg
    2.480000,-2.331...,...
"""

from __future__ import annotations

import json

import numpy as np

from .. import __version__
from .. import kinematics as kin
from ..config import DEFAULTS, Preprocess
from ..io import write_text_atomic
from ..segments import read_recording

__all__ = ["COLUMNS", "angles", "angles_summary"]

#: The CSV columns.
COLUMNS = ("time_s", "flexion_deg", "lateral_bend_deg", "axial_rotation_deg")
#: Sign conventions written with the angles.
CONVENTION = ("thorax relative to pelvis, Z-Y'-X'' Euler angles of the thorax in the pelvis "
              "frame: flexion about the medio-lateral axis (forward positive), lateral bend "
              "(to the right positive), axial rotation (to the left positive)")


def angles_summary(ds, values: np.ndarray) -> dict:
    """JSON summary: frames, rate, what was read and which labels, trimming and gaps."""
    a = ds.attrs
    gaps = json.loads(a.get("gap_frames", "[]"))
    return {
        "source": str(a.get("source", "")), "synthetic": bool(a.get("synthetic", 0)),
        "format": a.get("format", ""), "frames": int(values.shape[0]),
        "rate_hz": float(a["sampling_rate_hz"]),
        "start_s": float(ds["time"].values[0]), "end_s": float(ds["time"].values[-1]),
        "content": a.get("c3d_content", a.get("format", "")),
        "thorax": a.get("thorax_definition", "sensor T10"),
        "pelvis": a.get("pelvis_definition", "sensor S1"),
        "labels": json.loads(a.get("labels_used", "{}")),
        "frames_trimmed": {"start": int(a.get("frames_trimmed_start", 0)),
                           "end": int(a.get("frames_trimmed_end", 0))},
        "gaps_filled": len(gaps), "gap_frames": gaps,
        "rigid_outlier_frames": json.loads(a.get("rigid_outlier_frames", "[]")),
        "mean_deg": {c: float(v) for c, v in zip(COLUMNS[1:], values.mean(axis=0))},
        "range_deg": {c: float(v) for c, v in zip(COLUMNS[1:], np.ptp(values, axis=0))},
        "convention": CONVENTION,
    }


def angles(path, out_csv=None, *, markers=None, fs: float | None = None,
           preprocess: Preprocess = DEFAULTS.preprocess) -> tuple[dict, np.ndarray, np.ndarray]:
    """Read ``path`` and compute the trunk angles; write the CSV if ``out_csv``.

    Returns ``(summary, time_s, angles_deg)``.
    """
    ds = read_recording(path, markers=markers, fs=fs, max_gap_s=preprocess.max_gap_s,
                        rigid_tolerance_mm=preprocess.rigid_tolerance_mm)
    values = np.degrees(kin.trunk_angles(ds))
    time = ds["time"].values
    summ = angles_summary(ds, values)
    if out_csv is not None:
        head = [f"# trunkdyn {__version__} angles of {summ['source']}"
                + (" (SYNTHETIC)" if summ["synthetic"] else ""),
                f"# {CONVENTION}; deg, unfiltered",
                f"# read: {summ['content']}; thorax: {summ['thorax']}; pelvis: {summ['pelvis']}",
                f"# frames: {summ['frames']} at {summ['rate_hz']:g} Hz; trimmed "
                f"{summ['frames_trimmed']['start']} at the start and "
                f"{summ['frames_trimmed']['end']} at the end; gaps filled "
                f"{summ['gaps_filled']} {json.dumps(summ['gap_frames'])}",
                ",".join(COLUMNS)]
        rows = [f"{t:.6f},{v[0]:.6f},{v[1]:.6f},{v[2]:.6f}" for t, v in zip(time, values)]
        write_text_atomic(out_csv, "\n".join(head + rows) + "\n")
        summ["out"] = str(out_csv)
    return summ, time, values
