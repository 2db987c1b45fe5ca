"""Sensor rotations → lumbar Euler angles → filtered steady cycles → the series x(t).

Chapter 3 ("Analysis") and Appendix B of the dissertation:

1. Lumbar rotation of the T10 sensor relative to the S1 sensor, referenced to the first
   frame (:func:`lumbar_rotation`), decomposed into Euler angles (:func:`euler_angles`).
2. 2nd-order, 10 Hz low-pass Butterworth filter, zero phase (:func:`lowpass`).
3. Cycle detection, dropping the first and last five cycles and keeping 20
   (:func:`detect_cycles`, :func:`select_cycles`). The period that spaces the detected
   cycles is the metronome's when given (``cycle_period_s``) and otherwise detected from
   the flexion angle (:func:`detect_period`); a trial with fewer than 5 + 20 + 5 cycles
   but at least 20 has fewer dropped at its ends, symmetrically, and says so.
4. Resampling of those 20 cycles to 6000 samples, uniformly over their span
   (:func:`resample_span`) and the Euclidean norm of the three angles (:func:`angle_norm`).

:func:`preprocess` runs the whole chain on a recording read by :mod:`trunkdyn.io`.

Conventions
-----------
Matrices. Each exported matrix ``M`` is taken as sensor-to-lab: its columns are the
sensor's axes in the transmitter (lab) frame. The rotation of sensor frame at time t
relative to its first frame is then ``M(0)ᵀ M(t)``, exactly Appendix B's
``R = transpose(RM(1)); RMnew = R*RM``. The lumbar rotation (T10 in the S1 frame) is
``L(t) = M_S1(t)ᵀ M_T10(t)`` and, referenced to the first frame, ``L(0)ᵀ L(t)``.

Euler angles. Intrinsic Z-Y'-X'' sequence, ``L = Rz(ψ)·Ry(θ)·Rx(φ)``, with Appendix B's
formulas ``Z = atan(R21/R11)``, ``Y = asin(-R31)``, ``X = atan(R32/R33)`` (computed with
``atan2`` so that angles beyond ±90° keep their quadrant). With the sensors mounted as the
synthetic cohort assumes (sensor z axis medio-lateral pointing left, x axis along the spine
pointing up, y axis anterior) the three angles are flexion (Z, forward positive), lateral
bend (Y) and axial twist (X). Angles are in radians inside the library.

Appendix B variant. The dissertation's own code instead references *each sensor* to its
own first frame, takes each sensor's Euler angles and uses the norm of their difference,
``LA = sqrt((Z1-Z2)² + (Y1-Y2)² + (X1-X2)²)``. Euler angles do not subtract like vectors,
so this equals the relative-rotation angles only when the pelvis (S1) hardly rotates or
the rotations are about one axis; with 20-30° of pelvic rotation in free-standing trials
the two differ by up to a few degrees. ``angles="appendix_b"`` reproduces it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import xarray as xr
from scipy import signal
from scipy.interpolate import CubicSpline

from .config import DEFAULTS
from .errors import InputError

__all__ = [
    "CYCLE_TOLERANCE",
    "orthonormalize", "lumbar_rotation", "sensor_rotation", "euler_angles", "lumbar_angles",
    "trunk_angles", "lowpass", "detect_period", "detect_cycles", "CycleSelection",
    "select_cycles", "resample_span", "angle_norm", "Preprocessed", "preprocess",
]

#: Defaults of the preprocessing: the study's ``preprocess`` section
#: (:class:`trunkdyn.config.Preprocess`; Chapter 3: "10 Hz, low-pass, 2nd-order Butterworth
#: filter"; "The first five and last five cycles of each trial were removed"; "6000 data
#: points per 20 movement cycles"; "30 flexion cycles per minute").
_P = DEFAULTS.preprocess
#: A cycle whose duration differs from the median cycle by more than this fraction is
#: reported as outside tolerance (a trunkdyn choice: half-beat errors are 25 %).
CYCLE_TOLERANCE = 0.25


def orthonormalize(m: np.ndarray) -> np.ndarray:
    """Nearest proper rotation (polar decomposition by SVD) of each 3×3 matrix in ``m``."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, -1] *= d[..., None]
    return u @ vt


def sensor_rotation(m: np.ndarray) -> np.ndarray:
    """Rotation of a sensor relative to its first frame, ``M(0)ᵀ M(t)`` (Appendix B)."""
    m = orthonormalize(np.asarray(m, float))
    return np.einsum("ji,tjk->tik", m[0], m)


def lumbar_rotation(t10: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """T10 relative to S1, referenced to the first frame: ``L(0)ᵀ L(t)``, ``L = M_S1ᵀ M_T10``."""
    t10 = orthonormalize(np.asarray(t10, float))
    s1 = orthonormalize(np.asarray(s1, float))
    rel = np.einsum("tji,tjk->tik", s1, t10)
    return np.einsum("ji,tjk->tik", rel[0], rel)


def euler_angles(r: np.ndarray) -> np.ndarray:
    """Z-Y'-X'' Euler angles (rad) of rotation matrices ``r`` (..., 3, 3).

    Returns ``(..., 3)`` = (Z, Y, X) = (flexion, lateral bend, twist) under the mounting
    convention of the module docstring. Same formulas as Appendix B, with ``atan2``.
    """
    r = np.asarray(r, float)
    z = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    y = np.arcsin(np.clip(-r[..., 2, 0], -1.0, 1.0))
    x = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    return np.stack([z, y, x], axis=-1)


def lumbar_angles(ds: xr.Dataset, *, angles: str = _P.angles) -> np.ndarray:
    """Lumbar Euler angles (time, 3) in rad from a two-sensor recording.

    ``angles="relative"`` (default): angles of the T10-relative-to-S1 rotation.
    ``angles="appendix_b"``: each sensor's angles relative to its own first frame,
    differenced (T10 − S1), as the dissertation's code does (see module docstring).
    """
    t10 = ds["rotation"].sel(sensor="T10").values
    s1 = ds["rotation"].sel(sensor="S1").values
    if angles == "relative":
        return euler_angles(lumbar_rotation(t10, s1))
    if angles == "appendix_b":
        return euler_angles(sensor_rotation(t10)) - euler_angles(sensor_rotation(s1))
    raise InputError(f"unknown angle method {angles!r}; use 'relative' or 'appendix_b'")


def trunk_angles(ds: xr.Dataset) -> np.ndarray:
    """Angles (time, 3) in rad of the thorax (sensor ``T10``) relative to the pelvis
    (``S1``): the Z-Y'-X'' angles of ``M_S1ᵀ M_T10``, not referenced to the first frame.

    For the anatomical frames of :mod:`trunkdyn.segments` (x up, y anterior, z left) these
    are flexion (forward positive), lateral bend (to the right positive) and axial
    rotation (to the left positive). Vicon's Plug-in Gait ``SpineAngles`` decompose the
    inverse rotation (the pelvis in the thorax frame) in the same order, so their flexion
    differs from this one by a term of second order in the bend and the rotation
    (0.2° RMS on the walking trials of ``tests/data``).
    """
    t10 = orthonormalize(ds["rotation"].sel(sensor="T10").values)
    s1 = orthonormalize(ds["rotation"].sel(sensor="S1").values)
    return euler_angles(np.einsum("tji,tjk->tik", s1, t10))


def lowpass(x: np.ndarray, fs_hz: float, *, cutoff_hz: float = _P.cutoff_hz,
            order: int = _P.order, axis: int = 0) -> np.ndarray:
    """Zero-phase Butterworth low-pass (``scipy.signal.butter`` + ``filtfilt``), as Appendix B.

    Parameters
    ----------
    x : array
        Signal(s), filtered along ``axis``.
    fs_hz : float
        Sampling rate, Hz.
    cutoff_hz : float
        Cut-off, Hz (default 10 Hz, Chapter 3).
    order : int
        Order of the filter design (default 2; ``filtfilt`` doubles the effective order).
    """
    if not 0 < cutoff_hz < fs_hz / 2:
        raise InputError(f"filter cut-off {cutoff_hz:g} Hz must lie between 0 and the Nyquist "
                         f"frequency {fs_hz / 2:g} Hz")
    b, a = signal.butter(order, cutoff_hz / (fs_hz / 2))
    return signal.filtfilt(b, a, x, axis=axis)


def detect_period(flexion: np.ndarray, fs_hz: float) -> float:
    """Period (s) of the movement: the lag of the autocorrelation's main peak.

    The autocorrelation of the mean-removed flexion angle is computed (FFT); its peak is
    the first local maximum after the first zero crossing whose height is at least 80 % of
    the highest local maximum there (so a multiple of the period, or a weak shoulder, is
    not taken), refined by a parabola through its three samples.

    Raises
    ------
    InputError
        The angle does not vary, or its autocorrelation has no peak (no repeated movement).
    """
    f = np.asarray(flexion, float)
    f = f - f.mean()
    n = f.size
    if n < 4 or not np.isfinite(f).all() or not np.any(f):
        raise InputError("the flexion angle does not vary: no movement cycles to detect")
    spec = np.fft.rfft(f, 2 * n)
    r = np.fft.irfft(spec * np.conj(spec))[: n // 2 + 1]
    r = r / r[0]
    below = np.flatnonzero(r < 0)
    if not below.size:
        raise InputError("the flexion angle does not repeat (its autocorrelation never "
                         "falls below zero): no movement cycles to detect")
    start = int(below[0])
    peaks, _ = signal.find_peaks(r[start:])
    peaks = peaks + start
    peaks = peaks[r[peaks] > 0]
    if not peaks.size:
        raise InputError("the flexion angle does not repeat (its autocorrelation has no "
                         "peak): no movement cycles to detect")
    k = int(peaks[np.flatnonzero(r[peaks] >= 0.8 * r[peaks].max())[0]])
    a, b, c = r[k - 1], r[k], r[k + 1] if k + 1 < r.size else r[k]
    shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) < 0 else 0.0
    return float((k + shift) / fs_hz)


def detect_cycles(flexion: np.ndarray, fs_hz: float, *,
                  cycle_period_s: float | None = _P.cycle_period_s) -> np.ndarray:
    """Sample indices of the upright instants (flexion minima) that bound each cycle.

    Replaces Appendix B's manual ``ginput`` picking of minima. A minimum must be at least
    half a cycle period from the next and have a prominence of at least a third of the
    signal's 5-95 % range, so that wobbles at the turning points are not counted. The
    period is ``cycle_period_s`` (the dissertation's metronome: 2 s) or, when None,
    detected from the angle itself (:func:`detect_period`).

    Returns
    -------
    ndarray of int
        Boundaries ``b``; cycle *k* spans ``b[k]..b[k+1]``.
    """
    f = np.asarray(flexion, float)
    span = np.percentile(f, 95) - np.percentile(f, 5)
    if not np.isfinite(span) or span <= 0:
        raise InputError("the flexion angle does not vary: no movement cycles to detect")
    period = detect_period(f, fs_hz) if cycle_period_s is None else float(cycle_period_s)
    minima, _ = signal.find_peaks(-f, distance=max(1, int(0.5 * period * fs_hz)),
                                  prominence=span / 3.0)
    return minima


class CycleSelection(NamedTuple):
    """The kept cycles: first and last sample, and the cycles dropped at each end."""

    start: int
    stop: int
    dropped_first: int
    dropped_last: int


def select_cycles(bounds: np.ndarray, *, drop_first: int = _P.drop_first,
                  keep: int = _P.keep, drop_last: int = _P.drop_last,
                  source: str | None = None) -> CycleSelection:
    """The ``keep`` cycles after ``drop_first`` (Chapter 3: drop 5, keep 20, drop 5).

    A trial with fewer than ``drop_first + keep + drop_last`` cycles but at least ``keep``
    drops fewer at its ends, taking one cycle at a time off the larger of the two drops
    (off the end's when they are equal, since the first cycles carry the start-up), so a
    paced minute of 28 cycles keeps cycles 5-24 (4 and 4 dropped).

    Raises
    ------
    InputError
        Fewer than ``keep`` complete cycles.
    """
    n_cycles = max(len(bounds) - 1, 0)
    if n_cycles < keep:
        raise InputError(
            f"found {n_cycles} complete movement cycles, need at least {keep} (preprocess.keep;"
            f" {drop_first} + {keep} + {drop_last} with the cycles dropped at the ends)",
            source=source)
    first, last = drop_first, drop_last
    while first + keep + last > n_cycles:
        if last >= first:
            last -= 1
        else:
            first -= 1
    return CycleSelection(int(bounds[first]), int(bounds[first + keep]), first, last)


def resample_span(y: np.ndarray, start: int, stop: int, n_samples: int = _P.n_samples
                  ) -> np.ndarray:
    """Cubic-spline resampling of ``y[start..stop]`` (inclusive) to ``n_samples`` samples.

    Uniform over the whole span, as Appendix B's ``spline`` calls: every cycle is not
    stretched to the same length, so cycle-to-cycle duration variation is kept.
    """
    seg = np.asarray(y[start:stop + 1], float)
    s = np.arange(seg.shape[0], dtype=float)
    return CubicSpline(s, seg, axis=0)(np.linspace(0.0, s[-1], n_samples))


def angle_norm(angles: np.ndarray) -> np.ndarray:
    """Euclidean norm of the three Euler angles at each instant: the series x(t) (Ch. 3)."""
    return np.linalg.norm(np.asarray(angles, float), axis=-1)


@dataclass(frozen=True)
class Preprocessed:
    """Result of :func:`preprocess`.

    Attributes
    ----------
    x : ndarray (n_samples,)
        Norm of the three lumbar angles over the kept cycles, rad, resampled.
    span_s : float
        Duration of the kept cycles in the recording, s. The stability analysis uses the
        dissertation's nominal interval of 1/150 s per resampled sample instead
        (``stability.dt_s`` of :class:`trunkdyn.config.Stability`).
    angles : ndarray (time, 3)
        Filtered lumbar angles at the recording rate, rad.
    time : ndarray (time,)
        Recording times, s.
    bounds : ndarray of int
        Detected cycle boundaries (sample indices).
    kept : tuple of int
        First and last sample of the kept cycles.
    cycle_durations : ndarray
        Duration of every detected cycle, s.
    outside_tolerance : list of int
        Indices of detected cycles whose duration is outside ``CYCLE_TOLERANCE``.
    keep : int
        Number of cycles kept.
    cycle_period_s : float
        Period that spaced the cycle detection, s: given, or detected.
    period_detected : bool
        Whether ``cycle_period_s`` was detected from the data.
    dropped : tuple of int
        Cycles dropped at the start and at the end (fewer than configured in a short trial).
    """

    x: np.ndarray
    span_s: float
    angles: np.ndarray
    time: np.ndarray
    bounds: np.ndarray
    kept: tuple
    cycle_durations: np.ndarray
    outside_tolerance: list = field(default_factory=list)
    keep: int = _P.keep
    cycle_period_s: float = float("nan")
    period_detected: bool = True
    dropped: tuple = (_P.drop_first, _P.drop_last)

    def summary(self) -> dict:
        """JSON-ready summary of the preprocessing."""
        return {
            "cycles_detected": int(len(self.bounds) - 1),
            "cycles_kept": int(self.keep),
            "kept_start_s": float(self.time[self.kept[0]]),
            "kept_end_s": float(self.time[self.kept[1]]),
            "mean_cycle_s": float(np.mean(self.cycle_durations)) if len(self.cycle_durations) else None,
            "cycles_outside_tolerance": [int(k) for k in self.outside_tolerance],
            "max_flexion_deg": float(np.degrees(self.angles[:, 0].max())),
            "samples": int(self.x.size),
            "cycle_period_s": float(self.cycle_period_s),
            "cycle_period_detected": bool(self.period_detected),
            "cycles_dropped_first": int(self.dropped[0]),
            "cycles_dropped_last": int(self.dropped[1]),
        }


def preprocess(ds: xr.Dataset, *, angles: str = _P.angles, cutoff_hz: float = _P.cutoff_hz,
               order: int = _P.order, drop_first: int = _P.drop_first, keep: int = _P.keep,
               drop_last: int = _P.drop_last, n_samples: int = _P.n_samples,
               cycle_period_s: float | None = _P.cycle_period_s,
               tolerance: float = CYCLE_TOLERANCE) -> Preprocessed:
    """Run the Chapter 3 preprocessing on a recording (:func:`trunkdyn.segments.read_recording`).

    Angles (``angles``) → low-pass (``cutoff_hz``, ``order``) → cycles (drop/keep, spaced
    by the period ``cycle_period_s``, or the detected one when None) → resample
    (``n_samples``) → norm. The keyword arguments are the fields of
    :class:`trunkdyn.config.Preprocess` (and default to them, the dissertation's values):
    ``config.preprocess.feed(preprocess, ds)``.

    Raises
    ------
    InputError
        A sampling rate that is missing or not above twice the cut-off, no repeated
        movement, or fewer than ``keep`` cycles.
    """
    source = ds.attrs.get("source")
    fs = ds.attrs.get("sampling_rate_hz")
    if fs is None or not np.isfinite(float(fs)) or float(fs) <= 0:
        raise InputError("the recording has no sampling rate (give it: --fs HZ)", source=source)
    fs = float(fs)
    if fs <= 2 * cutoff_hz:
        raise InputError(f"sampling rate {fs:g} Hz is not above twice the low-pass cut-off "
                         f"({cutoff_hz:g} Hz, preprocess.cutoff_hz): the filter needs a rate "
                         f"above {2 * cutoff_hz:g} Hz, or a lower cut-off", source=source)
    time = ds["time"].values
    filtered = lowpass(lumbar_angles(ds, angles=angles), fs, cutoff_hz=cutoff_hz, order=order)
    try:
        period = (detect_period(filtered[:, 0], fs) if cycle_period_s is None
                  else float(cycle_period_s))
        bounds = detect_cycles(filtered[:, 0], fs, cycle_period_s=period)
    except InputError as exc:
        raise InputError(exc.problem, source=exc.source or source) from None
    sel = select_cycles(bounds, drop_first=drop_first, keep=keep, drop_last=drop_last,
                        source=source)
    durations = np.diff(time[bounds]) if len(bounds) > 1 else np.array([])
    med = np.median(durations) if durations.size else np.nan
    outside = [int(k) for k in np.flatnonzero(np.abs(durations - med) > tolerance * med)]
    x = angle_norm(resample_span(filtered, sel.start, sel.stop, n_samples))
    return Preprocessed(x=x, span_s=float(time[sel.stop] - time[sel.start]), angles=filtered,
                        time=time, bounds=bounds, kept=(sel.start, sel.stop),
                        cycle_durations=durations, outside_tolerance=outside, keep=keep,
                        cycle_period_s=period, period_detected=cycle_period_s is None,
                        dropped=(sel.dropped_first, sel.dropped_last))
