"""Checks of a C3D file's header and parameter section before ezc3d opens it.

ezc3d 1.7 is not robust to damaged files. It aborts the Python process (an uncaught C++
exception) on a file that ends inside its ROTATION section. It can crash or hang on an
inconsistent parameter section. On a file that ends inside its POINT section it returns
fewer frames, or zeros, and says nothing. :func:`precheck` therefore parses the header and
the parameters itself (:func:`scan_parameters`), checks their structure, works out the
number of frames and compares the file's length with the data that number declares.

The number of frames
--------------------
The header holds the first and last frame as 16-bit numbers; the parameter
``POINT:FRAMES`` holds the count again, and ezc3d reads that many frames. The two can
disagree: an Optotrak export (ezc3d's test file ``Optotrak.c3d``) says frames 1 to 1149
in its header and 29 in ``POINT:FRAMES``, and its length is exactly that of 29 frames.
Its ``POINT:FRAMES`` says 1149 as well, but the file's POINT data are exactly 29 whole
frames long, and those 29 frames are what ezc3d reads (it reads up to the end of the
file). So the count is, in this order:

1. ``POINT:FRAMES``, when the file is long enough for that many frames;
2. the header's count, when the file is long enough for it (ezc3d follows
   ``POINT:FRAMES`` and would read the padding of the last block as frames, so the
   reader keeps only this many);
3. the whole frames in the file, when the POINT data end exactly at the end of the file
   on a frame boundary, the file is not a whole number of 512-byte blocks (a writer that
   pads its last block, as C3D writers do, would have; a copy cut short usually stops at
   a block boundary) and there is no ROTATION section: the Optotrak case.

Anything else is a file shorter than the frames it declares, refused as truncated.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["FrameCount", "scan_parameters", "precheck"]


class _Damaged(Exception):
    """The parameter section of a C3D file is structurally inconsistent."""


def scan_parameters(path: Path) -> tuple[dict, int] | None:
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


def _point_layout(values: dict) -> tuple[float, float] | None:
    """(first byte, bytes per frame) of the POINT(+ANALOG) data, or None if there is none."""
    word = 4 if values.get(("POINT", "SCALE"), -1.0) < 0 else 2
    start = values.get(("POINT", "DATA_START"), 0.0)
    points = values.get(("POINT", "USED"), 0.0)
    analogs = values.get(("ANALOG", "USED"), 0.0)
    point_rate, analog_rate = values.get(("POINT", "RATE")), values.get(("ANALOG", "RATE"))
    per_frame = (round(analog_rate / point_rate)
                 if analog_rate and point_rate and analog_rate > point_rate else 1)
    if start > 0 and (points > 0 or analogs > 0):
        return (start - 1) * 512, (points * 4 + analogs * per_frame) * word
    return None


def _declared_ends(values: dict, nframes: int) -> list[tuple[str, float]]:
    """Declared end (bytes) of the POINT(+ANALOG) and ROTATION data, as lower bounds."""
    word = 4 if values.get(("POINT", "SCALE"), -1.0) < 0 else 2
    sections = []
    layout = _point_layout(values)
    if layout is not None:
        sections.append(("POINT", layout[0] + nframes * layout[1]))
    point_rate = values.get(("POINT", "RATE"))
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


def _whole_frames(values: dict, size: int) -> int | None:
    """Frames in a file whose POINT data end exactly at its end, on a frame boundary, and
    that is not a whole number of 512-byte blocks (None otherwise, or if the file has a
    ROTATION section). A C3D writer pads its last block; a file that ends inside a block
    was not padded, and a copy cut short usually stops at a block boundary."""
    layout = _point_layout(values)
    if layout is None or values.get(("ROTATION", "USED"), 0.0) > 0 or size % 512 == 0:
        return None
    start, per_frame = layout
    data = size - start
    if per_frame <= 0 or data <= 0 or data % per_frame:
        return None
    return int(data // per_frame)


@dataclass(frozen=True)
class FrameCount:
    """What :func:`precheck` found: ``frames`` (the count to read), ``basis`` (where it
    comes from: ``"POINT:FRAMES"``, ``"header"`` or ``"file length"``), and the declared
    ``header_frames`` (the header's last − first + 1) and ``point_frames``
    (``POINT:FRAMES``, or None)."""

    frames: int
    basis: str
    header_frames: int
    point_frames: int | None


def _frame_count(values: dict, header_frames: int, size: int, source: str) -> FrameCount:
    """The frame count to trust (module docstring) and the check of the file's length."""
    declared = values.get(("POINT", "FRAMES"))
    point_frames = int(declared) if declared is not None and declared > 0 else None

    def fits(n: int) -> bool:
        return all(size >= end for _, end in _declared_ends(values, n))

    def count(n: int, basis: str) -> FrameCount:
        return FrameCount(frames=n, basis=basis, header_frames=header_frames,
                          point_frames=point_frames)

    try:
        if point_frames is not None and fits(point_frames):
            return count(point_frames, "POINT:FRAMES")
        if header_frames > 0 and fits(header_frames):
            return count(header_frames, "header")
        whole = _whole_frames(values, size)
        wanted = point_frames if point_frames is not None else header_frames
        if wanted <= 0:
            return count(max(header_frames, 0), "header")
        if whole is not None and 0 < whole < wanted:
            return count(whole, "file length")
        name, expected = next((nm, end) for nm, end in _declared_ends(values, wanted)
                              if size < end)
    except (ValueError, ArithmeticError, StopIteration):
        return count(max(header_frames, 0), "header")
    said = (f"POINT:FRAMES declares {wanted} frames" if point_frames is not None
            else f"the header declares {wanted} frames")
    raise InputError(
        f"file ends before the end of its {name} data ({size} bytes; {said}, at least "
        f"{int(expected)} bytes, and it does not end on a whole frame) — is the file "
        "truncated?", source=source)


def precheck(path: Path, source: str) -> FrameCount | None:
    """Refuse, before ezc3d opens it, a file that would crash or mislead ezc3d.

    The parameter section is checked structurally (see :func:`scan_parameters`). Then the
    file length is compared with lower bounds of the declared data for the frame count of
    the module docstring:

    - POINT (and ANALOG) section: ``(POINT:DATA_START - 1) × 512 + frames ×
      (4 × POINT:USED + ANALOG:USED × analog samples per frame)`` words.
    - ROTATION section: ``(ROTATION:DATA_START - 1) × 512 + frames × RATIO ×
      ROTATION:USED × 17`` words (16 matrix elements and a reliability).

    A word is 4 bytes in a float file (``POINT:SCALE < 0``) and is counted as 2 bytes
    otherwise, the cautious choice. A file that does not start like a C3D is left to
    ezc3d, which reports it (None is returned).

    Returns
    -------
    FrameCount or None
    """
    try:
        scan = scan_parameters(path)
    except _Damaged as exc:
        raise InputError(f"is a damaged C3D file: its parameter section is inconsistent "
                         f"({exc})", source=source) from None
    except (OSError, ValueError, IndexError, ArithmeticError, struct.error):
        return None
    if scan is None:
        return None
    values, header_frames = scan
    return _frame_count(values, header_frames, path.stat().st_size, source)
