"""One-dimensional series files for the ``delay``, ``dimension`` and ``lyapunov`` commands.

Accepted: a one-column CSV or text file (one number a line; a single non-numeric first
line is taken as a column name), ``-`` for the same on standard input, or a NumPy ``.npy``
file holding a 1-D array (or an (N, 1) array).
"""

from __future__ import annotations

import os
import sys

import numpy as np

from ..errors import InputError

__all__ = ["read_series"]


def _parse_text(text: str, source: str) -> np.ndarray:
    lines = [ln.strip() for ln in text.splitlines()]
    values = []
    first = True
    for k, ln in enumerate(lines, start=1):
        if not ln:
            continue
        cells = [c for c in ln.replace(";", ",").split(",")]
        if len(cells) != 1:
            raise InputError(f"has {len(cells)} columns, expected one", source=source,
                             where=f"line {k}")
        try:
            v = float(cells[0])
        except ValueError:
            if first:  # a column name
                first = False
                continue
            raise InputError(f"is not a number: {cells[0][:30]!r}", source=source,
                             where=f"line {k}") from None
        first = False
        if not np.isfinite(v):
            raise InputError(f"is {cells[0]!r} (missing or non-finite value)", source=source,
                             where=f"line {k}")
        values.append(v)
    return np.asarray(values, dtype=float)


def read_series(path: str | os.PathLike) -> np.ndarray:
    """Read a 1-D series (see module docstring); raise :class:`InputError` if malformed."""
    source = str(path)
    if source == "-":
        return _check(_parse_text(sys.stdin.read(), "<stdin>"), "<stdin>")
    if source.lower().endswith(".npy"):
        try:
            arr = np.load(source, allow_pickle=False)
        except FileNotFoundError:
            raise InputError("no such file", source=source) from None
        except ValueError as exc:
            raise InputError(f"is not a readable .npy array ({exc})", source=source) from None
        arr = np.asarray(arr)
        if arr.ndim == 2 and 1 in arr.shape:
            arr = arr.ravel()
        if arr.ndim != 1:
            raise InputError(f"holds an array of shape {arr.shape}, expected one dimension",
                             source=source)
        if not np.issubdtype(arr.dtype, np.number):
            raise InputError(f"holds {arr.dtype} values, expected numbers", source=source)
        arr = arr.astype(float)
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputError("holds a missing or non-finite value", source=source,
                             where=f"element {bad[0]}")
        return _check(arr, source)
    try:
        with open(source, encoding="utf-8", errors="replace") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise InputError("no such file", source=source) from None
    except IsADirectoryError:
        raise InputError("is a directory", source=source) from None
    return _check(_parse_text(text, source), source)


def _check(x: np.ndarray, source: str) -> np.ndarray:
    if x.size == 0:
        raise InputError("holds no numbers", source=source)
    return x
