"""Maximum finite-time Lyapunov exponent by Rosenstein, Collins & De Luca (1993)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..config import DEFAULTS
from ..errors import InputError
from .embedding import _check_int, as_series, embed, mean_period
from .native import kernel
from .neighbours import theiler_neighbors

__all__ = ["LyapunovResult", "max_lyapunov", "divergence_curve", "fit_slope"]

#: Defaults of :func:`max_lyapunov`: the study's ``stability`` section
#: (:class:`trunkdyn.config.Stability`, the dissertation's choices).
_S = DEFAULTS.stability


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
        ``⟨ln d_i(k)⟩`` averaged over the nearest-neighbour pairs (eq. 2.5).
    fit : tuple of float
        Fit window (start, end), s.
    dim, delay, theiler : int
        Embedding dimension, delay (samples) and Theiler window (samples) used.
    dt, cycle_period : float
        Sampling interval and cycle period, s.
    n_pairs : int
        Number of nearest-neighbour pairs (at step 0; with ``neighbours="all"`` later steps
        average the pairs still in the series).
    neighbours : str
        The pool of vectors and neighbours, ``"all"`` or ``"followable"``.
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
    neighbours: str = "all"

    def to_dict(self) -> dict:
        """Scalars, JSON-ready (the curve is left out; see :meth:`to_dataset`)."""
        return {"lambda_max": float(self.lambda_max),
                "lambda_per_cycle": float(self.lambda_per_cycle),
                "intercept": float(self.intercept), "fit_s": [float(v) for v in self.fit],
                "dimension": int(self.dim), "delay": int(self.delay),
                "theiler": int(self.theiler), "dt": float(self.dt),
                "cycle_period_s": float(self.cycle_period), "n_pairs": int(self.n_pairs),
                "neighbours": self.neighbours}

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
                     delay: int, *, n_vectors: int | None = None,
                     max_elements: int = 1 << 17) -> np.ndarray:
    """⟨ln d_i(k)⟩ for k = 0..horizon over pairs (i, neighbor[i]) (Rosenstein eq. 10).

    ``d_i(k)`` is the Euclidean distance between delay vectors ``i + k`` and
    ``neighbor[i] + k`` of ``x`` (dimension ``dim``, delay ``delay``). Pairs whose distance
    at step k is exactly zero are left out of that step's mean (their logarithm is −∞).

    ``n_vectors`` (the number of delay vectors of ``x``): each step k averages only the
    pairs that still exist, ``max(i, neighbor[i]) + k < n_vectors`` (Rosenstein et al.
    1993, with neighbours searched among all vectors); a step with no pair is −∞.
    Without it every pair must exist for the whole horizon (neighbours searched among the
    followable vectors only, as nolds and neurokit2 do).

    Neighbouring trajectories stay neighbours: consecutive points i, i+1, ... often have
    neighbours j, j+1, ... at the same offset δ = j − i. For such a run the pair (i+1,
    j+1) at step k *is* the pair (i, j) at step k+1, so all its distances lie on one
    diagonal, ``D_δ(s) = ‖Y(s) − Y(s+δ)‖``. The runs are grouped by offset and the
    overlapping stretches of each diagonal that they need (run length + horizon samples
    each) are merged, so every distinct distance — and its logarithm — is computed once:
    about half of Σ(run length + horizon) on the trunk and Lorenz series, instead of
    pairs × (horizon + 1). Each pair's ln d at every step is then added to the curve
    directly (no prefix sums), so the sums differ from the pair-by-pair ones only in
    their order (tests compare with nolds and the pairwise curve to 1e-12).

    The loops are compiled (C, or numba: :mod:`~.native`); ``np.log`` (vectorised) is
    applied to batches of
    about ``max_elements`` squared distances (at least one merged stretch, at most
    N + horizon samples), so memory is linear in N.
    """
    x = np.ascontiguousarray(x, dtype=float)
    nb = np.ascontiguousarray(neighbor, dtype=np.int64)
    dim = _check_int(dim, "embedding dimension", 1)
    delay = _check_int(delay, "delay", 1)
    horizon = _check_int(horizon, "horizon", 0)
    if x.ndim != 1 or nb.ndim != 1:
        raise InputError("the series and the neighbour indices must be one-dimensional")
    h1 = horizon + 1
    n = nb.size
    span = (dim - 1) * delay
    if n == 0:
        return np.full(h1, -np.inf)
    if n_vectors is None:
        limit = max(n, int(nb.max()) + 1) + horizon
        if nb.min() < 0 or limit + span > x.size:
            raise InputError("neighbour indices, horizon and embedding window run past the "
                             f"end of the series of {x.size} samples")
    else:
        limit = int(n_vectors)
        if nb.min() < 0 or max(n, int(nb.max()) + 1) > limit or limit + span > x.size:
            raise InputError(f"neighbour indices beyond the {limit} delay vectors, or more "
                             f"vectors than the series of {x.size} samples holds")
    ra, rl, order, ub, us, ul, ud = _curve_runs(nb, horizon, limit)
    cum = np.cumsum(ul)
    buf = np.empty(int(min(max(int(max_elements), int(ul.max())), cum[-1])))
    total = np.zeros(h1)
    count = np.zeros(h1, dtype=np.int64)
    lo = 0
    while lo < us.size:
        base = cum[lo - 1] if lo else 0
        hi = int(np.searchsorted(cum, base + buf.size, side="right"))
        used = _curve_d2(x, us, ul, ud, lo, hi, dim, delay, buf)
        with np.errstate(divide="ignore"):
            np.log(buf[:used], out=buf[:used])
        _curve_acc(buf, ra, rl, order, ub, us, ul, lo, hi, horizon, total, count)
        lo = hi
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, -np.inf)


def _curve_runs_kernel(nb, horizon, limit):
    """Runs of constant offset ``nb[i] − i`` and the merged diagonal stretches they need.

    Returns the runs (start ``ra``, length ``rl``), ``order`` (runs sorted by offset, then
    start) and the stretches: stretch u covers diagonal samples ``us[u] .. us[u] + ul[u]``
    of offset ``ud[u]`` and serves the runs ``order[ub[u]:ub[u + 1]]``. A stretch ends
    where one of its two vectors would pass the last of ``limit`` delay vectors.
    """
    n = nb.size
    nr = 1
    for i in range(1, n):
        if nb[i] - i != nb[i - 1] - (i - 1):
            nr += 1
    ra = np.empty(nr, np.int64)
    rl = np.empty(nr, np.int64)
    rd = np.empty(nr, np.int64)
    r = 0
    ra[0] = 0
    rd[0] = nb[0]
    for i in range(1, n):
        if nb[i] - i != rd[r]:
            rl[r] = i - ra[r]
            r += 1
            ra[r] = i
            rd[r] = nb[i] - i
    rl[r] = n - ra[r]
    order = np.argsort((rd + n) * (n + 1) + ra)
    ub = np.empty(nr + 1, np.int64)
    us = np.empty(nr, np.int64)
    ul = np.empty(nr, np.int64)
    ud = np.empty(nr, np.int64)
    nu = 0
    g = 0
    while g < nr:
        r0 = order[g]
        off = rd[r0]
        u0 = ra[r0]
        u1 = u0 + rl[r0] + horizon
        g1 = g + 1
        while g1 < nr:
            r1 = order[g1]
            if rd[r1] != off or ra[r1] > u1:
                break
            e1 = ra[r1] + rl[r1] + horizon
            if e1 > u1:
                u1 = e1
            g1 += 1
        cap = limit - off if off > 0 else limit
        if u1 > cap:
            u1 = cap
        ub[nu] = g
        us[nu] = u0
        ul[nu] = u1 - u0
        ud[nu] = off
        nu += 1
        g = g1
    ub[nu] = nr
    return ra, rl, order, ub[:nu + 1].copy(), us[:nu].copy(), ul[:nu].copy(), ud[:nu].copy()


def _curve_d2_kernel(x, us, ul, ud, u_lo, u_hi, dim, delay, buf):
    """Squared distances of stretches u_lo..u_hi−1, back to back in ``buf``.

    d²(s) = Σ_j (x[s + j·delay] − x[s + δ + j·delay])², summed over j in order from the
    squared differences of the scalar series along the diagonal (each computed once).
    """
    span = (dim - 1) * delay
    longest = 0
    for u in range(u_lo, u_hi):
        if ul[u] > longest:
            longest = ul[u]
    e = np.empty(longest + span)
    p = 0
    for u in range(u_lo, u_hi):
        u0 = us[u]
        ln = ul[u]
        xa = x[u0:u0 + ln + span]
        xb = x[u0 + ud[u]:u0 + ud[u] + ln + span]
        for v in range(ln + span):
            a = xa[v] - xb[v]
            e[v] = a * a
        out = buf[p:p + ln]
        for v in range(ln):
            out[v] = e[v]
        for j in range(1, dim):
            ej = e[j * delay:j * delay + ln]
            for v in range(ln):
                out[v] += ej[v]
        p += ln
    return p


def _curve_acc_kernel(buf, ra, rl, order, ub, us, ul, u_lo, u_hi, horizon, total, count):
    """Add every pair's ln d(k) to ``total[k]`` (and 1 to ``count[k]`` unless d(k) = 0).

    ``buf`` holds ln d² of stretches u_lo..u_hi−1 back to back (−∞ where d = 0); it is
    overwritten with ln d. A pair starting at stretch sample t is followed for
    ``min(horizon + 1, stretch length − t)`` steps (the stretch ends with the series).
    """
    h1 = horizon + 1
    p = 0
    for u in range(u_lo, u_hi):
        ln = ul[u]
        lg = buf[p:p + ln]
        zeros = False
        for v in range(ln):
            if lg[v] == -np.inf:
                zeros = True
                break
        if zeros:
            nz = np.empty(ln, np.int64)
            for v in range(ln):
                if lg[v] == -np.inf:
                    lg[v] = 0.0
                    nz[v] = 0
                else:
                    lg[v] = 0.5 * lg[v]
                    nz[v] = 1
        else:
            nz = np.empty(0, np.int64)
            for v in range(ln):
                lg[v] = 0.5 * lg[v]
        for g in range(ub[u], ub[u + 1]):
            r = order[g]
            o = ra[r] - us[u]
            rn = rl[r]
            for t in range(o, o + rn):
                m = ln - t
                if m > h1:
                    m = h1
                lt = lg[t:t + m]
                for k in range(m):
                    total[k] += lt[k]
            if zeros:
                for t in range(o, o + rn):
                    m = ln - t
                    if m > h1:
                        m = h1
                    zt = nz[t:t + m]
                    for k in range(m):
                        count[k] += zt[k]
            else:
                for k in range(h1):
                    c = ln - k - o
                    if c > rn:
                        c = rn
                    if c <= 0:
                        break
                    count[k] += c
        p += ln


_curve_runs = kernel("curve_runs", _curve_runs_kernel)
_curve_d2 = kernel("curve_d2", _curve_d2_kernel)
_curve_acc = kernel("curve_acc", _curve_acc_kernel)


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


def fit_slope(time: np.ndarray, curve: np.ndarray, fit_s: tuple, dt_s: float
              ) -> tuple[float, float]:
    """Least-squares (slope, intercept) of a divergence curve over the fit window ``fit_s``.

    The window holds the samples ``ceil(fit_s[0]/dt_s) .. floor(fit_s[1]/dt_s)`` (eq. 2.6);
    non-finite points (steps where every pair coincides) are left out. The slope is λmax
    (1/s) when ``time`` is in seconds: :func:`max_lyapunov` and the sensitivity analysis
    (other fit windows of the same curve) both call this.

    Raises
    ------
    InputError
        The window runs past the curve, or holds fewer than two finite points.
    """
    k0, k1 = int(np.ceil(fit_s[0] / dt_s - 1e-9)), _steps(fit_s[1], dt_s)
    if k1 >= curve.size:
        raise InputError(f"fit window {tuple(fit_s)} s runs past the divergence curve of "
                         f"{(curve.size - 1) * dt_s:g} s")
    sel = slice(k0, k1 + 1)
    ok = np.isfinite(curve[sel])
    if ok.sum() < 2:
        raise InputError("divergence curve is not finite over the fit window "
                         "(identical neighbours): the series has no variability")
    slope, intercept = np.polyfit(time[sel][ok], curve[sel][ok], 1)
    return float(slope), float(intercept)


def _checked(dim, delay, dt, horizon, fit, neighbours):
    """The checked (dimension, delay, horizon in samples, fit window) of :func:`max_lyapunov`."""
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
    k0, k1 = int(np.ceil(fit[0] / dt - 1e-9)), _steps(fit[1], dt)
    if k1 - k0 < 1:
        raise InputError(f"fit window {fit} s holds fewer than 2 samples at dt = {dt:g} s")
    if neighbours not in ("all", "followable"):
        raise InputError(f"neighbours must be 'all' or 'followable', got {neighbours!r}")
    return dim, delay, _steps(horizon, dt), fit


def max_lyapunov(x, *, dt_s: float = _S.dt_s, dim: int = _S.dim,
                 delay_samples: int = _S.delay_samples, theiler_samples: int | None = None,
                 horizon_s: float = _S.horizon_s, fit_s: tuple = _S.fit_s,
                 cycle_period_s: float | None = _S.cycle_period_s,
                 neighbours: str = _S.neighbours) -> LyapunovResult:
    """Maximum finite-time Lyapunov exponent λmax of a series (Rosenstein et al. 1993).

    The series is embedded (eq. 2.1) and every delay vector gets its nearest neighbour
    among the vectors more than ``theiler_samples`` samples away in time; ``⟨ln d(k)⟩`` is
    averaged over the pairs for k = 0..horizon_s/dt_s; λmax is the least-squares slope
    over ``fit_s`` (eq. 2.5-2.6). The keyword arguments are the fields of
    :class:`trunkdyn.config.Stability` (the defaults are its defaults):
    ``config.stability.feed(max_lyapunov, x)``.

    Which vectors take part is ``neighbours``:

    - ``"all"`` (default; Rosenstein et al. 1993): every vector, its neighbour searched
      among all vectors; step k averages the pairs whose two vectors are both still in
      the series k samples later. The curve up to step k, and so λmax for a given fit
      window, does not depend on the horizon, which only sets how far it is drawn.
    - ``"followable"`` (nolds ``lyap_r``, neurokit2): only the vectors that can be
      followed for the whole horizon, neighbours among those, every pair at every step.
      A longer horizon leaves fewer vectors, so λmax moves with the horizon.

    Parameters
    ----------
    x : array (N,)
        The series (e.g. x(t) of :func:`trunkdyn.kinematics.preprocess`).
    dt_s : float
        Sampling interval, s (default 1/150 s, Appendix B).
    dim : int
        Embedding dimension (default 6, Chapter 3).
    delay_samples : int
        Delay, samples (default 30 = 200 ms at 1/150 s, Chapter 3).
    theiler_samples : int, optional
        Theiler window, samples: neighbours closer in time are excluded. Default the mean
        period (reciprocal of the power spectrum's mean frequency, Rosenstein et al. 1993).
    horizon_s : float
        Length of the divergence curve, s (default 4 s, Appendix B).
    fit_s : (float, float)
        Fit window, s (default 0-1.5 s, Appendix B).
    cycle_period_s : float or None
        Period used for ``lambda_per_cycle``, s (default 2 s, the metronome's, Chapter 3);
        None: the mean period of the series × dt_s.
    neighbours : {"all", "followable"}
        The pool of vectors and neighbours, see above (default ``"all"``).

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
    dt, theiler, cycle_period = dt_s, theiler_samples, cycle_period_s
    x = as_series(x)
    dim, delay, h, fit = _checked(dim, delay_samples, dt, horizon_s, fit_s, neighbours)
    if theiler is None:
        theiler = mean_period(x)
    theiler = _check_int(theiler, "Theiler window", 0)
    n_vec = x.size - (dim - 1) * delay
    followable = n_vec - h
    if followable <= 2 * theiler + 1:
        need = (dim - 1) * delay + h + 2 * theiler + 2
        raise InputError(
            f"series of {x.size} samples is too short: dimension {dim} × delay {delay}, a "
            f"horizon of {h} samples and a Theiler window of {theiler} samples need at "
            f"least {need}")
    y = embed(x, dim, delay)
    if neighbours == "all":
        n_pairs = n_vec
        neighbor, _ = theiler_neighbors(y, theiler)
        curve = divergence_curve(x, neighbor, h, dim, delay, n_vectors=n_vec)
    else:
        n_pairs = followable
        neighbor, _ = theiler_neighbors(y[:n_pairs], theiler)
        curve = divergence_curve(x, neighbor, h, dim, delay)
    t = np.arange(h + 1) * dt
    slope, intercept = fit_slope(t, curve, fit, dt)
    if cycle_period is None:
        cycle_period = mean_period(x) * dt
    return LyapunovResult(lambda_max=float(slope), lambda_per_cycle=float(slope * cycle_period),
                          intercept=float(intercept), time=t, divergence=curve, fit=fit,
                          dim=dim, delay=delay, theiler=theiler, dt=float(dt),
                          cycle_period=float(cycle_period), n_pairs=int(n_pairs),
                          neighbours=neighbours)
