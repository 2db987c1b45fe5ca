"""Maximum finite-time Lyapunov exponent by Rosenstein, Collins & De Luca (1993)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..errors import InputError
from .embedding import _check_int, as_series, embed, mean_period, nearest_neighbors

__all__ = ["DT_S", "DIM", "DELAY_S", "DELAY_SAMPLES", "FIT_S", "HORIZON_S",
           "SAMPLES_PER_CYCLE", "LyapunovResult", "max_lyapunov", "divergence_curve"]

#: Nominal sampling interval of the resampled series, s. Appendix B plots the divergence
#: against ``sample / 150``: 6000 samples for 20 cycles of 2 s (300 samples per cycle,
#: Chapter 3) are 150 samples per second.
DT_S = 1.0 / 150.0
#: Embedding dimension used for every trial (Chapter 3: "n = 6").
DIM = 6
#: Delay used for every trial (Chapter 3: "Td = 200 msec"), s, and in samples at DT_S.
DELAY_S = 0.200
DELAY_SAMPLES = 30
#: Least-squares fit window of the divergence curve, s (Appendix B: ``time <= 1.5``).
FIT_S = (0.0, 1.5)
#: Length of the divergence curve, s (Appendix B plots it to 4: ``axis([0,4,...])``).
HORIZON_S = 4.0
#: Mean samples per movement cycle after resampling (Chapter 3: 6000 / 20).
SAMPLES_PER_CYCLE = 300


@dataclass(frozen=True)
class LyapunovResult:
    """Result of :func:`max_lyapunov`.

    Attributes
    ----------
    lambda_max : float
        Slope of the mean log-divergence over the fit window, per second (per unit of
        ``dt``).
    lambda_per_cycle : float
        ``lambda_max × cycle_period``.
    intercept : float
        Intercept of the fit, ln(distance units).
    time : ndarray
        Time of each divergence-curve point, ``k·dt`` for k = 0..horizon, s.
    divergence : ndarray
        ``⟨ln d_i(k)⟩`` averaged over all nearest-neighbour pairs (eq. 2.5).
    fit : tuple of float
        Fit window (start, end), s.
    dim, delay, theiler : int
        Embedding dimension, delay (samples) and Theiler window (samples) used.
    dt, cycle_period : float
        Sampling interval and cycle period, s.
    n_pairs : int
        Number of nearest-neighbour pairs averaged.
    """

    lambda_max: float
    lambda_per_cycle: float
    intercept: float
    time: np.ndarray
    divergence: np.ndarray
    fit: tuple
    dim: int
    delay: int
    theiler: int
    dt: float
    cycle_period: float
    n_pairs: int

    def to_dict(self) -> dict:
        """Scalars, JSON-ready (the curve is left out; see :meth:`to_dataset`)."""
        return {"lambda_max": float(self.lambda_max),
                "lambda_per_cycle": float(self.lambda_per_cycle),
                "intercept": float(self.intercept), "fit_s": [float(v) for v in self.fit],
                "dimension": int(self.dim), "delay": int(self.delay),
                "theiler": int(self.theiler), "dt": float(self.dt),
                "cycle_period_s": float(self.cycle_period), "n_pairs": int(self.n_pairs)}

    def to_dataset(self):
        """The divergence curve and the scalars as an :class:`xarray.Dataset`."""
        import xarray as xr  # only here: keeps `import trunkdyn.stability` light

        ds = xr.Dataset({"divergence": ("lag_time", self.divergence)},
                        coords={"lag_time": self.time})
        ds["lag_time"].attrs["units"] = "s"
        ds["divergence"].attrs.update(long_name="mean log divergence <ln d(k)>",
                                      units="ln(series units)")
        ds.attrs.update({k: v for k, v in self.to_dict().items() if k != "fit_s"})
        ds.attrs["fit_start_s"], ds.attrs["fit_end_s"] = self.fit
        return ds


def _steps(seconds: float, dt: float) -> int:
    return int(np.floor(seconds / dt + 1e-9))


def divergence_curve(x: np.ndarray, neighbor: np.ndarray, horizon: int, dim: int,
                     delay: int, *, max_elements: int = 32_768) -> np.ndarray:
    """⟨ln d_i(k)⟩ for k = 0..horizon over pairs (i, neighbor[i]) (Rosenstein eq. 10).

    ``d_i(k)`` is the Euclidean distance between delay vectors ``i + k`` and
    ``neighbor[i] + k`` of ``x`` (dimension ``dim``, delay ``delay``). Pairs whose distance
    at step k is exactly zero are left out of that step's mean (their logarithm is −∞).

    Neighbouring trajectories stay neighbours: consecutive points i, i+1, ... often have
    neighbours j, j+1, ... at the same offset δ = j − i. For such a run the pair (i+1,
    j+1) at step k *is* the pair (i, j) at step k+1, so all its distances lie on one
    diagonal, ``D_δ(s) = ‖Y(s) − Y(s+δ)‖``, and the run's contribution to step k is a
    sliding-window sum of ``ln D_δ`` — a difference of prefix sums. Each distinct distance
    is computed once: the work is Σ(run length + horizon) instead of pairs × horizon, with
    the same result (summation order aside; tests compare with nolds to 1e-12). Runs are
    processed in chunks of about ``max_elements`` distances, so memory is bounded
    independently of N. When runs are short (mean length < 2, e.g. for noise) the pairs
    are processed directly instead.
    """
    x = np.asarray(x, dtype=float)
    neighbor = np.asarray(neighbor, dtype=np.intp)
    n = neighbor.size
    offset = neighbor - np.arange(n)
    starts = np.r_[0, np.flatnonzero(np.diff(offset)) + 1]
    if n < 2 * starts.size:
        return _divergence_dense(x, neighbor, horizon, dim, delay)
    span = (dim - 1) * delay
    h1 = horizon + 1
    lens = np.diff(np.r_[starts, n])
    seg = lens + horizon                       # distances each run needs
    steps = np.arange(h1)
    total = np.zeros(h1)
    count = np.zeros(h1, dtype=np.int64)
    bounds = np.searchsorted(np.cumsum(seg), np.arange(max_elements, seg.sum(), max_elements),
                             side="right")
    for runs in np.split(np.arange(starts.size), np.unique(bounds)):
        if not runs.size:
            continue
        a, ln, sl = starts[runs], lens[runs], seg[runs]
        # Squared differences of the scalar series along each run's diagonal, over the
        # run's distances plus the embedding window: E[u] = (x[a+u] − x[a+δ+u])².
        ext = sl + span
        first_ext = np.cumsum(ext) - ext
        se = np.repeat(a - first_ext, ext) + np.arange(ext.sum())
        e = x[se] - x[se + np.repeat(offset[a], ext)]
        e *= e
        # d²(s) = Σ_j E[s + j·delay] (the dim delayed coordinates), summed as shifted
        # slices of the concatenated runs; only positions inside a run are kept.
        width = e.size - span
        full = e[:width].copy()
        for j in range(1, dim):
            full += e[j * delay:j * delay + width]
        first = np.cumsum(sl) - sl             # where each run's distances begin
        d2 = full[np.repeat(first_ext - first, sl) + np.arange(sl.sum())]
        nz = d2 > 0
        if nz.all():
            logd = 0.5 * np.log(d2)
        else:
            logd = np.where(nz, 0.5 * np.log(np.where(nz, d2, 1.0)), 0.0)
        # Centre each run's logs before the prefix sum so that rounding stays at the
        # scale of one run; the mean is added back per window.
        mu = np.add.reduceat(logd, first) / sl
        c = np.concatenate([[0.0], np.cumsum(logd - np.repeat(mu, sl))])
        lo = first[:, None] + steps[None, :]
        hi = lo + ln[:, None]
        total += ((c[hi] - c[lo]) + mu[:, None] * ln[:, None]).sum(axis=0)
        if nz.all():
            count += int(ln.sum())
        else:
            p = np.concatenate([[0], np.cumsum(nz)])
            count += (p[hi] - p[lo]).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, -np.inf)


def _divergence_dense(x: np.ndarray, neighbor: np.ndarray, horizon: int, dim: int,
                      delay: int, *, block: int | None = None) -> np.ndarray:
    """Divergence curve pair by pair, ``block`` steps at a time (for short runs)."""
    x = np.asarray(x, dtype=float)
    n = neighbor.size
    span = (dim - 1) * delay
    if block is None:
        block = int(min(horizon + 1, max(32, 4_000_000 // max(n, 1) - span)))
    out = np.empty(horizon + 1)
    for k0 in range(0, horizon + 1, block):
        nk = min(block, horizon + 1 - k0)
        win = sliding_window_view(x, nk + span)
        e = win[k0:k0 + n] - win[neighbor + k0]
        e *= e
        d2 = e[:, :nk].copy()
        for j in range(1, dim):
            d2 += e[:, j * delay:j * delay + nk]
        if d2.all():
            out[k0:k0 + nk] = 0.5 * np.log(d2).mean(axis=0)
            continue
        pos = d2 > 0
        logs = np.where(pos, 0.5 * np.log(np.where(pos, d2, 1.0)), 0.0)
        count = pos.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[k0:k0 + nk] = np.where(count > 0, logs.sum(axis=0) / count, -np.inf)
    return out


def max_lyapunov(x, *, dt: float = DT_S, dim: int = DIM, delay: int = DELAY_SAMPLES,
                 theiler: int | None = None, horizon: float = HORIZON_S,
                 fit: tuple = FIT_S, cycle_period: float | None = None) -> LyapunovResult:
    """Maximum finite-time Lyapunov exponent λmax of a series (Rosenstein et al. 1993).

    The series is embedded (eq. 2.1); every delay vector that can be followed for
    ``horizon`` seconds gets its nearest neighbour among those vectors more than
    ``theiler`` samples away in time; ``⟨ln d(k)⟩`` is averaged over all pairs for
    k = 0..horizon/dt; λmax is the least-squares slope over ``fit`` (eq. 2.5-2.6).

    Parameters
    ----------
    x : array (N,)
        The series (e.g. x(t) of :func:`trunkdyn.kinematics.preprocess`).
    dt : float
        Sampling interval, s (default 1/150 s, Appendix B).
    dim : int
        Embedding dimension (default 6, Chapter 3).
    delay : int
        Delay, samples (default 30 = 200 ms at 1/150 s, Chapter 3).
    theiler : int, optional
        Theiler window, samples: neighbours closer in time are excluded. Default the mean
        period (reciprocal of the power spectrum's mean frequency, Rosenstein et al. 1993).
    horizon : float
        Length of the divergence curve, s (default 4 s, Appendix B).
    fit : (float, float)
        Fit window, s (default 0-1.5 s, Appendix B).
    cycle_period : float, optional
        Period used for ``lambda_per_cycle``, s. Default the mean period × dt.

    Returns
    -------
    LyapunovResult
        ``lambda_max`` (per second), ``lambda_per_cycle`` and the whole divergence curve.

    Raises
    ------
    InputError
        Constant or non-finite series, bad parameters, or a series too short for the
        embedding, horizon and Theiler window.
    """
    x = as_series(x)
    dim = _check_int(dim, "embedding dimension", 1)
    delay = _check_int(delay, "delay", 1)
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"sampling interval dt must be positive, got {dt!r}")
    fit = (float(fit[0]), float(fit[1]))
    if not (0 <= fit[0] < fit[1]):
        raise InputError(f"fit window must satisfy 0 ≤ start < end, got {fit}")
    if not (np.isfinite(horizon) and horizon > 0):
        raise InputError(f"horizon must be positive, got {horizon!r}")
    if fit[1] > horizon + 1e-9:
        raise InputError(f"fit window ends at {fit[1]:g} s, after the horizon of "
                         f"{horizon:g} s")
    h = _steps(horizon, dt)
    k0, k1 = int(np.ceil(fit[0] / dt - 1e-9)), _steps(fit[1], dt)
    if k1 - k0 < 1:
        raise InputError(f"fit window {fit} s holds fewer than 2 samples at dt = {dt:g} s")
    if theiler is None:
        theiler = mean_period(x)
    theiler = _check_int(theiler, "Theiler window", 0)
    n_vec = x.size - (dim - 1) * delay
    n_pairs = n_vec - h
    if n_pairs <= 2 * theiler + 1:
        need = (dim - 1) * delay + h + 2 * theiler + 2
        raise InputError(
            f"series of {x.size} samples is too short: dimension {dim} × delay {delay}, a "
            f"horizon of {h} samples and a Theiler window of {theiler} samples need at "
            f"least {need}")
    y = embed(x, dim, delay)
    neighbor, _ = nearest_neighbors(y[:n_pairs], theiler)
    curve = divergence_curve(x, neighbor, h, dim, delay)
    t = np.arange(h + 1) * dt
    sel = slice(k0, k1 + 1)
    ok = np.isfinite(curve[sel])
    if ok.sum() < 2:
        raise InputError("divergence curve is not finite over the fit window "
                         "(identical neighbours): the series has no variability")
    slope, intercept = np.polyfit(t[sel][ok], curve[sel][ok], 1)
    if cycle_period is None:
        cycle_period = mean_period(x) * dt
    return LyapunovResult(lambda_max=float(slope), lambda_per_cycle=float(slope * cycle_period),
                          intercept=float(intercept), time=t, divergence=curve, fit=fit,
                          dim=dim, delay=delay, theiler=theiler, dt=float(dt),
                          cycle_period=float(cycle_period), n_pairs=int(n_pairs))
