"""Missing samples: trimming the ends of a recording and filling short gaps inside it.

Motion-capture files often lack the first or last frames of a marker or a segment (it
is not yet, or no longer, seen by enough cameras; Visual3D/Theia3D segment rotations are
NaN in the first and last frames) and have short dropouts in between. The trunk needs
every one of its markers (or both segments) in every frame, so

1. **the ends are trimmed**: the recording keeps the frames from the first to the last
   in which all of them are present (:func:`common_span`);
2. **gaps inside** of at most ``max_gap_s`` (missing frames × sampling interval; default
   0.1 s, :class:`trunkdyn.config.Preprocess`) are filled by a cubic spline through the
   valid samples around each gap (:func:`fill_gaps`): the marker trajectories, or for a
   segment rotation its orientation angles (rotation vector relative to the orientation
   just before the gap, so that the angles stay small and continuous);
3. a longer gap is an error that names the frames and the markers or segments.

The spline of a gap uses up to ``max(4, gap length)`` valid samples on each side (the
valid samples of the same marker), so the filled values depend only on the neighbourhood
of the gap. A marker missing at one edge only is not trimmed for that alone: the span is
the frames where *all* are present at both ends, and any gap inside is then filled.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InputError

__all__ = ["common_span", "gap_runs", "frames_text", "fill_gaps", "fill_rotation_gaps"]


def gap_runs(ok: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample index, inclusive, of every run of ``ok == False``."""
    ok = np.asarray(ok, bool)
    edges = np.diff(np.r_[0, (~ok).astype(np.int8), 0])
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


def common_span(ok: np.ndarray, *, names, source: str | None = None) -> tuple[int, int]:
    """First and last frame (inclusive) in which every channel is valid at the ends.

    ``ok`` is (frame, channel) of bools; ``names`` the channels' names for the error.

    Raises
    ------
    InputError
        No frame has every channel (the error names the channels never present).
    """
    ok = np.asarray(ok, bool)
    every = ok.all(axis=1)
    if not every.any():
        never = [n for n, c in zip(names, ok.T) if not c.any()]
        what = (f"{', '.join(never)} never present" if never
                else "they are never all present in the same frame")
        raise InputError(f"no frame has all of {', '.join(names)}: {what}", source=source)
    idx = np.flatnonzero(every)
    return int(idx[0]), int(idx[-1])


def _window(ok: np.ndarray, a: int, b: int) -> np.ndarray:
    """Valid samples around the gap a..b (inclusive): up to max(4, gap) on each side."""
    w = max(4, b - a + 1)
    before = np.flatnonzero(ok[:a])[-w:]
    after = a + np.flatnonzero(ok[a:])[:w]
    return np.r_[before, after]


def frames_text(a: int, b: int, frame_number) -> str:
    """``"frame 17"`` or ``"frames 120-160"`` (file frame numbers of samples a..b)."""
    fa, fb = frame_number(a), frame_number(b)
    return f"frame {fa}" if a == b else f"frames {fa}-{fb}"


def _check_gaps(runs, fs: float, max_gap_s: float, *, name: str, source, frame_number):
    longest = max(runs, key=lambda r: r[1] - r[0])
    n = longest[1] - longest[0] + 1
    if n / fs > max_gap_s + 1e-9:
        raise InputError(
            f"{name} missing in {frames_text(*longest, frame_number)} ({n} frames, "
            f"{n / fs:.3g} s), longer than the gaps that are filled (preprocess.max_gap_s "
            f"= {max_gap_s:g} s; {len(runs)} gap(s) of {name} in all)", source=source)


def fill_gaps(values: np.ndarray, fs: float, max_gap_s: float, *, name: str,
              source: str | None = None, frame_number=None) -> tuple[np.ndarray, list]:
    """Fill the NaN gaps of ``values`` (frame, ...) by cubic splines (module docstring).

    The first and last frames must be valid (trim first, :func:`common_span`); a frame is
    missing when any of its values is NaN. Returns the filled copy and the gaps,
    ``[(first, last), ...]`` (sample indices, inclusive).

    Raises
    ------
    InputError
        A gap longer than ``max_gap_s``, naming ``name`` and the frames.
    """
    if frame_number is None:
        frame_number = lambda k: k + 1  # noqa: E731
    values = np.array(values, dtype=float)
    flat = values.reshape(values.shape[0], -1)
    ok = np.isfinite(flat).all(axis=1)
    runs = gap_runs(ok)
    if not runs:
        return values, []
    _check_gaps(runs, fs, max_gap_s, name=name, source=source, frame_number=frame_number)
    for a, b in runs:
        near = _window(ok, a, b)
        spline = CubicSpline(near.astype(float), flat[near], axis=0)
        flat[a:b + 1] = spline(np.arange(a, b + 1, dtype=float))
    return flat.reshape(values.shape), runs


def fill_rotation_gaps(mats: np.ndarray, fs: float, max_gap_s: float, *, name: str,
                       source: str | None = None, frame_number=None) -> tuple[np.ndarray, list]:
    """Fill the NaN gaps of rotation matrices (frame, 3, 3) through their angles.

    Around each gap the orientations are expressed as rotation vectors relative to the
    orientation just before it, splined (:func:`fill_gaps` on those angles) and turned
    back into matrices; the valid frames are kept as they are.
    """
    from scipy.spatial.transform import Rotation

    if frame_number is None:
        frame_number = lambda k: k + 1  # noqa: E731
    mats = np.array(mats, dtype=float)
    ok = np.isfinite(mats).all(axis=(1, 2))
    runs = gap_runs(ok)
    if not runs:
        return mats, []
    _check_gaps(runs, fs, max_gap_s, name=name, source=source, frame_number=frame_number)
    for a, b in runs:
        near = _window(ok, a, b)
        ref = Rotation.from_matrix(mats[a - 1])
        angles = (ref.inv() * Rotation.from_matrix(mats[near])).as_rotvec()
        spline = CubicSpline(near.astype(float), angles, axis=0)
        filled = ref * Rotation.from_rotvec(spline(np.arange(a, b + 1, dtype=float)))
        mats[a:b + 1] = filled.as_matrix()
    return mats, runs
