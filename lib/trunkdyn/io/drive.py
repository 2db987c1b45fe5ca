"""Drive files: the prescribed motion of a movement, as CSV (time, pelvis, trunk, hands).

A drive is what a measured movement gives the trunk model beyond Chapter 5's two angles:
the pelvis's sagittal tilt and the position of the lumbar joint centre (L5/S1) in the lab,
the trunk (thorax) and lumbar angles relative to the pelvis, and, where the recording has
them, the position of the hands. :mod:`trunkdyn.drive` makes one from a recording or from
OpenSim's coordinates; :func:`write_drive_file` writes it, :func:`read_drive_file` reads and
validates one. Units are SI inside (rad, m, s); the file says its units in the header.

Columns (:data:`COLUMNS`; any order, each with a unit suffix):

=============  ========  =======================================================================
column         units     meaning
=============  ========  =======================================================================
time           s, ms     sample time
pelvis         deg, rad  forward tilt of the pelvis from the reference posture (standing)
pelvis_y       m, mm     lumbar joint centre, forwards in the sagittal plane (from its first sample)
pelvis_z       m, mm     lumbar joint centre, upwards (height in the lab)
trunk          deg, rad  thorax flexion relative to the pelvis, from the reference posture
lumbar         deg, rad  lumbar flexion (L1 relative to the pelvis), from the reference posture
hand_y         m, mm     midpoint of the hands, forwards, same origin as ``pelvis_y`` (optional)
hand_z         m, mm     midpoint of the hands, upwards (optional; both hand columns or neither)
com_<seg>_y    m, mm     centre of mass of a body of prescribed motion, forwards (optional)
com_<seg>_z    m, mm     the same, upwards; <seg> head, upper_arm, forearm, hand (the arms' the
                         midpoint of both sides): all eight columns or none
=============  ========  =======================================================================
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
import xarray as xr

from ..errors import InputError
from .angles import (LUMBAR_RANGE_DEG, MIN_SAMPLES, TRUNK_RANGE_DEG, _check_range,
                     _check_time, comment_table, number_cell)
from .atomic import atomic_path

__all__ = ["COLUMNS", "REQUIRED", "SEGMENTS", "PELVIS_RANGE_DEG", "drive_dataset",
           "read_drive_file", "write_drive_file"]

#: Every column, its quantity kind and its variable in the Dataset.
COLUMNS = {"time": ("time", "time"), "pelvis": ("angle", "pelvis_angle"),
           "pelvis_y": ("length", "pelvis_y"), "pelvis_z": ("length", "pelvis_z"),
           "trunk": ("angle", "trunk_angle"), "lumbar": ("angle", "lumbar_angle"),
           "hand_y": ("length", "hand_y"), "hand_z": ("length", "hand_z")}
#: The optional centres of mass of head and arms (bodies of prescribed motion): segment →
#: the two columns (forwards, upwards).
SEGMENTS = {seg: (f"com_{seg}_y", f"com_{seg}_z")
            for seg in ("head", "upper_arm", "forearm", "hand")}
for _seg, _cols in SEGMENTS.items():
    COLUMNS |= {c: ("length", c) for c in _cols}
#: The columns a drive must have.
REQUIRED = ("time", "pelvis", "pelvis_y", "pelvis_z", "trunk", "lumbar")
#: Accepted forward tilt of the pelvis from standing, degrees. A project choice, like
#: :data:`trunkdyn.io.angles.TRUNK_RANGE_DEG`: a stoop lift tilts the pelvis about 60°
#: forwards (Millard et al. 2017's lift: 10° → 70° against the lab's vertical); 110° allows
#: touching the floor, −45° leaning back; a value beyond is a sign or unit error.
PELVIS_RANGE_DEG: tuple[float, float] = (-45.0, 110.0)

_UNITS = {"time": {"s": 1.0, "ms": 1e-3}, "angle": {"deg": math.pi / 180.0, "rad": 1.0},
          "length": {"m": 1.0, "mm": 1e-3}}
_COLUMN = re.compile(r"^(time|pelvis_y|pelvis_z|pelvis|trunk|lumbar|hand_y|hand_z"
                     r"|com_(?:head|upper_arm|forearm|hand)_[yz])_([a-z]+)$")
HEADER = ("time_s,pelvis_deg,pelvis_y_m,pelvis_z_m,trunk_deg,lumbar_deg[,hand_y_m,hand_z_m]"
          "[,com_head_y_m,com_head_z_m,…,com_hand_z_m]")


def drive_dataset(time_s, *, pelvis_rad, pelvis_y_m, pelvis_z_m, trunk_rad, lumbar_rad,
                  hand_y_m=None, hand_z_m=None, source: str = "", synthetic: int = 0,
                  **attrs) -> xr.Dataset:
    """The Dataset of a drive (dimension ``time``; no validation).

    Variables ``pelvis_angle``, ``trunk_angle``, ``lumbar_angle`` (rad), ``pelvis_y``,
    ``pelvis_z`` and, when given, ``hand_y``, ``hand_z`` (m) and the centres of mass of
    :data:`SEGMENTS` (keyword ``com_head_y_m`` … ``com_hand_z_m``, variables without the
    unit: all eight or none); attrs ``source``, ``synthetic`` and the other ``attrs``."""
    centres = {c: attrs.pop(f"{c}_m") for cols in SEGMENTS.values() for c in cols
               if f"{c}_m" in attrs}
    if centres and len(centres) != 2 * len(SEGMENTS):
        raise InputError(f"a drive has the centres of mass of every body of prescribed motion "
                         f"({', '.join(SEGMENTS)}: eight columns) or none, got "
                         f"{', '.join(sorted(centres))}", source=source)
    t = np.asarray(time_s, float)
    data = {"pelvis_angle": (pelvis_rad, "rad", "forward tilt of the pelvis from the "
                                                "reference posture"),
            "pelvis_y": (pelvis_y_m, "m", "lumbar joint centre, forwards from its first sample"),
            "pelvis_z": (pelvis_z_m, "m", "lumbar joint centre, upwards"),
            "trunk_angle": (trunk_rad, "rad", "thorax flexion relative to the pelvis"),
            "lumbar_angle": (lumbar_rad, "rad", "lumbar flexion relative to the pelvis")}
    if (hand_y_m is None) != (hand_z_m is None):
        raise InputError("a drive has both hand coordinates or neither", source=source)
    if hand_y_m is not None:
        data |= {"hand_y": (hand_y_m, "m", "midpoint of the hands, forwards"),
                 "hand_z": (hand_z_m, "m", "midpoint of the hands, upwards")}
    for seg, (cy, cz) in SEGMENTS.items():
        if cy in centres:
            data |= {cy: (centres[cy], "m", f"centre of mass of the {seg.replace('_', ' ')}, "
                                            "forwards"),
                     cz: (centres[cz], "m", f"centre of mass of the {seg.replace('_', ' ')}, "
                                            "upwards")}
    ds = xr.Dataset({k: ("time", np.asarray(v, float), {"units": u, "long_name": d})
                     for k, (v, u, d) in data.items()},
                    coords={"time": ("time", t, {"units": "s"})})
    ds.attrs = {"source": source, "synthetic": int(synthetic), **attrs}
    return ds


def _parse_header(cells, source, lineno):
    where = f"line {lineno}"
    found = {}
    for col, raw in enumerate(cells):
        name = raw.strip().lower()
        m = _COLUMN.match(name)
        if not m:
            raise InputError(f"unknown column {raw.strip()!r} (column {col + 1}); expected "
                             f"the header {HEADER}", source=source, where=where)
        qty, unit = m.groups()
        units = _UNITS[COLUMNS[qty][0]]
        if unit not in units:
            raise InputError(f"column {raw.strip()!r} (column {col + 1}) has unknown unit "
                             f"{unit!r} (use {' or '.join('_' + u for u in units)})",
                             source=source, where=where)
        if qty in found:
            raise InputError(f"column {qty!r} appears twice (column {col + 1})",
                             source=source, where=where)
        found[qty] = (col, units[unit])
    missing = [q for q in REQUIRED if q not in found]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}; expected the header "
                         f"{HEADER}", source=source, where=where)
    if ("hand_y" in found) != ("hand_z" in found):
        raise InputError("has one hand column; give hand_y and hand_z or neither",
                         source=source, where=where)
    segs = [c for cols in SEGMENTS.values() for c in cols]
    have = [c for c in segs if c in found]
    if have and len(have) != len(segs):
        raise InputError(f"has {len(have)} of the {len(segs)} centre-of-mass columns; give "
                         f"all of {', '.join(segs)} or none", source=source, where=where)
    return found


def read_drive_file(path: str | os.PathLike) -> xr.Dataset:
    """Read and validate a drive CSV (module docstring).

    ``#`` lines are comments; ``# key: value`` lines before the header become attributes
    (``synthetic`` as int). Raises :class:`InputError` naming the line and column for an
    unknown or missing column or unit, a cell that is not a finite number, a row of the
    wrong length, time not increasing or not uniformly sampled, fewer than
    :data:`~trunkdyn.io.angles.MIN_SAMPLES` samples, or an angle outside its range
    (:data:`PELVIS_RANGE_DEG`, :data:`~trunkdyn.io.angles.TRUNK_RANGE_DEG`,
    :data:`~trunkdyn.io.angles.LUMBAR_RANGE_DEG`).
    """
    from .validate import read_text_file

    source = str(path)
    text = read_text_file(path, "a drive file")
    attrs, lines = comment_table(text)
    columns, rows, linenos = None, [], []
    for lineno, cells in lines:
        if columns is None:
            columns, ncol = _parse_header(cells, source, lineno), len(cells)
            continue
        if len(cells) != ncol:
            raise InputError(f"has {len(cells)} cells, the header has {ncol}", source=source,
                             where=f"line {lineno}")
        row = {}
        for qty, (col, factor) in columns.items():
            v = number_cell(cells[col], qty, source, lineno, col)
            row[qty] = v * factor
        rows.append(row)
        linenos.append(lineno)
    if columns is None:
        raise InputError(f"has no header line; expected {HEADER}", source=source)
    if len(rows) < MIN_SAMPLES:
        raise InputError(f"has {len(rows)} samples, at least {MIN_SAMPLES} are needed",
                         source=source)
    v = {q: np.array([r[q] for r in rows]) for q in columns}
    _check_time(v["time"], linenos, source)
    _check_range(v["pelvis"], PELVIS_RANGE_DEG, "pelvis", linenos, source)
    _check_range(v["trunk"], TRUNK_RANGE_DEG, "trunk", linenos, source)
    _check_range(v["lumbar"], LUMBAR_RANGE_DEG, "lumbar", linenos, source)
    attrs.pop("source", None)
    synthetic = attrs.pop("synthetic", "0")
    return drive_dataset(v["time"], pelvis_rad=v["pelvis"], pelvis_y_m=v["pelvis_y"],
                         pelvis_z_m=v["pelvis_z"], trunk_rad=v["trunk"],
                         lumbar_rad=v["lumbar"], hand_y_m=v.get("hand_y"),
                         hand_z_m=v.get("hand_z"), source=source,
                         **{f"{c}_m": v[c] for cols in SEGMENTS.values() for c in cols if c in v},
                         synthetic=int(synthetic) if synthetic.isdigit() else 0, **attrs)


def write_drive_file(ds: xr.Dataset, path: str | os.PathLike) -> None:
    """Write a drive Dataset as CSV (degrees, metres, seconds; ``repr`` digits, so a
    write–read round trip gives the values back to the rounding of the degree conversion),
    attributes as ``# key: value`` lines first, atomically."""
    deg = 180.0 / math.pi
    cols = [("time_s", ds["time"].values, 1.0), ("pelvis_deg", ds["pelvis_angle"].values, deg),
            ("pelvis_y_m", ds["pelvis_y"].values, 1.0), ("pelvis_z_m", ds["pelvis_z"].values, 1.0),
            ("trunk_deg", ds["trunk_angle"].values, deg),
            ("lumbar_deg", ds["lumbar_angle"].values, deg)]
    if "hand_y" in ds:
        cols += [("hand_y_m", ds["hand_y"].values, 1.0), ("hand_z_m", ds["hand_z"].values, 1.0)]
    cols += [(f"{c}_m", ds[c].values, 1.0) for pair in SEGMENTS.values() for c in pair
             if c in ds]
    lines = []
    if int(ds.attrs.get("synthetic", 0)) == 1:
        lines.append("# SYNTHETIC DATA - not a measurement")
    lines += [f"# {k}: {str(v).replace(chr(10), ' ')}" for k, v in ds.attrs.items()
              if k != "source"]
    lines.append(",".join(c for c, _, _ in cols))
    data = np.column_stack([np.asarray(v, float) * f for _, v, f in cols])
    lines += [",".join(repr(x) for x in row) for row in data.tolist()]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
