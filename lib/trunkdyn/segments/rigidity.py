"""Marker quality: the frames in which a rigid cluster of markers is not rigid.

The markers that define one segment — the thorax's C7, T10 (or T8), CLAV, STRN; the
pelvis's ASIS and PSIS (or SACR); a sensor's origin and arm markers — keep their mutual
distances up to skin and soft-tissue motion. A frame in which one of those distances is
further from its median over the recording than a tolerance (``preprocess.
rigid_tolerance_mm``) holds a gross error — a swapped label, a reconstruction ghost, a
damaged file — and the segment's orientation in it cannot be trusted. :func:`drop_outliers`
removes such frames from every marker of the cluster, so that they become gaps, filled up
to ``preprocess.max_gap_s`` like missing samples or else an input error naming the frames
(:mod:`trunkdyn.segments.gaps`).
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["UNIT_MM", "outlier_frames", "drop_outliers"]

#: Millimetres per unit of C3D's ``POINT:UNITS``.
UNIT_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0}


def outlier_frames(points: dict, tolerance_mm: float, unit_mm: float = 1.0) -> np.ndarray:
    """Frames (bool, shape (n,)) in which a distance between two markers of ``points``
    (role → (n, 3) positions, NaN where missing, in units of ``unit_mm`` mm) is more than
    ``tolerance_mm`` from that distance's median over the frames where both are present."""
    roles = list(points)
    n = next(iter(points.values())).shape[0]
    bad = np.zeros(n, bool)
    for a, b in itertools.combinations(roles, 2):
        d = np.linalg.norm(points[a] - points[b], axis=1) * unit_mm
        ok = np.isfinite(d)
        if ok.sum() < 3:
            continue
        bad |= ok & (np.abs(d - np.median(d[ok])) > tolerance_mm)
    return bad


def drop_outliers(channels: dict, clusters: dict, tolerance_mm: float, unit_mm: float,
                  frame_number) -> tuple[dict, list]:
    """``channels`` (role → (n, 3)) with the frames of :func:`outlier_frames` of each
    cluster (name → roles) set to NaN in every marker of that cluster, and the report
    ``[[cluster, first frame, last frame], ...]`` of those frames (runs of consecutive
    frames, numbered by ``frame_number``)."""
    from .gaps import gap_runs

    out = dict(channels)
    report = []
    for name, roles in clusters.items():
        bad = outlier_frames({r: channels[r] for r in roles}, tolerance_mm, unit_mm)
        if not bad.any():
            continue
        for r in roles:
            out[r] = np.where(bad[:, None], np.nan, channels[r])
        report += [[name, frame_number(a), frame_number(b)] for a, b in gap_runs(~bad)]
    return out, report
