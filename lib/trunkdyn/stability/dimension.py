"""Global false nearest neighbours (Kennel, Brown & Abarbanel 1992)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .embedding import _check_int, as_series, embed, mean_period, nearest_neighbors

__all__ = ["FNN_RTOL", "FNN_ATOL", "FNN_THRESHOLD", "FNN_MAX_DIM", "fnn", "fnn_dimension",
           "DimensionResult"]

#: Criterion 1 threshold R_tol on |x(i+dτ) − x(j+dτ)| / R_d(i) (Kennel et al. 1992: 10-15;
#: 15 as in their figures and TISEAN).
FNN_RTOL = 15.0
#: Criterion 2 threshold A_tol on R_{d+1}(i) / R_A with R_A the standard deviation of the
#: series (Kennel et al. 1992, eq. 5: A_tol = 2).
FNN_ATOL = 2.0
#: A fraction of false neighbours at or below this counts as "zero" (a trunkdyn choice:
#: 1 %; noise keeps the fraction from reaching exactly 0 in recorded data).
FNN_THRESHOLD = 0.01
#: Largest dimension examined.
FNN_MAX_DIM = 10


def fnn(x, delay: int, *, max_dim: int = FNN_MAX_DIM, rtol: float = FNN_RTOL,
        atol: float = FNN_ATOL, theiler: int | None = None,
        stop_below: float | None = None) -> np.ndarray:
    """Fraction of false nearest neighbours for dimensions d = 1..max_dim.

    A neighbour pair found in dimension d is false if either criterion of Kennel et al.
    (1992) holds: (1) ``|x(i+dτ) − x(j+dτ)| / R_d(i) > rtol`` or (2)
    ``R_{d+1}(i) / R_A > atol``. Neighbours are searched among points more than
    ``theiler`` samples apart (default: the mean period), since on finely sampled
    trajectories the temporally adjacent sample is otherwise always the neighbour and is
    never false.

    With ``stop_below``, dimensions after the first whose fraction is at or below it are
    not computed (NaN in the result).
    """
    x = as_series(x)
    delay = _check_int(delay, "delay", 1)
    max_dim = _check_int(max_dim, "maximum dimension", 1)
    if theiler is None:
        theiler = mean_period(x)
    r_a = np.std(x)
    out = np.full(max_dim, np.nan)
    for d in range(1, max_dim + 1):
        m = x.size - d * delay
        if m <= 2 * theiler + 1:
            raise InputError(f"series of {x.size} samples is too short for false nearest "
                             f"neighbours up to dimension {max_dim} with delay {delay} and "
                             f"Theiler window {theiler}")
        y = embed(x[: m + (d - 1) * delay], d, delay)
        j, r_d = nearest_neighbors(y, theiler)
        i = np.arange(m)
        extra = np.abs(x[i + d * delay] - x[j + d * delay])
        with np.errstate(divide="ignore", invalid="ignore"):
            crit1 = np.where(r_d > 0, extra / r_d, np.where(extra > 0, np.inf, 0.0)) > rtol
        crit2 = np.sqrt(r_d**2 + extra**2) / r_a > atol
        out[d - 1] = np.mean(crit1 | crit2)
        if stop_below is not None and out[d - 1] <= stop_below:
            break
    return out


@dataclass(frozen=True)
class DimensionResult:
    """Result of :func:`fnn_dimension`.

    Attributes
    ----------
    dimension : int
        First d whose false-neighbour fraction ≤ ``threshold``, else the d of the minimum.
    criterion : str
        ``"threshold"`` or ``"minimum"``.
    dims : ndarray
        1..max_dim.
    fraction : ndarray
        Fraction of false nearest neighbours per dimension.
    """

    dimension: int
    criterion: str
    dims: np.ndarray
    fraction: np.ndarray

    def to_dict(self) -> dict:
        return {"dimension": int(self.dimension), "criterion": self.criterion,
                "fnn_fraction": [None if np.isnan(v) else float(v) for v in self.fraction]}


def fnn_dimension(x, *, delay: int, max_dim: int = FNN_MAX_DIM, rtol: float = FNN_RTOL,
                  atol: float = FNN_ATOL, threshold: float = FNN_THRESHOLD,
                  theiler: int | None = None, full_curve: bool = True) -> DimensionResult:
    """Embedding dimension by global false nearest neighbours (Chapter 2, Fig. 2.3).

    The dissertation takes "the number of dimensions at which the false nearest neighbors
    are zero" (Ch. 2) or "a minimum" (Ch. 3): the first dimension whose fraction is at or
    below ``threshold``, or the dimension of the smallest fraction if none is.
    ``full_curve=False`` stops after that dimension (same answer, the rest of the curve is
    NaN), which is what the per-trial pipeline uses.
    """
    frac = fnn(x, delay, max_dim=max_dim, rtol=rtol, atol=atol, theiler=theiler,
               stop_below=None if full_curve else threshold)
    ok = np.flatnonzero(frac <= threshold)
    if ok.size:
        dim, crit = int(ok[0]) + 1, "threshold"
    else:
        dim, crit = int(np.nanargmin(frac)) + 1, "minimum"
    return DimensionResult(dimension=dim, criterion=crit, dims=np.arange(1, max_dim + 1),
                           fraction=frac)
