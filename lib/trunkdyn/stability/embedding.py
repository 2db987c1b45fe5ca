"""Method-of-delays reconstruction (eq. 2.1 / 3.1) and checks shared by the estimators."""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.spatial import cKDTree

from ..errors import InputError

__all__ = ["embed", "as_series", "mean_period", "nearest_neighbors"]


def as_series(x, *, name: str = "series") -> np.ndarray:
    """Return ``x`` as a finite, non-constant 1-D float array or raise :class:`InputError`."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise InputError(f"{name} must be one-dimensional, got shape {x.shape}")
    if x.size < 3:
        raise InputError(f"{name} has {x.size} samples; at least 3 are needed")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise InputError(f"{name} has a missing or non-finite value at sample {bad[0]}")
    if np.ptp(x) == 0 or np.std(x) <= 1e-12 * max(1.0, np.abs(x).max()):
        raise InputError(f"{name} is constant: there are no dynamics to analyse")
    return x


def _check_int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < minimum:
        raise InputError(f"{name} must be an integer ≥ {minimum}, got {value!r}")
    return int(value)


def embed(x, dim: int, delay: int) -> np.ndarray:
    """Delay vectors ``Y(t) = [x(t), x(t+Td), ..., x(t+(n−1)Td)]`` (eq. 2.1).

    Parameters
    ----------
    x : array (N,)
        The series.
    dim : int
        Embedding dimension n.
    delay : int
        Delay Td in samples.

    Returns
    -------
    ndarray (N − (n−1)·Td, n)
        A read-only strided view of ``x`` (no copy).
    """
    x = np.asarray(x, dtype=float)
    dim = _check_int(dim, "embedding dimension", 1)
    delay = _check_int(delay, "delay", 1)
    span = (dim - 1) * delay
    if x.size <= span:
        raise InputError(f"series of {x.size} samples is shorter than the embedding window "
                         f"(dimension {dim} × delay {delay} samples needs more than {span})")
    return sliding_window_view(x, span + 1)[:, ::delay]


def mean_period(x) -> int:
    """Mean period in samples: reciprocal of the mean frequency of the power spectrum.

    Rosenstein et al. (1993, Sec. 3) use it as the minimum temporal separation of nearest
    neighbours; trunkdyn uses it as the default Theiler window.
    """
    x = np.asarray(x, float)
    spec = np.abs(np.fft.rfft(x - x.mean())) ** 2
    freq = np.fft.rfftfreq(x.size)
    total = spec[1:].sum()
    if total <= 0:
        raise InputError("series is constant: its mean period is undefined")
    return int(np.ceil(1.0 / ((freq[1:] * spec[1:]).sum() / total)))


def nearest_neighbors(points: np.ndarray, theiler: int, *, k0: int = 4,
                      chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Exact nearest neighbour of every point among points more than ``theiler`` samples away.

    A :class:`scipy.spatial.cKDTree` is queried for the ``k`` nearest points; rows whose
    ``k`` candidates all lie inside the window ``|i − j| ≤ theiler`` are queried again with
    ``4k`` candidates, and so on. Since the window holds at most ``2·theiler + 1`` points,
    ``k = 2·theiler + 2`` always contains the answer, so the result is exact (ties go to
    the candidate the tree returns first). The first ``k`` is ``k0`` = 4: on a finely
    sampled trajectory the closest points are the temporal neighbours i ± 1, so the answer
    is typically the 2nd-4th candidate (measured on the trunk and Lorenz series; 4 was the
    fastest start). Memory is linear in the number of points.

    Returns
    -------
    index : ndarray of int (M,)
    distance : ndarray (M,)
    """
    pts = np.ascontiguousarray(points, dtype=float)
    m = pts.shape[0]
    theiler = _check_int(theiler, "Theiler window", 0)
    if m <= 2 * theiler + 1:
        raise InputError(f"{m} delay vectors leave no neighbour outside the Theiler window "
                         f"of {theiler} samples; the series is too short")
    tree = cKDTree(pts)
    kmax = min(m, 2 * theiler + 2)
    index = np.full(m, -1, dtype=np.intp)
    dist = np.full(m, np.inf)
    todo = np.arange(m)
    k = min(max(int(k0), 2), kmax)
    while todo.size:
        still = []
        for lo in range(0, todo.size, chunk):
            rows = todo[lo:lo + chunk]
            d, j = tree.query(pts[rows], k=k)
            d = d.reshape(rows.size, -1)
            j = j.reshape(rows.size, -1)
            valid = np.abs(j - rows[:, None]) > theiler
            has = valid.any(axis=1)
            first = np.argmax(valid, axis=1)
            hit = np.flatnonzero(has)
            index[rows[hit]] = j[hit, first[hit]]
            dist[rows[hit]] = d[hit, first[hit]]
            still.append(rows[~has])
        todo = np.concatenate(still) if still else np.array([], dtype=np.intp)
        if k >= kmax:
            break
        k = min(4 * k, kmax)
    if todo.size:  # pragma: no cover - impossible by the window bound above
        raise RuntimeError("nearest-neighbour search left points without a neighbour")
    return index, dist
