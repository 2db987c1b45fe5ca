"""Two-sensor recordings in C3D files, read and written with ``ezc3d``.

:func:`read_c3d` returns the same :class:`xarray.Dataset` as
:func:`trunkdyn.io.read_sensor_export`: both hand their arrays to
:func:`trunkdyn.io.validate.sensor_dataset`, which checks the time base and the rotation
matrices.

What is read
------------
The sensor orientations are taken from one of two places in the file. The ROTATION section
is used if it has both sensor labels; otherwise the markers are used:

1. **The ROTATION data section** (the C-Motion/Visual3D "ROTATION" data type). ezc3d 1.7
   reads it as ``c3d["data"]["rotations"]``, shaped (4, 4, segment, frame), with
   ``[row, col]`` homogeneous 4×4 matrices. The segment names come from ``ROTATION:LABELS``
   (then ``LABELS2``, ``LABELS3``, ... if there are more of them). The rate is the header's
   rotation rate, which is ``POINT:RATE × ROTATION:RATIO``; ezc3d works it out and it is
   used rather than ``ROTATION:RATE``, because ezc3d writes ``ROTATION:RATE`` equal to
   the point rate even when ``RATIO`` is not 1. The upper-left 3×3 block of the segments
   labelled ``t10`` and ``s1`` is used as it is. It is sensor-to-lab: its columns are the
   sensor axes in the lab frame. This is the Visual3D convention, the one
   :func:`write_c3d` writes, and the one the sensor export uses. The translation column and
   the bottom row are ignored. A rotation that the file marks as invalid (reliability < 0)
   is read by ezc3d as NaN. That is an error here, and the error names the frame.
2. **Markers (the POINT section)**. Each sensor is three markers:

   - ``<label>_O``: the sensor origin;
   - ``<label>_X``: a point on the sensor's x axis;
   - ``<label>_Y``: any point in the sensor's x-y plane, on the +y side.

   The orientation matrix has three columns. The first is the unit vector x̂ from O to X.
   The second is ŷ, the unit part of O→Y that is perpendicular to x̂ (Gram-Schmidt). The
   third is ẑ = x̂ × ŷ. So it is the sensor-to-lab matrix M = [x̂ ŷ ẑ], with the sensor
   axes as columns. The sensor export stores the same matrix row by row (R11 R12 R13 /
   R21 ...). The units of the marker positions play no part, because only directions are
   used. Marker positions are taken as ezc3d returns them: a marker with residual < 0 is
   invalid and comes back as NaN. A missing or NaN coordinate is an error, and so are
   markers that lie on one line (nearly collinear). Either error names the frame and the
   markers.

Labels are matched exactly, case-sensitive, with the spaces around them stripped. With
Vicon subject prefixes, pass them in: ``t10="Subj:T10"`` looks for the markers
``Subj:T10_O``, ``Subj:T10_X`` and ``Subj:T10_Y``. If a sensor can be found in neither
section, the error lists the rotation labels and the point labels that the file does have.
A label that appears twice is an error as well.

Time. Sample k has the time ``(first + k) / rate``. ``first`` is the header's first frame,
0-based, as ezc3d gives it (the C3D header's first frame minus 1). A file that starts at
frame 1 therefore starts at t = 0. Frames in error messages are C3D frame numbers,
``first + k + 1``, which are 1-based. By default the expected rate ``fs`` is the file's
rate. If ``fs`` is given and the file's rate differs from it by more than
:data:`~trunkdyn.io.validate.RATE_TOL`, an :class:`~trunkdyn.errors.InputError` is raised.

Attributes. The Dataset carries ``format="C3D"`` and ``c3d_content``, which is
``"ROTATION section"`` or ``"markers"``. It also carries ``synthetic``: 1 if the parameter
``TRUNKDYN:SYNTHETIC`` is 1 (the files that :func:`write_c3d` writes with
``synthetic=True``), 0 otherwise.

These are not read: analog channels, force platforms, events, other markers, and marker
residuals beyond the invalid flag.

Damaged files. The reader raises :class:`~trunkdyn.errors.InputError`, never an ezc3d
exception, for any of these:

- a path that is missing, a directory (ezc3d would hang on it) or an empty file;
- a file that ezc3d cannot parse;
- a parameter section whose records are inconsistent;
- a file shorter than its POINT or ROTATION data as declared by the header and the
  parameters.

The last two cases are checked by a small parser of the header and the parameters
before ezc3d opens the file. ezc3d 1.7 is not robust to them. It aborts the Python
process on a file that ends inside its ROTATION section. It can segfault or hang on an
inconsistent parameter section. On a file that ends inside its POINT section it silently
returns fewer frames. Fuzzing (900 files with random bytes of the header and
parameters overwritten) found no crash or hang that got past these checks. Still, a
damaged file that passes the checks could crash ezc3d itself.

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
import struct
from pathlib import Path

import numpy as np
import xarray as xr

from ..errors import InputError
from .atomic import atomic_path
from .validate import ORTHONORMAL_TOL, RATE_TOL, SENSORS, sensor_dataset

__all__ = ["MARKER_SUFFIXES", "SYNTHETIC_PARAMETER", "read_c3d", "write_c3d"]

#: Marker name suffixes: origin, point on the x axis, point in the x-y plane.
MARKER_SUFFIXES = ("_O", "_X", "_Y")
#: Parameter (group, name) that flags a synthetic recording when it is 1.
SYNTHETIC_PARAMETER = ("TRUNKDYN", "SYNTHETIC")

#: Markers closer to collinear than this (sine of the angle X-O-Y) define no axes.
_COLLINEAR_SIN = 1e-6
#: Marker geometry used by :func:`write_c3d`, mm.
_ARM_MM = 100.0
_ORIGIN_MM = {"T10": (0.0, 0.0, 450.0), "S1": (0.0, 0.0, 0.0)}
#: ezc3d 1.7 silently cuts a written file to this many frames (16-bit header field).
_MAX_FRAMES = 65535
#: At most this many labels are listed in an error message.
_MAX_LISTED = 40


# --------------------------------------------------------------------------- reading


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
    _precheck(p, source)
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - ezc3d is a dependency
        raise InputError("reading C3D needs the ezc3d package (pip install ezc3d)",
                         source=source) from None
    try:
        return ezc3d.c3d(str(p))
    except Exception as exc:  # ezc3d raises OSError, RuntimeError, ValueError, IndexError...
        detail = str(exc).replace(": iostream error", "").strip()
        raise InputError(f"is not a readable C3D file (ezc3d: {detail or type(exc).__name__})",
                         source=source) from None


class _Damaged(Exception):
    """The parameter section of a C3D file is structurally inconsistent."""


def _scan_parameters(path: Path) -> tuple[dict, int] | None:
    """Parse the C3D header and parameter section without ezc3d, checking its structure.

    Returns ``({(GROUP, NAME): first numeric value}, header frame count)``, or None if the
    file does not start like a C3D (ezc3d then reports the problem). Only numeric
    parameters (types byte, int16 and float) are kept. Raises :class:`_Damaged` when the
    records of the parameter section are inconsistent. That can be a record pointing
    outside the section, data or a description running into the next record, an
    unknown data type, more than 7 dimensions, or a name that is not printable ASCII.
    Parameters of an undefined group are ignored.
    """
    with open(path, "rb") as f:
        head = f.read(512)
        if len(head) < 512 or head[1] != 0x50 or head[0] < 2:
            return None
        f.seek((head[0] - 1) * 512)
        sec = f.read(4)
        if len(sec) < 4 or sec[3] not in (84, 85, 86):
            return None
        proc = sec[3]
        buf = sec + f.read(max(sec[2], 1) * 512 - 4)
    end = ">" if proc == 86 else "<"

    def number(kind: int, raw: bytes) -> float:
        if kind == 1:
            return float(raw[0])
        if kind == 2:
            return float(struct.unpack(end + "h", raw)[0])
        if proc == 85:  # DEC: swap the 16-bit words; the IEEE value is 4 times too large
            return struct.unpack("<f", raw[2:4] + raw[0:2])[0] / 4.0
        return struct.unpack(end + "f", raw)[0]

    first, last = struct.unpack(end + "HH", head[6:10])
    groups, params, pos = {}, {}, 4
    for _ in range(100_000):
        if pos + 2 > len(buf):
            break
        nchar = abs(struct.unpack("b", buf[pos:pos + 1])[0])
        gid = struct.unpack("b", buf[pos + 1:pos + 2])[0]
        if nchar == 0:
            break
        raw_name = buf[pos + 2:pos + 2 + nchar]
        if gid == 0 or len(raw_name) < nchar or not all(32 <= c < 127 for c in raw_name):
            raise _Damaged(f"unreadable record name at byte {pos}")
        name = raw_name.decode("ascii").strip().upper()
        off_at = pos + 2 + nchar
        if off_at + 2 > len(buf):
            raise _Damaged(f"record {name} runs past the parameter section")
        (offset,) = struct.unpack(end + "h", buf[off_at:off_at + 2])
        nxt = off_at + offset if offset > 0 else len(buf)
        if offset < 0 or nxt > len(buf):
            raise _Damaged(f"record {name} points outside the parameter section")
        body = off_at + 2
        if gid < 0:
            if body + 1 > nxt or body + 1 + buf[body] > nxt:
                raise _Damaged(f"group {name} overruns its record")
            groups[-gid] = name
        else:
            if body + 2 > nxt:
                raise _Damaged(f"parameter {name} overruns its record")
            kind = struct.unpack("b", buf[body:body + 1])[0]
            ndim = buf[body + 1]
            if kind not in (-1, 1, 2, 4) or ndim > 7:
                raise _Damaged(f"parameter {name} has type {kind} and {ndim} dimensions")
            data = body + 2 + ndim
            count = int(np.prod(list(buf[body + 2:data]), dtype=np.int64)) if ndim else 1
            desc = data + count * abs(kind)
            if data > nxt or desc + 1 > nxt or desc + 1 + buf[desc] > nxt:
                raise _Damaged(f"parameter {name} overruns its record")
            if kind != -1 and count > 0:
                value = number(kind, buf[data:data + kind])
                if kind == 2 and value < 0 and name in ("DATA_START", "USED", "FRAMES"):
                    value += 65536.0  # stored as int16, meant as unsigned
                params[(gid, name)] = value
        if offset == 0:
            break
        pos = nxt
    values = {(groups[g], n): v for (g, n), v in params.items() if g in groups}
    return values, int(last) - int(first) + 1


def _declared_ends(values: dict, nframes: int) -> list[tuple[str, float]]:
    """Declared end (bytes) of the POINT(+ANALOG) and ROTATION data, as lower bounds."""
    word = 4 if values.get(("POINT", "SCALE"), -1.0) < 0 else 2
    sections = []
    start = values.get(("POINT", "DATA_START"), 0.0)
    points = values.get(("POINT", "USED"), 0.0)
    analogs = values.get(("ANALOG", "USED"), 0.0)
    point_rate, analog_rate = values.get(("POINT", "RATE")), values.get(("ANALOG", "RATE"))
    per_frame = (round(analog_rate / point_rate)
                 if analog_rate and point_rate and analog_rate > point_rate else 1)
    if start > 0 and (points > 0 or analogs > 0):
        sections.append(("POINT", (start - 1) * 512
                         + nframes * (points * 4 + analogs * per_frame) * word))
    start = values.get(("ROTATION", "DATA_START"), 0.0)
    used = values.get(("ROTATION", "USED"), 0.0)
    if used > 0 and start > 0:
        ratio = values.get(("ROTATION", "RATIO"))
        if not ratio:
            rate = values.get(("ROTATION", "RATE"))
            ratio = round(rate / point_rate) if rate and point_rate else 1
        sections.append(("ROTATION", (start - 1) * 512
                         + nframes * max(int(ratio), 1) * used * 17 * word))
    return sections


def _precheck(path: Path, source: str) -> None:
    """Refuse, before ezc3d opens it, a file that would crash or mislead ezc3d.

    ezc3d 1.7 is not robust to damaged files. It aborts the Python process (an uncaught
    C++ exception) on a file that ends inside its ROTATION section. It can crash or hang
    on an inconsistent parameter section. On a file that ends inside its POINT section it
    returns fewer frames, or zeros, and says nothing. So the parameter section is first
    checked structurally (see :func:`_scan_parameters`). Then the file length is compared
    with lower bounds of the declared data, using the header's frame count:

    - POINT (and ANALOG) section: ``(POINT:DATA_START - 1) × 512 + frames ×
      (4 × POINT:USED + ANALOG:USED × analog samples per frame)`` words.
    - ROTATION section: ``(ROTATION:DATA_START - 1) × 512 + frames × RATIO ×
      ROTATION:USED × 17`` words (16 matrix elements and a reliability).

    A word is 4 bytes in a float file (``POINT:SCALE < 0``) and is counted as 2 bytes
    otherwise, the cautious choice. A file that does not start like a C3D is left to
    ezc3d, which reports it.
    """
    try:
        scan = _scan_parameters(path)
        if scan is None:
            return
        values, nframes = scan
        sections = _declared_ends(values, nframes) if nframes > 0 else []
    except _Damaged as exc:
        raise InputError(f"is a damaged C3D file: its parameter section is inconsistent "
                         f"({exc})", source=source) from None
    except (OSError, ValueError, IndexError, ArithmeticError, struct.error):
        return
    size = path.stat().st_size
    for name, expected in sections:
        if size < expected:
            raise InputError(
                f"file ends before the end of its {name} data ({size} bytes; the header "
                f"and parameters declare {nframes} frames, at least {int(expected)} bytes) — "
                "is the file truncated?", source=source)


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


def _listing(labels: list[str]) -> str:
    if not labels:
        return "none"
    shown = ", ".join(labels[:_MAX_LISTED])
    if len(labels) > _MAX_LISTED:
        shown += f", ... ({len(labels)} in all)"
    return shown


def _index(labels: list[str], name: str, *, what: str, source: str) -> int | None:
    """Position of ``name`` in ``labels``; None if absent; InputError if ambiguous."""
    hits = [i for i, lab in enumerate(labels) if lab == name]
    if len(hits) > 1:
        raise InputError(f"{what} label {name!r} appears {len(hits)} times; it is ambiguous",
                         source=source)
    return hits[0] if hits else None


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


def _rate(value, *, what: str, source: str) -> float:
    rate = float(value)
    if not np.isfinite(rate) or rate <= 0:
        raise InputError(f"{what} is {rate:g}; the file does not give a sampling rate",
                         source=source)
    return rate


def _from_rotations(c3d, idx: tuple[int, int], names: tuple[str, str], source: str):
    rot = np.asarray(c3d["data"]["rotations"], dtype=float)
    header = c3d["header"]["rotations"]
    first = int(header["first_frame"])
    rate = _rate(header["frame_rate"], what="the rotation rate (POINT:RATE × ROTATION:RATIO)",
                 source=source)
    mats = [np.moveaxis(rot[:3, :3, i, :], -1, 0) for i in idx]  # (frame, row, col)
    bad = [np.flatnonzero(~np.isfinite(m).all(axis=(1, 2))) for m in mats]
    if any(b.size for b in bad):
        k = min(int(b[0]) for b in bad if b.size)
        which = [n for n, b in zip(names, bad) if k in b]
        raise InputError(
            f"ROTATION segment(s) {', '.join(which)} have no data in this frame "
            f"(invalid/NaN rotation; {sum(b.size for b in bad)} segment-frame(s) in all)",
            source=source, where=f"frame {first + k + 1}")
    return mats, rate, first


def _from_markers(c3d, idx: dict[str, int], names: tuple[str, str], source: str):
    points = np.asarray(c3d["data"]["points"], dtype=float)
    header = c3d["header"]["points"]
    first = int(header["first_frame"])
    rate = _rate(header["frame_rate"], what="POINT:RATE", source=source)
    xyz = {m: np.moveaxis(points[:3, i, :], -1, 0) for m, i in idx.items()}  # (frame, 3)
    marker_names = list(idx)
    bad = np.stack([~np.isfinite(xyz[m]).all(axis=1) for m in marker_names])  # (marker, frame)
    if bad.any():
        k = int(np.flatnonzero(bad.any(axis=0))[0])
        which = [m for m, b in zip(marker_names, bad[:, k]) if b]
        raise InputError(
            f"marker(s) {', '.join(which)} missing in this frame (NaN or flagged invalid; "
            f"{int(bad.any(axis=0).sum())} frame(s) with missing markers in all)",
            source=source, where=f"frame {first + k + 1}")
    mats = []
    for name in names:
        o, x, y = (xyz[name + s] for s in MARKER_SUFFIXES)
        vx, vy = x - o, y - o
        lx = np.linalg.norm(vx, axis=1)
        ly = np.linalg.norm(vy, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            ex = vx / lx[:, None]
            perp = vy - np.einsum("fi,fi->f", vy, ex)[:, None] * ex
            lp = np.linalg.norm(perp, axis=1)
            degenerate = ~(lx > 0) | ~(ly > 0) | ~(lp > _COLLINEAR_SIN * ly)
            ey = perp / lp[:, None]
        if degenerate.any():
            k = int(np.flatnonzero(degenerate)[0])
            raise InputError(
                f"markers {name}_O, {name}_X, {name}_Y coincide or are collinear, so they "
                f"define no sensor axes ({int(degenerate.sum())} frame(s) in all)",
                source=source, where=f"frame {first + k + 1}")
        ez = np.cross(ex, ey)
        mats.append(np.stack([ex, ey, ez], axis=-1))  # columns = sensor axes in the lab
    return mats, rate, first


def read_c3d(path: str | os.PathLike, *, t10: str = "T10", s1: str = "S1",
             fs: float | None = None, tol: float = ORTHONORMAL_TOL) -> xr.Dataset:
    """Read and validate a two-sensor recording from a C3D file.

    See the module docstring for exactly what content is read and in which convention.

    Parameters
    ----------
    path : path-like
        The ``.c3d`` file.
    t10, s1 : str
        Labels of the T10 and S1 sensors: ROTATION segment labels, or the stem of the
        marker names ``<label>_O``, ``<label>_X``, ``<label>_Y``.
    fs : float, optional
        Expected sampling rate, Hz. Default: the file's rate.
    tol : float
        Orthonormality tolerance, see :data:`trunkdyn.io.validate.ORTHONORMAL_TOL`.

    Returns
    -------
    xarray.Dataset
        ``rotation`` (sensor, time, row, col), see :func:`trunkdyn.io.validate.sensor_dataset`;
        attrs ``format="C3D"``, ``c3d_content``, ``synthetic``.

    Raises
    ------
    InputError
        For a file that is missing, not a C3D or damaged, a sensor that is not in the file
        (the error lists the labels present), a missing/NaN/collinear marker or an invalid
        rotation (the error names the frame), the wrong sampling rate, or non-orthonormal
        matrices.
    """
    source = str(path)
    names = (str(t10).strip(), str(s1).strip())
    if names[0] == names[1]:
        raise InputError(f"the T10 and S1 sensors need different labels, both are {names[0]!r}",
                         source=source)
    c3d = _load(path)

    rot_labels = _labels(c3d, "ROTATION")
    rotations = c3d["data"]["rotations"]
    content = None
    if rot_labels and np.ndim(rotations) == 4 and rotations.shape[2] > 0:
        ridx = [_index(rot_labels, n, what="ROTATION", source=source) for n in names]
        if all(i is not None for i in ridx):
            if max(ridx) >= rotations.shape[2]:
                raise InputError(f"ROTATION:LABELS names {len(rot_labels)} segments but the "
                                 f"data hold {rotations.shape[2]}", source=source)
            mats, rate, first = _from_rotations(c3d, tuple(ridx), names, source)
            content = "ROTATION section"

    if content is None:
        pt_labels = _labels(c3d, "POINT")
        wanted = [n + s for n in names for s in MARKER_SUFFIXES]
        pidx = {m: _index(pt_labels, m, what="POINT", source=source) for m in wanted}
        missing = [m for m, i in pidx.items() if i is None]
        if missing:
            absent = [n for n in names if n not in rot_labels]
            rot_part = (f"ROTATION segment(s) {', '.join(map(repr, absent))}" if absent
                        else "ROTATION data")
            raise InputError(
                f"cannot find the sensors {names[0]!r} and {names[1]!r}: {rot_part} and "
                f"marker(s) {', '.join(missing)} are not in the file. Labels present: "
                f"ROTATION: {_listing(rot_labels)}; POINT: {_listing(pt_labels)}",
                source=source)
        n_points = np.shape(c3d["data"]["points"])[1]
        if max(pidx.values()) >= n_points:
            raise InputError(f"POINT:LABELS names {len(pt_labels)} markers but the data hold "
                             f"{n_points}", source=source)
        mats, rate, first = _from_markers(c3d, pidx, names, source)
        content = "markers"

    if fs is None:
        fs = rate
    elif abs(rate - float(fs)) > RATE_TOL * float(fs):
        raise InputError(f"sampling rate is {rate:g} Hz ({content}), expected {float(fs):g} Hz",
                         source=source)
    n = mats[0].shape[0]
    time = (first + np.arange(n)) / rate
    attrs = {"format": "C3D", "c3d_content": content, "synthetic": _synthetic(c3d)}
    return sensor_dataset(time, mats[0], mats[1], fs=float(fs), source=source,
                          frame_label=lambda k: f"frame {first + int(k) + 1}",
                          attrs=attrs, tol=tol)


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
