"""OpenSim Storage files (``.sto``, ``.mot``): written and read from the format.

The format (OpenSim's ``Storage`` and ``TimeSeriesTable`` file adapters, version 1): a
header of lines, the first one the table's name, then ``key=value`` lines — ``version=1``,
``nRows``, ``nColumns`` (the time column included), ``inDegrees=yes|no`` (whether the
rotational columns are in degrees) and any others (OpenSim 4 adds ``DataType`` and
``OpenSimVersion``) — closed by ``endheader``; then one line of column labels, ``time``
first, and ``nRows`` lines of numbers, all tab-separated.

:func:`write_storage` writes one such file atomically (``repr``-exact numbers, so a
round trip gives the same floats) and :func:`write_cycle` a solved model cycle as three of
them; :func:`read_storage` reads one back, or an OpenSim
inverse-kinematics ``.mot`` file, checking the header against the table (rows, columns,
increasing times, numbers everywhere), each problem an :class:`~trunkdyn.errors.InputError`
naming the file and the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .atomic import atomic_path

__all__ = ["Storage", "write_storage", "read_storage", "write_cycle"]


@dataclass(frozen=True)
class Storage:
    """One OpenSim Storage table.

    Attributes
    ----------
    name : str
        The table's name (the header's first line).
    time : ndarray (n,)
        s.
    columns : dict of str → ndarray (n,)
        Every column but time, in file order.
    in_degrees : bool
        The header's ``inDegrees``: rotational columns are in degrees.
    header : dict of str → str
        Every ``key=value`` line of the header (``version``, ``nRows``, ...).
    """

    name: str
    time: np.ndarray
    columns: dict
    in_degrees: bool
    header: dict = field(default_factory=dict)


def _number(x) -> str:
    v = float(x)
    if not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Inf" if v > 0 else "-Inf")
    return repr(v)


def write_storage(path, time, columns: dict, *, name: str, in_degrees: bool,
                  extra_header: dict | None = None) -> Path:
    """Write an OpenSim Storage file (module docstring), atomically.

    ``columns`` maps labels (no tabs or line breaks; not ``time``) to arrays as long as
    ``time``, which must increase. ``extra_header`` adds ``key=value`` lines (e.g.
    ``{"DataType": "double"}``). Returns the path.
    """
    t = np.asarray(time, float).ravel()
    if t.size and not np.all(np.diff(t) > 0):
        raise InputError("the times of a Storage file must increase", source=str(path))
    labels = list(columns)
    for label in labels:
        if not label or any(c in label for c in "\t\r\n") or label == "time":
            raise InputError(f"column label {label!r} cannot be written (no tab, line break "
                             "or 'time')", source=str(path))
    data = [np.asarray(columns[k], float).ravel() for k in labels]
    for label, col in zip(labels, data):
        if col.size != t.size:
            raise InputError(f"column {label!r} has {col.size} values for {t.size} times",
                             source=str(path))
    if any(c in name for c in "\r\n") or "=" in name:
        raise InputError(f"table name {name!r} cannot be written", source=str(path))
    lines = [name, "version=1", f"nRows={t.size}", f"nColumns={len(labels) + 1}",
             f"inDegrees={'yes' if in_degrees else 'no'}"]
    lines += [f"{k}={v}" for k, v in (extra_header or {}).items()]
    lines += ["endheader", "\t".join(["time", *labels])]
    for i in range(t.size):
        lines.append("\t".join([_number(t[i]), *(_number(col[i]) for col in data)]))
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)


def _split(line: str) -> list[str]:
    return line.split("\t") if "\t" in line else line.split()


def read_storage(path) -> Storage:
    """Read an OpenSim Storage (``.sto``) or motion (``.mot``) file (module docstring)."""
    from .validate import read_text_file

    src = str(path)
    lines = read_text_file(path, "an OpenSim Storage file").splitlines()
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    except StopIteration:
        raise InputError("no 'endheader' line: not an OpenSim Storage file", source=src) from None
    name, header = "", {}
    for i, line in enumerate(lines[:end]):
        if "=" in line:
            key, value = line.split("=", 1)
            header[key.strip()] = value.strip()
        elif i == 0:
            name = line.strip()
    rows = [line for line in lines[end + 1:] if line.strip()]
    if not rows:
        raise InputError("no column labels after 'endheader'", source=src, where=f"line {end + 2}")
    labels = [s.strip() for s in _split(rows[0])]
    if labels[0].lower() != "time":
        raise InputError(f"the first column is {labels[0]!r}, not 'time'", source=src,
                         where=f"line {end + 2}")
    if len(set(labels)) != len(labels):
        raise InputError("a column label appears twice", source=src, where=f"line {end + 2}")
    values = np.empty((len(rows) - 1, len(labels)))
    for r, line in enumerate(rows[1:]):
        fields = _split(line)
        where = f"line {end + 3 + r}"
        if len(fields) != len(labels):
            raise InputError(f"{len(fields)} values for {len(labels)} columns", source=src,
                             where=where)
        try:
            values[r] = [float(f) for f in fields]
        except ValueError:
            raise InputError("a value is not a number", source=src, where=where) from None
    _check_header(header, values.shape, src)
    t = values[:, 0]
    if not np.all(np.isfinite(t)) or (t.size > 1 and not np.all(np.diff(t) > 0)):
        raise InputError("the times do not increase", source=src)
    deg = header.get("inDegrees", "no").strip().lower()
    if deg not in ("yes", "no"):
        raise InputError(f"inDegrees={deg!r}: expected yes or no", source=src)
    return Storage(name, t, {k: values[:, j] for j, k in enumerate(labels) if j > 0},
                   deg == "yes", header)


def _check_header(header: dict, shape: tuple, src: str) -> None:
    """The header's ``nRows`` and ``nColumns``, where given, agree with the table."""
    for key, actual in (("nRows", shape[0]), ("nColumns", shape[1])):
        if key not in header:
            continue
        try:
            stated = int(header[key])
        except ValueError:
            raise InputError(f"{key}={header[key]!r} is not a whole number", source=src) from None
        if stated != actual:
            raise InputError(f"the header says {key}={stated}, the table has {actual}",
                             source=src)


def write_cycle(ds, directory, *, stem: str | None = None) -> list[Path]:
    """A solved model cycle (a ``muscle_forces`` Dataset) as OpenSim files in ``directory``:
    ``<stem>_activations.sto`` (0-1 per muscle), ``<stem>_forces.sto`` (tension per muscle,
    N) and ``<stem>_coordinates.mot`` (the model's 18 coordinates, named as its ``dof``:
    rotations in degrees, translations in m, ``inDegrees=yes``). ``stem`` defaults to
    ``sub<subject>``. Returns the paths written."""
    directory = Path(directory)
    stem = stem or f"sub{int(ds.attrs.get('subject', 0))}"
    t = np.asarray(ds["time"].values, float)
    muscles = [str(m) for m in ds["muscle"].values]
    note = {"trunkdyn": "SYNTHETIC kinematics" if int(ds.attrs.get("synthetic", 0))
            else "measured kinematics"}
    act = {m: ds["activation"].values[:, i] for i, m in enumerate(muscles)}
    force = {m: ds["tension_N"].values[:, i] for i, m in enumerate(muscles)}
    coords = {}
    for b, body in enumerate(str(x) for x in ds["body"].values):
        coords[f"theta_{body}"] = np.rad2deg(ds["theta_rad"].values[:, b])
        coords[f"y_{body}"] = ds["y_m"].values[:, b]
        coords[f"z_{body}"] = ds["z_m"].values[:, b]
    return [
        write_storage(directory / f"{stem}_activations.sto", t, act,
                      name=f"{stem} activations", in_degrees=False, extra_header=note),
        write_storage(directory / f"{stem}_forces.sto", t, force,
                      name=f"{stem} muscle forces (N)", in_degrees=False, extra_header=note),
        write_storage(directory / f"{stem}_coordinates.mot", t, coords,
                      name=f"{stem} coordinates", in_degrees=True, extra_header=note),
    ]
