"""The angle files of the trunk model: time, trunk (thorax) angle and lumbar angle as CSV.

A lab gives the model its measured cycle as such a file (Chapter 5, "Kinematics": two
sagittal angles over time); the SYNTHETIC cycles are written in the same format.
:func:`read_angle_file` reads and validates one (units from the header, ``# key: value``
comments as attributes), :func:`write_angle_file` writes one atomically, and
:func:`angle_dataset` is the Dataset both use. Units are SI inside: radians, seconds.
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
import xarray as xr

from ..errors import InputError
from .atomic import atomic_path

__all__ = ["TRUNK_RANGE_DEG", "LUMBAR_RANGE_DEG", "MIN_SAMPLES", "TIME_TOLERANCE",
           "EXPECTED_HEADER", "read_angle_file", "write_angle_file", "angle_dataset"]

#: Physiological range accepted for the trunk (thorax) flexion angle, degrees. A project
#: choice, not from the dissertation: it holds every Table 6.2 value (0.68° … 73.24°) with
#: a wide margin, allows extension up to 30° and full forward bending (hip plus spine) up
#: to 120°, and rejects sign errors and degrees written into a ``_rad`` column.
TRUNK_RANGE_DEG: tuple[float, float] = (-30.0, 120.0)

#: Physiological range accepted for the lumbar angle, degrees (project choice, as for
#: :data:`TRUNK_RANGE_DEG`: Table 6.2 spans 3.68° … 72.42°; the lumbar spine alone flexes
#: less than the trunk, hence 90°).
LUMBAR_RANGE_DEG: tuple[float, float] = (-30.0, 90.0)

#: Fewest samples :func:`read_angle_file` accepts: eq. 5.2 needs 3, a periodic cubic spline
#: 4; 10 is a floor below which one flexion–extension cycle cannot be resolved.
MIN_SAMPLES = 10

#: Largest accepted deviation of a sampling interval from the median interval, as a
#: fraction of it (eq. 5.2 assumes Δt = t_{j+1} − t_j = t_j − t_{j−1}). Write times with
#: enough digits: 150 Hz in seconds to 4 decimals deviates by up to 0.75 %.
TIME_TOLERANCE = 1e-3

#: Header :func:`read_angle_file` expects (units by suffix; any column order).
EXPECTED_HEADER = "time_s,trunk_deg,lumbar_deg"

_TIME_UNITS = {"s": 1.0, "ms": 1e-3}
_ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
_COLUMN = re.compile(r"^(time|trunk|lumbar)(?:_angle)?(?:_([a-z]+))?$")
_ATTR_LINE = re.compile(r"^#\s*([A-Za-z_][A-Za-z0-9_]*)\s*:\s*(.*)$")


def angle_dataset(time_s, trunk_rad, lumbar_rad, *, source: str = "", synthetic: int = 0,
                  **attrs) -> xr.Dataset:
    """The angle dataset that :func:`read_angle_file` returns (no validation).

    Parameters
    ----------
    time_s, trunk_rad, lumbar_rad : array_like, shape (n_time,)
        Time (s), trunk and lumbar angle (rad).
    source : str
        Where the data come from.
    synthetic : int
        1 for SYNTHETIC data, else 0.
    **attrs
        Further dataset attributes (e.g. ``periodic=1``, ``period_s=2.0``, ``note``).

    Returns
    -------
    xarray.Dataset
        Dimension ``time`` (coordinate in s); variables ``trunk_angle`` and
        ``lumbar_angle`` (rad).
    """
    time = np.asarray(time_s, dtype=float)
    ds = xr.Dataset(
        {
            "trunk_angle": ("time", np.asarray(trunk_rad, float),
                            {"units": "rad", "long_name": "trunk (thorax) sagittal angle, "
                                                          "flexion positive"}),
            "lumbar_angle": ("time", np.asarray(lumbar_rad, float),
                             {"units": "rad", "long_name": "lumbar angle, flexion positive"}),
        },
        coords={"time": ("time", time, {"units": "s"})},
        attrs={"source": str(source), "synthetic": int(synthetic), **attrs},
    )
    return ds


def _parse_header(cells: list[str], source: str, lineno: int) -> dict[str, tuple[int, float]]:
    """Map quantity → (column index, factor to SI) from the header cells."""
    where = f"line {lineno}"
    found: dict[str, tuple[int, float]] = {}
    for col, raw in enumerate(cells, start=1):
        name = raw.strip().lower()
        m = _COLUMN.match(name)
        if not m:
            raise InputError(f"unknown column {raw.strip()!r} (column {col}); expected the "
                             f"header {EXPECTED_HEADER} (units _s or _ms, _deg or _rad)",
                             source=source, where=where)
        qty, unit = m.groups()
        units = _TIME_UNITS if qty == "time" else _ANGLE_UNITS
        if unit is None:
            raise InputError(f"column {raw.strip()!r} (column {col}) has no unit suffix "
                             f"({' or '.join('_' + u for u in units)}); expected the header "
                             f"{EXPECTED_HEADER}", source=source, where=where)
        if unit not in units:
            raise InputError(f"column {raw.strip()!r} (column {col}) has unknown unit "
                             f"{unit!r} (use {' or '.join('_' + u for u in units)}); expected "
                             f"the header {EXPECTED_HEADER}", source=source, where=where)
        if qty in found:
            raise InputError(f"column {qty!r} appears twice (column {col})", source=source,
                             where=where)
        found[qty] = (col - 1, units[unit])
    missing = [q for q in ("time", "trunk", "lumbar") if q not in found]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}; expected the header "
                         f"{EXPECTED_HEADER} (units _s or _ms, _deg or _rad)",
                         source=source, where=where)
    return found


def _attr_value(key: str, value: str):
    if key in ("synthetic", "periodic", "subject"):
        try:
            return int(value)
        except ValueError:
            return value
    if key.endswith("_s") or key.endswith("_hz"):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _check_range(values_rad: np.ndarray, rng_deg: tuple[float, float], label: str,
                 linenos: list[int], source: str) -> None:
    deg = np.degrees(values_rad)
    bad = np.flatnonzero((deg < rng_deg[0]) | (deg > rng_deg[1]))
    if bad.size:
        k = bad[0]
        raise InputError(f"{label} angle {deg[k]:.6g}° is outside the physiological range "
                         f"{rng_deg[0]:g}° … {rng_deg[1]:g}° (wrong unit or sign?)",
                         source=source, where=f"line {linenos[k]}")


def _check_time(t: np.ndarray, linenos: list[int], source: str) -> None:
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = bad[0] + 1
        raise InputError(f"time {t[k]:.9g} s does not increase (previous {t[k - 1]:.9g} s)",
                         source=source, where=f"line {linenos[k]}")
    h = float(np.median(step))
    dev = np.abs(step - h)
    bad = np.flatnonzero(dev > TIME_TOLERANCE * h)
    if bad.size:
        k = bad[0] + 1
        raise InputError(f"time is not uniformly sampled: interval {step[k - 1]:.9g} s "
                         f"before this line differs from the median {h:.9g} s by more than "
                         f"{TIME_TOLERANCE:g} of it", source=source, where=f"line {linenos[k]}")


def number_cell(cell: str, qty: str, source: str, lineno: int, col: int) -> float:
    """The finite number in a CSV cell, or an :class:`InputError` naming the line and the
    (0-based ``col``) column."""
    cell = cell.strip()
    try:
        v = float(cell)
    except ValueError:
        raise InputError(f"{qty} value {cell[:30]!r} is not a number", source=source,
                         where=f"line {lineno}, column {col + 1}") from None
    if not math.isfinite(v):
        raise InputError(f"{qty} value {cell!r} is not finite", source=source,
                         where=f"line {lineno}, column {col + 1}")
    return v


def comment_table(text: str, attr_value=lambda key, value: value) -> tuple[dict, list]:
    """The ``# key: value`` attributes before the header of a commented CSV (each value
    through ``attr_value(key, value)``) and its other lines as ``(line number, cells)``,
    the header first; blank and other ``#`` lines skipped."""
    attrs: dict = {}
    lines: list = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            m = _ATTR_LINE.match(stripped)
            if m and not lines:
                attrs[m.group(1)] = attr_value(m.group(1), m.group(2).strip())
            continue
        lines.append((lineno, stripped.split(",")))
    return attrs, lines


def read_angle_file(path: str | os.PathLike) -> xr.Dataset:
    """Read and validate a CSV of time, trunk angle and lumbar angle.

    Format: comma-separated; lines starting with ``#`` are comments, and comments of the
    form ``# key: value`` become dataset attributes (as :func:`write_angle_file` writes
    them; ``synthetic``, ``periodic`` and ``subject`` as int, ``*_s``/``*_hz`` as float).
    The first other line is the header, naming ``time``, ``trunk`` and ``lumbar``
    (optionally ``trunk_angle``, ``lumbar_angle``) with a unit suffix, in any order:
    ``_s`` or ``_ms`` for time, ``_deg`` or ``_rad`` for angles, e.g.
    :data:`EXPECTED_HEADER`. Blank lines are skipped.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    xarray.Dataset
        As :func:`angle_dataset`: dimension ``time`` (s), ``trunk_angle`` and
        ``lumbar_angle`` in rad, attrs ``source`` (the path) and ``synthetic`` (0 unless
        the file says ``# synthetic: 1``) plus any ``# key: value`` attributes.

    Raises
    ------
    InputError
        Unreadable file; missing column or unit (naming the expected header); a
        non-numeric or non-finite cell or wrong number of cells (line and column); time not
        strictly increasing or not uniformly sampled within :data:`TIME_TOLERANCE` (line);
        fewer than :data:`MIN_SAMPLES` samples; an angle outside :data:`TRUNK_RANGE_DEG` /
        :data:`LUMBAR_RANGE_DEG` (line and value).
    """
    from .validate import read_text_file

    source = str(path)
    text = read_text_file(path, "an angle file")

    attrs, lines = comment_table(text, _attr_value)
    columns = None
    rows: list[list[float]] = []
    linenos: list[int] = []
    for lineno, cells in lines:
        if columns is None:
            columns = _parse_header(cells, source, lineno)
            ncol = len(cells)
            continue
        if len(cells) != ncol:
            raise InputError(f"has {len(cells)} cells, the header has {ncol}", source=source,
                             where=f"line {lineno}")
        row = []
        for qty in ("time", "trunk", "lumbar"):
            col, factor = columns[qty]
            row.append(number_cell(cells[col], qty, source, lineno, col) * factor)
        rows.append(row)
        linenos.append(lineno)
    if columns is None:
        raise InputError(f"has no header line; expected {EXPECTED_HEADER}", source=source)
    if len(rows) < MIN_SAMPLES:
        raise InputError(f"has {len(rows)} samples, at least {MIN_SAMPLES} are needed",
                         source=source)
    data = np.asarray(rows, dtype=float)
    t, trunk, lumbar = data.T
    _check_time(t, linenos, source)
    _check_range(trunk, TRUNK_RANGE_DEG, "trunk", linenos, source)
    _check_range(lumbar, LUMBAR_RANGE_DEG, "lumbar", linenos, source)
    attrs.pop("source", None)
    synthetic = attrs.pop("synthetic", 0)
    return angle_dataset(t, trunk, lumbar, source=source,
                         synthetic=synthetic if isinstance(synthetic, int) else 0, **attrs)


def write_angle_file(ds: xr.Dataset, path: str | os.PathLike, *, angle_unit: str = "deg",
                     time_unit: str = "s") -> None:
    """Write an angle dataset as a CSV that :func:`read_angle_file` reads back, atomically.

    Numbers are written with ``repr`` (17 significant digits), so a write–read round trip
    reproduces the values to rounding of the unit conversion (≪ 1e-12). Dataset attributes
    (except ``source``) are written as ``# key: value`` comment lines.

    Parameters
    ----------
    ds : xarray.Dataset
        As returned by :func:`read_angle_file` or :func:`angle_dataset` (angles in rad,
        time in s).
    path : path-like
        Output CSV.
    angle_unit : {"deg", "rad"}
    time_unit : {"s", "ms"}
    """
    if angle_unit not in _ANGLE_UNITS or time_unit not in _TIME_UNITS:
        raise InputError(f"unknown unit {angle_unit!r}/{time_unit!r}; use deg|rad and s|ms")
    fa, ft = _ANGLE_UNITS[angle_unit], _TIME_UNITS[time_unit]
    t = np.asarray(ds["time"].values, float) / ft
    trunk = np.asarray(ds["trunk_angle"].values, float) / fa
    lumbar = np.asarray(ds["lumbar_angle"].values, float) / fa
    lines = []
    if int(ds.attrs.get("synthetic", 0)) == 1:
        lines.append("# SYNTHETIC DATA - not a measurement")
    for key, value in ds.attrs.items():
        if key == "source":
            continue
        text = str(value).replace("\n", " ")
        lines.append(f"# {key}: {text}")
    lines.append(f"time_{time_unit},trunk_{angle_unit},lumbar_{angle_unit}")
    lines.extend(f"{a!r},{b!r},{c!r}" for a, b, c in zip(t.tolist(), trunk.tolist(),
                                                         lumbar.tolist()))
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
