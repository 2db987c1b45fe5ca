"""C3D files, read and written with ``ezc3d``: what a file holds, as labelled arrays.

:func:`read_c3d` returns a :class:`C3DContent`: the markers (POINT section) and the
segment rotations (ROTATION section) with their labels, rates and first frames. Which of
them make the trunk and the pelvis, how gaps are handled and in which axis convention
the orientations are taken is decided one layer up, in :mod:`trunkdyn.segments`
(which also turns a sensor export into the same recording).

What is read
------------
1. **Markers (POINT)**: positions (frame, marker, xyz) in the file's units
   (``POINT:UNITS``), as ezc3d returns them; a marker with residual < 0 is invalid and
   comes back as NaN. Labels are ``POINT:LABELS`` followed by ``LABELS2``, ``LABELS3``,
   ..., with the spaces around them stripped; a label may appear more than once (the
   reader of the trunk refuses an ambiguous label it needs).
2. **The ROTATION data section** (the C-Motion/Visual3D "ROTATION" data type). ezc3d 1.7
   reads it as ``c3d["data"]["rotations"]``, shaped (4, 4, segment, frame), with
   ``[row, col]`` homogeneous 4×4 matrices; the upper-left 3×3 block is kept as it is
   (segment-to-lab: its columns are the segment axes in the lab frame), the translation
   column and the bottom row are ignored. The segment names come from
   ``ROTATION:LABELS`` (then ``LABELS2``, ...). The rate is the header's rotation rate,
   ``POINT:RATE × ROTATION:RATIO``; ezc3d works it out and it is used rather than
   ``ROTATION:RATE``, because ezc3d writes ``ROTATION:RATE`` equal to the point rate even
   when ``RATIO`` is not 1. A rotation that the file marks as invalid (reliability < 0)
   is read by ezc3d as NaN.

Time. Sample k has the time ``(first + k) / rate``. ``first`` is the header's first frame,
0-based, as ezc3d gives it (the C3D header's first frame minus 1). A file that starts at
frame 1 therefore starts at t = 0. Frames in messages are C3D frame numbers,
``first + k + 1``, which are 1-based. A rate that is missing (0) is returned as None.

The number of frames is ``POINT:FRAMES`` where the file holds that many
(:mod:`trunkdyn.io.c3d_check`; an Optotrak export's header says 1149 frames and its
``POINT:FRAMES`` and length 29). ``TRUNKDYN:SYNTHETIC`` = 1 (the files :func:`write_c3d`
writes with ``synthetic=True``) sets ``synthetic``.

Not read: analog channels, force platforms, events, and marker residuals beyond the
invalid flag.

Damaged files. The reader raises :class:`~trunkdyn.errors.InputError`, never an ezc3d
exception, for a path that is missing, a directory (ezc3d would hang on it) or an empty
file; a file that ezc3d cannot parse; a parameter section whose records are
inconsistent; a file shorter than its POINT or ROTATION data as declared by the
parameters. The last two are checked before ezc3d opens the file
(:func:`trunkdyn.io.c3d_check.precheck`): ezc3d 1.7 aborts the Python process on a file
that ends inside its ROTATION section, can segfault or hang on an inconsistent parameter
section and silently returns fewer frames on a file that ends inside its POINT section.
Fuzzing (900 files with random bytes of the header and parameters overwritten) found no
crash or hang that got past these checks. Still, a damaged file that passes the checks
could crash ezc3d itself.

What is written
---------------
:func:`write_c3d` writes floating-point C3D (``POINT:SCALE = -1``, ``POINT:UNITS = mm``).
It writes the six markers ``T10_O/_X/_Y`` and ``S1_O/_X/_Y``, and the ROTATION section
with segments ``T10`` and ``S1`` (``RATIO = 1``). The marker arms are 100 mm, on the sensor
x and y axes. The T10 origin is at (0, 0, 450) mm and the S1 origin at (0, 0, 0). The
sampling rate and the first frame come from ``time``, and ``TRUNKDYN:SYNTHETIC`` is set to
0 or 1. ``markers=False`` or ``rotations=False`` leaves out one of the two forms. NaN matrix
elements are written as invalid markers (residual -1) or invalid rotations. C3D stores
values as 32-bit floats, so a round trip keeps each matrix element to about 1e-7. ezc3d 1.7
silently cuts a written file at 65535 frames, so longer recordings are refused.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .atomic import atomic_path
from .c3d_check import FrameCount, precheck
from .validate import SENSORS

__all__ = ["MARKER_SUFFIXES", "SYNTHETIC_PARAMETER", "C3DContent", "read_c3d", "write_c3d"]

#: Marker name suffixes of a sensor written as markers: origin, a point on the x axis, a
#: point in the x-y plane (:func:`write_c3d`; read by :mod:`trunkdyn.segments`).
MARKER_SUFFIXES = ("_O", "_X", "_Y")
#: Parameter (group, name) that flags a synthetic recording when it is 1.
SYNTHETIC_PARAMETER = ("TRUNKDYN", "SYNTHETIC")

#: Marker geometry used by :func:`write_c3d`, mm.
_ARM_MM = 100.0
_ORIGIN_MM = {"T10": (0.0, 0.0, 450.0), "S1": (0.0, 0.0, 0.0)}
#: ezc3d 1.7 silently cuts a written file to this many frames (16-bit header field).
_MAX_FRAMES = 65535


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class C3DContent:
    """What a C3D file holds (:func:`read_c3d`).

    Attributes
    ----------
    source : str
        The file.
    rate, rotation_rate : float or None
        Point and rotation rates, Hz (None: the file gives none).
    first_frame, rotation_first_frame : int
        0-based first frame of the point and rotation data.
    point_labels : tuple of str
        Marker labels, stripped, in data order.
    points : ndarray (frame, marker, 3)
        Marker positions in ``point_units``; NaN where invalid.
    point_units : str
    rotation_labels : tuple of str
        Segment labels of the ROTATION section.
    rotations : ndarray (frame, segment, 3, 3)
        Segment-to-lab rotation matrices (columns: segment axes); NaN where invalid.
    synthetic : int
        1 if ``TRUNKDYN:SYNTHETIC`` is 1.
    frames : FrameCount or None
        The frame counts of the header and of ``POINT:FRAMES``.
    """

    source: str
    rate: float | None
    first_frame: int
    point_labels: tuple
    points: np.ndarray
    point_units: str
    rotation_labels: tuple
    rotations: np.ndarray
    rotation_rate: float | None
    rotation_first_frame: int
    synthetic: int
    frames: FrameCount | None = None

    def frame_label(self, k: int, *, rotation: bool = False) -> str:
        """``"frame N"``: the 1-based C3D frame number of sample ``k``."""
        first = self.rotation_first_frame if rotation else self.first_frame
        return f"frame {first + int(k) + 1}"


def _load(path):
    """Open ``path`` with ezc3d, turning every failure into an InputError."""
    source = str(path)
    p = Path(path)
    # ezc3d hangs on a directory and gives an unhelpful message on a missing file.
    if not p.exists():
        raise InputError("no such file", source=source)
    if p.is_dir():
        raise InputError("is a directory, not a C3D file", source=source)
    if not p.is_file():
        raise InputError("is not a regular file", source=source)
    if p.stat().st_size == 0:
        raise InputError("is empty, not a C3D file", source=source)
    frames = precheck(p, source)
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - ezc3d is a dependency
        raise InputError("reading C3D needs the ezc3d package (pip install ezc3d)",
                         source=source) from None
    try:
        return ezc3d.c3d(str(p)), frames
    except Exception as exc:  # ezc3d raises OSError, RuntimeError, ValueError, IndexError...
        detail = str(exc).replace(": iostream error", "").strip()
        raise InputError(f"is not a readable C3D file (ezc3d: {detail or type(exc).__name__})",
                         source=source) from None


def _param(c3d, group: str, name: str):
    """Value of parameter ``group:name``, or None if it is absent."""
    try:
        return c3d["parameters"][group][name]["value"]
    except (KeyError, TypeError):
        return None


def _labels(c3d, group: str) -> list[str]:
    """``group:LABELS`` followed by ``LABELS2``, ``LABELS3``, ..., stripped."""
    out = [str(s).strip() for s in (_param(c3d, group, "LABELS") or [])]
    i = 2
    while (more := _param(c3d, group, f"LABELS{i}")) is not None:
        out += [str(s).strip() for s in more]
        i += 1
    return out


def _synthetic(c3d) -> int:
    value = _param(c3d, *SYNTHETIC_PARAMETER)
    if value is None:
        return 0
    flat = list(np.asarray(value, dtype=object).ravel())
    if not flat:
        return 0
    first = flat[0]
    if isinstance(first, str):
        return int(first.strip().lower() in ("1", "true", "yes"))
    try:
        return int(float(first) == 1.0)
    except (TypeError, ValueError):
        return 0


def _rate(value) -> float | None:
    try:
        rate = float(value)
    except (TypeError, ValueError):
        return None
    return rate if np.isfinite(rate) and rate > 0 else None


def _first_text(value, default: str = "") -> str:
    flat = list(np.asarray(value if value is not None else [], dtype=object).ravel())
    return str(flat[0]).strip() if flat else default


def _counted(points, rotations, ratio: int, frames: FrameCount | None, source: str):
    """The data cut to the frame count of the pre-check: ezc3d follows ``POINT:FRAMES``
    up to the end of the file, so it can read the padding of the last block as frames.
    ``ratio``: rotation samples per point frame."""
    if frames is None or frames.frames <= 0:
        return points, rotations
    n = frames.frames
    if points.shape[1]:
        if points.shape[0] < n:
            raise InputError(f"holds {points.shape[0]} frames of POINT data where {n} are "
                             "declared — is the file truncated?", source=source)
        points = points[:n]
    if rotations.shape[1]:
        rotations = rotations[:n * max(int(ratio), 1)]
    return points, rotations


def read_c3d(path: str | os.PathLike) -> C3DContent:
    """Read the markers and segment rotations of a C3D file.

    See the module docstring for what is read and in which convention.

    Returns
    -------
    C3DContent

    Raises
    ------
    InputError
        For a file that is missing, not a C3D, damaged or truncated, or whose labels do
        not match its data.
    """
    source = str(path)
    c3d, frames = _load(path)
    header = c3d["header"]

    pts = np.asarray(c3d["data"]["points"], dtype=float)
    n_points = pts.shape[1] if pts.ndim == 3 else 0
    pt_labels = _labels(c3d, "POINT")
    if len(pt_labels) > n_points and n_points:
        raise InputError(f"POINT:LABELS names {len(pt_labels)} markers but the data hold "
                         f"{n_points}", source=source)
    pt_labels += [""] * (n_points - len(pt_labels))
    points = (np.ascontiguousarray(np.moveaxis(pts[:3], (0, 1, 2), (2, 1, 0)))
              if n_points else np.empty((0, 0, 3)))

    rot = np.asarray(c3d["data"]["rotations"], dtype=float)
    rot_labels = _labels(c3d, "ROTATION")
    n_seg = rot.shape[2] if rot.ndim == 4 else 0
    if len(rot_labels) > n_seg and n_seg:
        raise InputError(f"ROTATION:LABELS names {len(rot_labels)} segments but the data "
                         f"hold {n_seg}", source=source)
    rot_labels += [""] * (n_seg - len(rot_labels))
    rotations = (np.ascontiguousarray(np.moveaxis(rot[:3, :3], (0, 1, 2, 3), (2, 3, 1, 0)))
                 if n_seg else np.empty((0, 0, 3, 3)))
    rot_header = header.get("rotations", {}) if n_seg else {}
    rate = _rate(header["points"]["frame_rate"])
    rot_rate = _rate(rot_header.get("frame_rate")) if n_seg else None
    ratio = round(rot_rate / rate) if rate and rot_rate else 1
    points, rotations = _counted(points, rotations, ratio, frames, source)

    return C3DContent(
        source=source, rate=rate,
        first_frame=int(header["points"]["first_frame"]),
        point_labels=tuple(pt_labels), points=points,
        point_units=_first_text(_param(c3d, "POINT", "UNITS"), "mm"),
        rotation_labels=tuple(rot_labels), rotations=rotations,
        rotation_rate=rot_rate,
        rotation_first_frame=int(rot_header.get("first_frame", 0)) if n_seg else 0,
        synthetic=_synthetic(c3d), frames=frames)


# --------------------------------------------------------------------------- writing


def _rate_and_first(time: np.ndarray) -> tuple[float, int]:
    if time.ndim != 1 or time.size < 2:
        raise ValueError("time needs at least 2 samples")
    if not np.isfinite(time).all():
        raise ValueError("time must be finite")
    span = time[-1] - time[0]
    if not span > 0:
        raise ValueError("time must increase")
    fs = float(np.round((time.size - 1) / span, 6))
    first = int(np.round(time[0] * fs))
    expected = (first + np.arange(time.size)) / fs
    if first < 0 or np.abs(time - expected).max() > 1e-3 / fs:
        raise ValueError("C3D needs uniformly sampled time starting at a non-negative "
                         "multiple of the sampling interval")
    return fs, first


def write_c3d(path: str | os.PathLike, time, t10, s1, *, synthetic: bool = False,
              markers: bool = True, rotations: bool = True) -> None:
    """Write a two-sensor recording as C3D, atomically.

    Parameters
    ----------
    path : path-like
        Output file (conventionally ``.c3d``).
    time : array (frame,)
        Uniformly sampled times, s; the rate and the first frame are derived from it.
    t10, s1 : arrays (frame, 3, 3)
        Sensor-to-lab rotation matrices (columns = sensor axes in the lab), the matrices of
        the sensor export. NaN elements are written as invalid markers / rotations.
    synthetic : bool
        Sets the ``TRUNKDYN:SYNTHETIC`` parameter to 1, read back as ``synthetic=1``.
    markers, rotations : bool
        Write the marker form (``T10_O/_X/_Y``, ``S1_O/_X/_Y``) and/or the ROTATION
        section (segments ``T10``, ``S1``). At least one is needed.
    """
    import ezc3d

    if not (markers or rotations):
        raise ValueError("write at least one of markers and rotations")
    time = np.asarray(time, dtype=float)
    fs, first = _rate_and_first(time)
    n = time.size
    if first + n > _MAX_FRAMES:
        raise ValueError(f"ezc3d writes at most {_MAX_FRAMES} frames (first frame + frames); "
                         f"got {first + n}")
    mats = {}
    for name, m in zip(SENSORS, (t10, s1)):
        m = np.asarray(m, dtype=float)
        if m.shape != (n, 3, 3):
            raise ValueError(f"{name} must have shape ({n}, 3, 3), got {m.shape}")
        mats[name] = m

    c = ezc3d.c3d()
    c["header"]["points"]["first_frame"] = first
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([fs])
    labels, cols = [], []
    if markers:
        for name in SENSORS:
            o = np.broadcast_to(np.asarray(_ORIGIN_MM[name]), (n, 3))
            m = mats[name]
            for suffix, pos in zip(MARKER_SUFFIXES,
                                   (o, o + _ARM_MM * m[:, :, 0], o + _ARM_MM * m[:, :, 1])):
                labels.append(name + suffix)
                cols.append(pos)
    points = np.zeros((4, len(cols), n))
    points[3] = 1.0
    for i, pos in enumerate(cols):
        points[:3, i, :] = pos.T
    residuals = np.zeros((1, len(cols), n))
    residuals[0][~np.isfinite(points[:3]).all(axis=0)] = -1.0
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    c["parameters"]["POINT"]["DESCRIPTIONS"]["value"] = [""] * len(labels)
    c.add_parameter("POINT", "UNITS", ["mm"])
    c["data"]["points"] = points
    c["data"]["meta_points"]["residuals"] = residuals
    if rotations:
        rot = np.zeros((4, 4, len(SENSORS), n))
        for i, name in enumerate(SENSORS):
            rot[:3, :3, i, :] = np.moveaxis(mats[name], 0, -1)
            rot[:3, 3, i, :] = np.asarray(_ORIGIN_MM[name])[:, None]
            rot[3, 3, i, :] = 1.0
        c["data"]["rotations"] = rot
        c.add_parameter("ROTATION", "LABELS", list(SENSORS))
    c.add_parameter(*SYNTHETIC_PARAMETER, int(bool(synthetic)),
                    "1: synthetic recording written by trunkdyn, not measured data")

    with atomic_path(path) as tmp:
        # ezc3d appends ".c3d" to a path that does not end with it, so write beside the
        # temporary file and move the result onto it.
        staged = tmp.with_name(tmp.name + ".c3d")
        try:
            c.write(str(staged))
            os.replace(staged, tmp)
        finally:
            with contextlib.suppress(FileNotFoundError):
                staged.unlink()
