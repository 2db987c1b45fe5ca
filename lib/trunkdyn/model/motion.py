"""Kinematic input of the trunk model: measured angles → the six bodies' θ, θ̇, θ̈ (Ch. 5).

The experiment gives two sagittal angles over time (Chapter 5, "Kinematics"): the trunk
(thorax) angle and the lumbar angle. This module

1. reads and validates them (:func:`read_angle_file`, written by :func:`write_angle_file`),
2. distributes the lumbar angle over the five lumbar vertebrae (eq. 5.1,
   :func:`vertebral_angles`),
3. differentiates by central differences (eq. 5.2, :func:`derivatives`), and
4. samples one flexion–extension cycle at the time steps of the per-step optimisation
   (:func:`resample_cycle`).

Eq. 5.1 and Appendix B
----------------------
Eq. 5.1 reads ``θ_i = x_i · LA`` with the shares :data:`LUMBAR_SHARE` of McGill and Norman
(1986): x_i is the part of the lumbar flexion that happens at the i-th joint. Appendix B
("Matlab code for simulation study") implements it cumulatively, from the pelvis up::

    T5 = 0*pi/180 + 0.236*A1;  T4 = 0.29*A1 + T5;  T3 = 0.21*A1 + T4;
    T2 = 0.132*A1 + T3;        T1 = 0.132*A1 + T2;  Tt = A2;  % thorax angle

so the model's angle of a body is its *global* sagittal angle (relative to the fixed
pelvis, as Chapter 5 says after eq. 5.2), the sum of the shares of the joints below it:
L5 0.236·LA, L4 0.526·LA, L3 0.736·LA, L2 0.868·LA, L1 1.000·LA (the shares sum to 1, so
L1 turns by the whole lumbar angle), and the thorax turns by the trunk angle A2. The
inter-vertebral rotations ``T5 − 0, T4 − T5, …`` of the disc energies (Appendix B, VKT)
are the eq. 5.1 shares. This module follows Appendix B.

Eq. 5.2 and Appendix B
----------------------
Eq. 5.2 is the compact central stencil, velocity ``(θ_{j+1} − θ_{j−1}) / 2Δt`` and
acceleration ``(θ_{j+1} − 2θ_j + θ_{j−1}) / Δt²``. Appendix B's loops use a forward
difference at the first sample and never compute the last sample(s); its acceleration is
the central difference *of the velocity*, the wide stencil
``(θ_{j+2} − 2θ_j + θ_{j−2}) / 4Δt²``, and at the first sample
``(θ_2 − 2θ_1 + θ_0) / 2Δt²``, half the second difference (and the second sample's
acceleration uses the forward-difference velocity of the first). :func:`derivatives` uses
eq. 5.2 by default and reproduces the Matlab loops with ``scheme="appendix_b"``.

Time steps
----------
Appendix B samples at 150 Hz (``T = 1/150:1/150:2+2/150``), so one 2-s cycle has 300
samples, and the optimisation uses "time steps at increment of 5" samples: Δt = 1/30 s,
60 steps per cycle, the step updates using ``1/60 = Δt/2`` and ``(1/30)^2/4 = Δt²/4``.
Step k (k = 1 … 60) is at ``t0 + k·Δt`` — sample 5k of Appendix B, whose first sample is
at 1/150 s — and step 60 closes the cycle.

Units are SI inside the library: radians, seconds.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.interpolate import CubicSpline

from ..config import DEFAULTS
from ..errors import InputError
from ..io.atomic import atomic_path
from .anthropometry import BODIES

__all__ = [
    "LUMBAR_SHARE", "BODIES", "CUMULATIVE_SHARE", "TRUNK_RANGE_DEG", "LUMBAR_RANGE_DEG",
    "MIN_SAMPLES", "TIME_TOLERANCE", "SAMPLES_PER_STEP", "CYCLE_S",
    "EXPECTED_HEADER", "vertebral_angles", "derivatives", "read_angle_file",
    "write_angle_file", "angle_dataset", "resample_cycle",
]

#: Share x_i of the lumbar angle taken by the joint below each lumbar vertebra (eq. 5.1:
#: 0.132 to L1 and L2, 0.210 to L3, 0.290 to L4, 0.236 to L5; McGill and Norman 1986).
LUMBAR_SHARE: dict[str, float] = {"L5": 0.236, "L4": 0.290, "L3": 0.210, "L2": 0.132,
                                  "L1": 0.132}

#: Global angle of each lumbar vertebra as a fraction of the lumbar angle: the cumulative
#: sum of :data:`LUMBAR_SHARE` from the pelvis up (Appendix B, ``T4 = 0.29*A1 + T5`` …).
CUMULATIVE_SHARE: dict[str, float] = {
    name: float(sum(LUMBAR_SHARE[b] for b in ("L5", "L4", "L3", "L2", "L1")[:k + 1]))
    for k, name in enumerate(("L5", "L4", "L3", "L2", "L1"))
}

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

#: Appendix B: 150 Hz samples, "time steps at increment of 5" samples.
SAMPLES_PER_STEP = 5
#: Chapter 6: "1 cycle (1 flexion and extension movement) per 2 seconds".
CYCLE_S = 2.0

#: Header :func:`read_angle_file` expects (units by suffix; any column order).
EXPECTED_HEADER = "time_s,trunk_deg,lumbar_deg"

_TIME_UNITS = {"s": 1.0, "ms": 1e-3}
_ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
_COLUMN = re.compile(r"^(time|trunk|lumbar)(?:_angle)?(?:_([a-z]+))?$")
_ATTR_LINE = re.compile(r"^#\s*([A-Za-z_][A-Za-z0-9_]*)\s*:\s*(.*)$")

#: (n_bodies, 2) map from (trunk, lumbar) angle to the global angles of :data:`BODIES`.
_BODY_MAP = np.array([[1.0, 0.0]] + [[0.0, CUMULATIVE_SHARE[b]] for b in BODIES[1:]])


# --------------------------------------------------------------------------- eq. 5.1

def vertebral_angles(trunk_rad, lumbar_rad) -> np.ndarray:
    """Global sagittal angles of the six bodies (eq. 5.1, cumulative as in Appendix B).

    Parameters
    ----------
    trunk_rad, lumbar_rad : array_like, shape (n_time,) or scalar
        Trunk (thorax) angle A2 and lumbar angle LA (A1 of Appendix B), radians.

    Returns
    -------
    ndarray, shape (n_time, 6)
        Angles of :data:`BODIES` ("thorax", "L1", …, "L5") relative to the pelvis,
        radians: thorax = trunk angle, L_i = :data:`CUMULATIVE_SHARE` [L_i] · LA.
        Linear, so velocities and accelerations map the same way.
    """
    trunk, lumbar = np.broadcast_arrays(np.atleast_1d(np.asarray(trunk_rad, float)),
                                        np.atleast_1d(np.asarray(lumbar_rad, float)))
    return np.stack([trunk, lumbar], axis=-1) @ _BODY_MAP.T


# --------------------------------------------------------------------------- eq. 5.2

def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"time step must be positive and finite, got {dt!r}")
    return dt


def derivatives(angles, dt: float, *, periodic: bool = False,
                scheme: str = "eq5.2") -> tuple[np.ndarray, np.ndarray]:
    """Angular velocity and acceleration by the central differences of eq. 5.2.

    Parameters
    ----------
    angles : array_like, shape (n_time, ...)
        Uniformly sampled angles, time along axis 0 (radians).
    dt : float
        Sampling interval Δt, s.
    periodic : bool
        The samples are one closed cycle (sample ``n`` would equal sample 0): central
        differences everywhere, wrapping around. ``scheme`` is then ignored.
    scheme : {"eq5.2", "appendix_b"}
        Open records only. ``"eq5.2"``: eq. 5.2 at interior samples; at the first sample
        Appendix B's forward difference ``(θ_1 − θ_0)/Δt`` for the velocity and the
        second difference of the first three samples, ``(θ_2 − 2θ_1 + θ_0)/Δt²``, for the
        acceleration; at the last sample the mirror images (backward difference, second
        difference of the last three). ``"appendix_b"``: the Matlab loops literally
        (see the module docstring); the samples they leave uncomputed — the last one of
        the velocity, the last two of the acceleration — are NaN.

    Returns
    -------
    velocity, acceleration : ndarray, same shape as ``angles``
        rad/s and rad/s².
    """
    th = np.asarray(angles, dtype=float)
    dt = _check_dt(dt)
    n = th.shape[0] if th.ndim else 0
    if n < 3:
        raise InputError(f"finite differences need at least 3 samples, got {n}")
    if periodic:
        nxt, prv = np.roll(th, -1, axis=0), np.roll(th, 1, axis=0)
        return (nxt - prv) / (2 * dt), (nxt - 2 * th + prv) / dt ** 2
    if scheme == "eq5.2":
        vel = np.empty_like(th)
        acc = np.empty_like(th)
        vel[1:-1] = (th[2:] - th[:-2]) / (2 * dt)
        acc[1:-1] = (th[2:] - 2 * th[1:-1] + th[:-2]) / dt ** 2
        vel[0] = (th[1] - th[0]) / dt
        vel[-1] = (th[-1] - th[-2]) / dt
        acc[0] = acc[1]
        acc[-1] = acc[-2]
        return vel, acc
    if scheme == "appendix_b":
        vel = np.full_like(th, np.nan)
        acc = np.full_like(th, np.nan)
        vel[0] = (th[1] - th[0]) / dt                   # i == 1
        vel[1:-1] = (th[2:] - th[:-2]) / 2 / dt         # i = 2 … n−1
        acc[0] = (vel[1] - vel[0]) / dt
        acc[1:-2] = (vel[2:-1] - vel[:-3]) / 2 / dt
        return vel, acc
    raise InputError(f"unknown difference scheme {scheme!r}; use 'eq5.2' or 'appendix_b'")


# --------------------------------------------------------------------------- datasets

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
    from ..io.validate import read_text_file

    source = str(path)
    text = read_text_file(path, "an angle file")

    attrs: dict = {}
    columns = None
    rows: list[list[float]] = []
    linenos: list[int] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            m = _ATTR_LINE.match(stripped)
            if m and columns is None:
                attrs[m.group(1)] = _attr_value(m.group(1), m.group(2).strip())
            continue
        cells = stripped.split(",")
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
            cell = cells[col].strip()
            try:
                v = float(cell)
            except ValueError:
                raise InputError(f"{qty} value {cell[:30]!r} is not a number",
                                 source=source, where=f"line {lineno}, column {col + 1}") from None
            if not math.isfinite(v):
                raise InputError(f"{qty} value {cell!r} is not finite", source=source,
                                 where=f"line {lineno}, column {col + 1}")
            row.append(v * factor)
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


# --------------------------------------------------------------------------- time steps

def _sampling(ds: xr.Dataset) -> tuple[np.ndarray, float]:
    t = np.asarray(ds["time"].values, float)
    if t.size < 4:
        raise InputError(f"a cycle needs at least 4 samples, got {t.size}",
                         source=ds.attrs.get("source") or None)
    return t, float(np.median(np.diff(t)))


def resample_cycle(ds: xr.Dataset, n_steps: int = DEFAULTS.muscle_forces.n_steps, *,
                   periodic: bool | None = None, method: str = "spline") -> xr.Dataset:
    """Angles, velocities and accelerations of the six bodies at the optimiser's steps.

    The record is one flexion–extension cycle. Its duration ``P`` is ``n·Δt`` for a
    closed cycle (``n`` samples, sample ``n`` ≡ sample 0) and ``t[-1] − t[0]`` otherwise;
    step ``k = 1 … n_steps`` is at ``t[0] + k·P/n_steps`` (Appendix B: 60 steps of 1/30 s,
    every 5th sample at 150 Hz; see the module docstring).

    Parameters
    ----------
    ds : xarray.Dataset
        As returned by :func:`read_angle_file` (uniform ``time``, angles in rad).
    n_steps : int
        Steps per cycle (60 in the dissertation).
    periodic : bool, optional
        Treat the record as a closed cycle. Default: ``ds.attrs["periodic"]`` (0 if
        absent).
    method : {"spline", "finite_difference"}
        ``"spline"``: a cubic spline through the trunk and lumbar samples (periodic
        boundary conditions for a closed cycle, not-a-knot otherwise), differentiated
        analytically. ``"finite_difference"``: eq. 5.2 at the samples (:func:`derivatives`,
        periodic for a closed cycle), each of θ, θ̇, θ̈ then interpolated by a cubic spline;
        when the steps fall on samples (150 Hz, 60 steps per 2 s) these are the eq. 5.2
        values themselves, as in Appendix B.

    Returns
    -------
    xarray.Dataset
        Dimensions ``time`` (n_steps; coordinate in s, plus coordinate ``step`` = k) and
        ``body`` (:data:`BODIES`); variables ``theta`` (rad), ``theta_dot`` (rad/s) and
        ``theta_ddot`` (rad/s²), global sagittal angles of eq. 5.1 (cumulative). Attrs:
        ``step_s`` (the step Δt, s), ``n_steps``, ``periodic``, ``method``, and
        ``source``/``synthetic``/``note`` from ``ds``. For a per-step optimiser:
        ``out.theta.isel(time=k - 1).values`` is the 6-vector of step k.
    """
    n_steps = int(n_steps)
    if n_steps < 1:
        raise InputError(f"n_steps must be at least 1, got {n_steps}")
    if periodic is None:
        periodic = bool(int(ds.attrs.get("periodic", 0)))
    t, h = _sampling(ds)
    y = np.stack([np.asarray(ds["trunk_angle"].values, float),
                  np.asarray(ds["lumbar_angle"].values, float)], axis=-1)
    if periodic:
        period = t.size * h
        knots = np.append(t, t[0] + period)
        close = lambda a: np.concatenate([a, a[:1]], axis=0)  # noqa: E731
        bc = "periodic"
    else:
        period = float(t[-1] - t[0])
        knots = t
        close = lambda a: a  # noqa: E731
        bc = "not-a-knot"
    step_s = period / n_steps
    steps = np.arange(1, n_steps + 1)
    times = t[0] + steps * step_s
    if method == "spline":
        spl = CubicSpline(knots, close(y), axis=0, bc_type=bc)
        parts = [spl(times), spl(times, 1), spl(times, 2)]
    elif method == "finite_difference":
        vel, acc = derivatives(y, h, periodic=periodic)
        parts = [CubicSpline(knots, close(a), axis=0, bc_type=bc)(times) for a in (y, vel, acc)]
    else:
        raise InputError(f"unknown method {method!r}; use 'spline' or 'finite_difference'")
    theta, theta_dot, theta_ddot = (vertebral_angles(p[:, 0], p[:, 1]) for p in parts)
    dims = ("time", "body")
    attrs = {k: ds.attrs[k] for k in ("source", "synthetic", "note", "subject")
             if k in ds.attrs}
    attrs.update(step_s=step_s, n_steps=n_steps, periodic=int(periodic), method=method)
    return xr.Dataset(
        {
            "theta": (dims, theta, {"units": "rad", "long_name": "global sagittal angle"}),
            "theta_dot": (dims, theta_dot, {"units": "rad/s",
                                            "long_name": "angular velocity"}),
            "theta_ddot": (dims, theta_ddot, {"units": "rad/s^2",
                                              "long_name": "angular acceleration"}),
        },
        coords={"time": ("time", times, {"units": "s"}), "step": ("time", steps),
                "body": ("body", list(BODIES))},
        attrs=attrs,
    )
