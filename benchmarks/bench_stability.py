#!/usr/bin/env python
"""Benchmark of trunkdyn's stability estimators against nolds and neurokit2.

Run from the repository root::

    .venv/bin/python benchmarks/bench_stability.py            # full run (~10-15 min)
    .venv/bin/python benchmarks/bench_stability.py --quick    # no cohort, no N=20000 peers

What it measures (see benchmarks/README.md for the details and the caveats):

1. Test series: a SYNTHETIC trunk-like series x(t) (trunkdyn.synth trial → sensor export
   file → read back → trunkdyn.kinematics.preprocess) at N = 6000 and N = 20000, and the
   Lorenz x-series (σ=10, ρ=28, β=8/3, dt=0.01) at the same lengths.
2. λmax (Rosenstein 1993) at identical settings: dim 6, lag 30, Theiler window W = the
   series' mean period (trunkdyn.stability.mean_period), trajectory of H = 225 steps
   (1.5 s at dt = 1/150), fit over the whole trajectory 0..H by plain least squares —
   trunkdyn.stability.max_lyapunov vs nolds.lyap_r vs neurokit2.complexity_lyapunov, with
   trunkdyn both in the peers' pool of neighbours (``followable``, the same curve) and in
   its default one (every vector, Rosenstein et al. 1993; timed against the same peers).
   Every λ run is timed in its own subprocess (so each method's peak RSS is measured
   and the multi-GB N×N matrices of the peers never sit in the parent).
3. AMI delay + FNN dimension: trunkdyn.stability.ami_delay / fnn_dimension vs
   neurokit2.complexity_delay("fraser1986") / complexity_dimension("fnn", "afnn").
4. Peak memory (ru_maxrss and tracemalloc) and wall time of trunkdyn's max_lyapunov at
   N = 20000, in a subprocess; with every vector, at N = 6000 and 20000 (linear in N).
5. Whole-cohort throughput: trunkdyn.stages.synth.synth (160 SYNTHETIC trials) then
   trunkdyn.stages.cohort.analyze_cohort(workers=2).

It is a benchmark, not a test: nothing is asserted on times. The summary table is printed
and written as JSON (``--json``, default benchmarks/out/stability.json).
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
import warnings
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "stability.json"

# Settings shared by every λmax estimator (identical for trunkdyn, nolds and neurokit2).
DIM = 6                 # embedding dimension n (Chapter 3)
LAG = 30                # delay Td, samples (200 ms at 1/150 s, Chapter 3)
DT_TRUNK = 1.0 / 150.0  # nominal sampling interval of the resampled trunk series, s
H_STEPS = 225           # trajectory / horizon = fit window, steps (1.5 s at 1/150 s)
DT_LORENZ = 0.01
FNN_MAX_DIM = 10
AMI_MAX_LAG = 1000      # trunkdyn's default max_lag for N >= 4000: min(N // 4, 1000)
FNN_RTOL, FNN_ATOL = 15.0, 2.0  # trunkdyn defaults (Kennel et al. 1992)

SLOW_RUN_S = 60.0       # a peer run longer than this is not repeated
MAX_PEER_GIB = 10.0     # a peer whose N×N matrices would need more than this is skipped
CURVE_TOL = 1e-9        # max |Δ<ln d(k)>| accepted as "the same curve"
RESULT_TAG = "@@BENCH_RESULT@@ "

MIB = 1024.0 * 1024.0
GIB = 1024.0 * MIB


# ----------------------------------------------------------------------------- helpers

def _maxrss_mib(who=resource.RUSAGE_SELF) -> float:
    """ru_maxrss in MiB (Linux reports KiB)."""
    return resource.getrusage(who).ru_maxrss / 1024.0


def _quiet_imports():
    """nolds imports pkg_resources, which warns on import; keep the output readable."""
    warnings.filterwarnings("ignore", message="pkg_resources is deprecated")


def best_of(fn, repeats: int, slow_s: float | None = None):
    """Run ``fn`` up to ``repeats`` times; return (best time, all times, last result).

    If ``slow_s`` is given and a run takes longer than that, no further run is made.
    """
    times, out = [], None
    for _ in range(repeats):
        gc.collect()
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if slow_s is not None and times[-1] > slow_s:
            break
    return min(times), times, out


def _fmt_s(t):
    if t is None:
        return "-"
    return f"{t:.4f}" if t < 0.1 else f"{t:.3f}" if t < 100 else f"{t:.1f}"


def _fmt_pct(p):
    return "-" if p is None else f"{p:.2e}" if abs(p) < 0.01 else f"{p:.3f}"


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version
    out = {"python": platform.python_version()}
    for pkg in ("trunkdyn", "numpy", "scipy", "scikit-learn", "nolds", "neurokit2"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def _blas_threads() -> list:
    try:
        import threadpoolctl
        import scipy.spatial  # noqa: F401  (load scipy's BLAS too)
        return [{"api": d.get("internal_api"), "lib": d.get("prefix"),
                 "threads": d.get("num_threads")} for d in threadpoolctl.threadpool_info()]
    except Exception as exc:  # pragma: no cover - informational only
        return [{"error": str(exc)}]


def _loadavg() -> list | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:  # pragma: no cover
        return None


def _git_state() -> dict:
    """Commit of the work tree and the library files that differ from it (traceability)."""
    root = HERE.parent

    def git(*a):
        try:
            return subprocess.run(["git", "-C", str(root), *a], capture_output=True, text=True,
                                  timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""
    return {"commit": git("rev-parse", "HEAD") or None,
            "lib_changes": [ln for ln in git("status", "--porcelain", "--", "lib").splitlines()]}


def _mem_available_gib() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024 / GIB
    except OSError:
        pass
    return None


# ----------------------------------------------------------------------------- series

def trunk_series(workdir: Path, n: int) -> tuple[np.ndarray, dict]:
    """SYNTHETIC trunk-like series x(t) of ``n`` samples at ~300 samples per cycle.

    N = 6000 is exactly the dissertation's chain: one 60-s synthetic trial (subject 1,
    before/symmetric/constrained/r1), written as a sensor export, read back and
    preprocessed with the defaults (drop 5, keep 20 cycles, resample to 6000).

    N = 20000 keeps the same sampling density instead of stretching the same 20 cycles
    3.3× finer (which would change what lag 30 and a 225-step horizon mean in movement
    time): the same subject and condition is simulated for 160 s, and 67 cycles are kept
    and resampled to 20000 samples (298.5 samples per cycle against 300). It is what a
    2.7-minute recording would give; no trials are concatenated, so there are no seams.
    """
    from trunkdyn.io import read_sensor_export, write_sensor_export
    from trunkdyn.kinematics import preprocess
    from trunkdyn.config import Synth
    from trunkdyn.synth.cohort import simulate_trial, trial_rotations

    if n == 6000:
        duration, keep = 60.0, 20
    else:
        keep = int(round(n / 300.0))
        duration = float(np.ceil((keep + 10) * 1.92 / 10.0) * 10.0 + 10.0)
    p = Synth(duration_s=duration)
    sim = simulate_trial(p, 1, "before", "symmetric", "constrained", 1)
    t10, s1 = trial_rotations(p, sim)
    path = workdir / f"trunk_{n}.exp"
    write_sensor_export(path, sim["time"], t10, s1, header={
        "synthetic": 1, "note": "SYNTHETIC DATA generated by trunkdyn.synth (benchmark)",
        "sampling_rate_hz": f"{p.fs_hz:g}"})
    ds = read_sensor_export(path)
    pre = preprocess(ds, keep=keep, n_samples=n)
    info = {"source": (f"SYNTHETIC trial S01 before_symmetric_constrained_r1, {duration:g} s at "
                       f"{p.fs_hz:g} Hz -> sensor export -> read_sensor_export -> "
                       f"preprocess(keep={keep}, n_samples={n})"),
            "cycles_detected": int(len(pre.bounds) - 1), "cycles_kept": keep,
            "samples_per_cycle": n / keep, "span_s": pre.span_s}
    return pre.x, info


def lorenz_series(n: int, dt: float = DT_LORENZ, transient_s: float = 20.0) -> np.ndarray:
    """x(t) of the Lorenz system (σ=10, ρ=28, β=8/3) sampled at ``dt`` after a transient."""
    from scipy.integrate import solve_ivp

    def rhs(_t, u):
        return [10.0 * (u[1] - u[0]), u[0] * (28.0 - u[2]) - u[1], u[0] * u[1] - 8.0 / 3.0 * u[2]]

    m = int(round(transient_s / dt))
    t = np.arange(m + n) * dt
    sol = solve_ivp(rhs, (0.0, t[-1]), [1.0, 1.0, 1.0], method="DOP853", t_eval=t,
                    rtol=1e-10, atol=1e-12)
    return np.ascontiguousarray(sol.y[0, m:])


# ----------------------------------------------------------------------------- λmax

def _lyap_callable(method: str, dt: float, theiler: int, h: int):
    """A function x -> (λ per second, divergence curve k = 0..h) for one implementation.

    ``trunkdyn`` is max_lyapunov with the peers' pool of neighbours (``followable``: the
    vectors that can be followed for the whole horizon), so that the three compute the
    same curve; ``trunkdyn-all`` is its default pool (every vector, Rosenstein et al.
    1993), a different estimate on the same series, timed against the same peers."""
    if method in ("trunkdyn", "trunkdyn-all"):
        from trunkdyn.stability import max_lyapunov
        horizon = h * dt
        pool = "all" if method == "trunkdyn-all" else "followable"

        def run(x):
            r = max_lyapunov(x, dt_s=dt, dim=DIM, delay_samples=LAG, theiler_samples=theiler,
                             horizon_s=horizon, fit_s=(0.0, horizon), neighbours=pool)
            if r.divergence.size != h + 1:
                raise RuntimeError(f"trunkdyn horizon gave {r.divergence.size - 1} steps, not {h}")
            return r.lambda_max, r.divergence
    elif method == "nolds":
        _quiet_imports()
        import nolds

        def run(x):
            le, (ks, div, _poly) = nolds.lyap_r(x, emb_dim=DIM, lag=LAG, min_tsep=theiler,
                                                tau=dt, trajectory_len=h + 1, fit="poly",
                                                fit_offset=0, debug_data=True)
            if ks.size != h + 1:  # -inf points were dropped
                div = np.full(h + 1, np.nan)
            return float(le), div
    elif method == "neurokit2":
        import neurokit2 as nk

        def run(x):
            # No sampling-rate argument: the slope is per sample, so it is divided by dt.
            slope, info = nk.complexity_lyapunov(x, delay=LAG, dimension=DIM,
                                                 method="rosenstein1993",
                                                 separation=int(theiler),
                                                 len_trajectory=h + 1)
            div = np.asarray(info["Divergence_Rate"], float)
            if div.size != h + 1:
                div = np.full(h + 1, np.nan)
            return float(slope) / dt, div
    else:
        raise ValueError(method)
    return run


def peer_matrix_bytes(method: str, n: int) -> float:
    """Peak bytes of a peer's dense distance matrices for an n-sample series (m vectors).

    nolds builds a Python list of m rows, then np.array copies it (2 × m² float64), and
    tests isfinite on the ntraj² block (m² bool): 17·m² in theory, ≈ 21·m² measured here
    (8.0 GiB peak RSS at N = 20000, heap fragmentation of the row list). neurokit2 gets
    the matrix from sklearn's euclidean_distances, whose ``-2 * (X @ X.T)`` holds two m²
    float64 at once: 16·m² (6.0 GiB measured at N = 20000).
    """
    m = n - (DIM - 1) * LAG
    return (21.0 if method == "nolds" else 16.0) * m * m


def child_main(spec: dict) -> dict:
    """Body of a measurement subprocess (``--_child JSON``)."""
    x = np.load(spec["npy"])
    rec = {"method": spec["method"], "n": int(x.size)}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _quiet_imports()
        run = _lyap_callable(spec["method"], spec["dt"], spec["theiler"], spec["h"])
        rec["rss_before_mib"] = _maxrss_mib()
        best, times, (lam, curve) = best_of(lambda: run(x), spec["repeats"], spec["slow_s"])
        rec["rss_peak_mib"] = _maxrss_mib()
        if spec.get("tracemalloc"):
            tracemalloc.start()
            tracemalloc.reset_peak()
            run(x)
            _cur, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            rec["tracemalloc_peak_mib"] = peak / MIB
    rec.update(best_s=best, times_s=times, lambda_=float(lam),
               curve=[float(v) for v in curve],
               warnings=sorted({f"{w.category.__name__}: {w.message}" for w in caught
                                if "pkg_resources" not in str(w.message)}))
    return rec


def run_child(spec: dict, env: dict | None = None) -> dict:
    """Run :func:`child_main` in a fresh interpreter; return its record (+ wall time).

    ``env``: variables added to the child's environment (e.g. ``NUMBA_CACHE_DIR``).
    """
    cmd = [sys.executable, str(Path(__file__).resolve()), "--_child", json.dumps(spec)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True,
                          env=None if env is None else {**os.environ, **env})
    wall = time.perf_counter() - t0
    rec = None
    for line in proc.stdout.splitlines():
        if line.startswith(RESULT_TAG):
            rec = json.loads(line[len(RESULT_TAG):])
    if proc.returncode != 0 or rec is None:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        return {"method": spec["method"], "error": f"exit {proc.returncode}: " + " | ".join(tail)}
    rec["process_wall_s"] = wall
    rec["rusage_children_maxrss_mib"] = _maxrss_mib(resource.RUSAGE_CHILDREN)
    return rec


# ----------------------------------------------------------------------------- AMI + FNN

def bench_ami_fnn(x: np.ndarray, theiler: int, repeats: int, slow_s: float) -> dict:
    import neurokit2 as nk
    from trunkdyn.stability import ami_delay, fnn_dimension

    out = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        b, t, r = best_of(lambda: ami_delay(x, max_lag=AMI_MAX_LAG), max(repeats, 5))
        out["trunkdyn_ami"] = {"best_s": b, "times_s": t, "delay": r.delay,
                               "criterion": r.criterion}
        b, t, r = best_of(lambda: fnn_dimension(x, delay_samples=LAG, max_dim=FNN_MAX_DIM,
                                                theiler_samples=theiler), max(repeats, 5))
        out["trunkdyn_fnn"] = {"best_s": b, "times_s": t, "dimension": r.dimension,
                               "criterion": r.criterion, "fraction": r.fraction.tolist()}
        frac_td = r.fraction
        b, t, r = best_of(lambda: nk.complexity_delay(x, delay_max=AMI_MAX_LAG,
                                                      method="fraser1986"), repeats, slow_s)
        out["nk_delay"] = {"best_s": b, "times_s": t, "delay": int(r[0])}
        b, t, r = best_of(lambda: nk.complexity_dimension(
            x, delay=LAG, dimension_max=FNN_MAX_DIM, method="fnn", R=FNN_RTOL, A=FNN_ATOL,
            metric="euclidean", window=int(theiler)), repeats, slow_s)
        f3 = np.asarray(r[1]["f3"], float)
        out["nk_fnn"] = {"best_s": b, "times_s": t, "returned": int(r[0]),
                         "fraction": f3.tolist(),
                         "max_abs_diff_vs_trunkdyn": float(np.max(np.abs(f3 - frac_td)))}
        b, t, r = best_of(lambda: nk.complexity_dimension(
            x, delay=LAG, dimension_max=FNN_MAX_DIM, method="afnn", window=int(theiler)),
            repeats, slow_s)
        out["nk_afnn"] = {"best_s": b, "times_s": t, "returned": int(r[0]),
                          "E1": np.asarray(r[1]["E1"], float).tolist()}
    out["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    return out


# ----------------------------------------------------------------------------- cohort

def bench_cohort(workdir: Path, workers: int) -> dict:
    from trunkdyn import kinematics as kin
    from trunkdyn import stability as st
    from trunkdyn.segments import read_recording
    from trunkdyn.config import DEFAULTS
    from trunkdyn.stages.cohort import analyze_cohort
    from trunkdyn.stages.synth import synth

    config = DEFAULTS
    raw = workdir / "cohort"
    t0 = time.perf_counter()
    info = synth(raw, config)
    t_synth = time.perf_counter() - t0

    # Per-stage time of one trial, serial, with the pipeline's settings (horizon 4 s).
    one = sorted(raw.glob("*/*.exp"))[0]
    pp, sp = config.preprocess, config.stability
    stages = {}
    b, _, ds = best_of(lambda: read_recording(one), 3)
    stages["read_recording"] = b
    b, _, pre = best_of(lambda: pp.feed(kin.preprocess, ds), 3)
    stages["preprocess"] = b
    x = pre.x
    theiler = st.mean_period(x)
    stages["ami_delay"] = best_of(lambda: sp.ami.feed(st.ami_delay, x), 3)[0]
    stages["fnn_dimension"] = best_of(lambda: sp.fnn.feed(
        st.fnn_dimension, x, delay_samples=sp.delay_samples, theiler_samples=theiler), 3)[0]
    stages["max_lyapunov"] = best_of(lambda: sp.feed(st.max_lyapunov, x,
                                                     theiler_samples=theiler), 3)[0]

    t0 = time.perf_counter()
    table = analyze_cohort(raw, config, workers=workers)
    t_an = time.perf_counter() - t0
    return {"trials": int(len(table)), "subjects": int(info["subjects"]),
            "synth_stage_s": t_synth, "analyze_cohort_s": t_an, "workers": workers,
            "trials_per_s": len(table) / t_an,
            "cpu_s_per_trial_upper": workers * t_an / len(table),
            "one_trial_stages_s": stages,
            "lambda_max_mean": float(table["lambda_max"].mean()),
            "lambda_max_sd": float(table["lambda_max"].std())}


# ----------------------------------------------------------------------------- main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="skip the whole-cohort run and the peers at N = 20000")
    ap.add_argument("--json", default=str(DEFAULT_JSON), metavar="PATH",
                    help=f"where to write the results (default {DEFAULT_JSON.relative_to(HERE.parent)})")
    ap.add_argument("--repeats", type=int, default=3,
                    help="timed repeats per measurement, best taken (min 3; trunkdyn: min 5)")
    ap.add_argument("--workers", type=int, default=2, help="processes for analyze_cohort")
    ap.add_argument("--_child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args._child:
        rec = child_main(json.loads(args._child))
        print(RESULT_TAG + json.dumps(rec), flush=True)
        return 0

    repeats = max(3, args.repeats)
    t_start = time.perf_counter()
    meta = {"started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "host": platform.node(), "cpus": os.cpu_count(), "quick": bool(args.quick),
            "versions": _versions(), "blas": _blas_threads(),
            "mem_available_gib": _mem_available_gib(), "loadavg_start": _loadavg(),
            "git": _git_state(),
            "settings": {"dim": DIM, "lag": LAG, "h_steps": H_STEPS, "dt_trunk": DT_TRUNK,
                         "dt_lorenz": DT_LORENZ, "fit": "0..H steps, np.polyfit degree 1",
                         "theiler": "trunkdyn.stability.mean_period(x) of each series",
                         "repeats": repeats, "slow_run_s": SLOW_RUN_S,
                         "max_peer_gib": MAX_PEER_GIB}}
    print("trunkdyn stability benchmark" + (" (--quick)" if args.quick else ""))
    print(f"  {meta['started_utc']}  {meta['cpus']} CPUs  python {meta['versions']['python']}  "
          + "  ".join(f"{k} {v}" for k, v in meta["versions"].items() if k != "python"))
    print(f"  load average at start {meta['loadavg_start']} (other processes on the machine "
          f"skew times), {meta['mem_available_gib']:.1f} GiB available; git "
          f"{(meta['git']['commit'] or '?')[:10]}, modified library files: "
          f"{len(meta['git']['lib_changes'])}")
    print("  BLAS: " + ", ".join(f"{b.get('lib')} ({b.get('api')}) {b.get('threads')} threads"
                                 for b in meta["blas"]) + "  (environment left as is)")
    print(f"  λmax settings: dim={DIM}, lag={LAG}, trajectory H={H_STEPS} steps "
          f"(+1 points: k=0..H), fit k=0..H by least squares, Theiler W = mean period; "
          f"best of {repeats} (trunkdyn: best of {max(repeats, 5)}), a run > {SLOW_RUN_S:g} s "
          "is not repeated")

    from trunkdyn.stability import mean_period

    results = {"meta": meta, "series": {}, "lyapunov": [], "memory": {}, "cold_start": None,
               "ami_fnn": {}, "cohort": None, "summary": []}
    with tempfile.TemporaryDirectory(prefix="bench_stability_") as tmp:
        work = Path(tmp)

        # 1. series ----------------------------------------------------------------
        print("\n[1] Test series")
        series = {}
        lor = lorenz_series(20000)
        for n in (6000, 20000):
            x, info = trunk_series(work, n)
            series[f"trunk-{n}"] = (x, DT_TRUNK, info)
            series[f"lorenz-{n}"] = (lor[:n].copy(), DT_LORENZ, {
                "source": "Lorenz x(t), σ=10 ρ=28 β=8/3, DOP853 rtol 1e-10, dt 0.01, "
                          f"x0=(1,1,1), 20 s transient dropped, first {n} samples"})
        for name, (x, dt, info) in series.items():
            w = mean_period(x)
            info.update(n=int(x.size), dt=dt, theiler=int(w),
                        sha256=hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest())
            np.save(work / f"{name}.npy", x)
            results["series"][name] = info
            print(f"  {name:<12} N={x.size:<6} dt={dt:.6g} s  W={w:<4d} "
                  f"sha256 {info['sha256'][:12]}  {info['source']}")
        t_note = ("  trunk dt is the nominal 1/150 s of the dissertation; H = 225 steps = "
                  "1.5 s there (Appendix B fit window) and 2.25 s on the Lorenz series")
        print(t_note)

        def spec(name, method, **kw):
            x, dt, info = series[name]
            return dict(dict(method=method, npy=str(work / f"{name}.npy"), dt=dt,
                             theiler=info["theiler"], h=H_STEPS,
                             repeats=max(repeats, 5) if method.startswith("trunkdyn") else repeats,
                             slow_s=SLOW_RUN_S), **kw)

        # 4 (first, so that RUSAGE_CHILDREN is this child's own peak) -------------------
        print("\n[4] trunkdyn.max_lyapunov at N = 20000: peak memory and wall time "
              f"(own subprocess; load {_loadavg()})")
        mem = {}
        for name in ("trunk-20000", "lorenz-20000"):
            rec = run_child(spec(name, "trunkdyn", tracemalloc=True))
            mem[name] = rec
            if "error" in rec:
                print(f"  {name}: FAILED {rec['error']}")
                continue
            print(f"  {name:<12} wall {_fmt_s(rec['best_s'])} s (best of {len(rec['times_s'])}: "
                  + ", ".join(f"{t:.3f}" for t in rec["times_s"]) + ")"
                  f"  ru_maxrss {rec['rss_peak_mib']:.1f} MiB (before the calls "
                  f"{rec['rss_before_mib']:.1f}, +{rec['rss_peak_mib'] - rec['rss_before_mib']:.1f})"
                  f"  RUSAGE_CHILDREN {rec['rusage_children_maxrss_mib']:.1f} MiB"
                  f"  tracemalloc peak {rec['tracemalloc_peak_mib']:.1f} MiB")
        print("  (RUSAGE_CHILDREN is the largest child so far: it is this measurement's own "
              "only for the first child; ru_maxrss includes the interpreter and imports)")
        # The default pool (every vector): memory at both lengths, to show it is linear in N.
        mem_all = {}
        for name in ("trunk-6000", "trunk-20000", "lorenz-6000", "lorenz-20000"):
            rec = run_child(spec(name, "trunkdyn-all", tracemalloc=True))
            mem_all[name] = rec
            if "error" in rec:
                print(f"  {name} (every vector): FAILED {rec['error']}")
                continue
            print(f"  {name:<12} every vector (default): wall {_fmt_s(rec['best_s'])} s, "
                  f"tracemalloc peak {rec['tracemalloc_peak_mib']:.2f} MiB, ru_maxrss +"
                  f"{rec['rss_peak_mib'] - rec['rss_before_mib']:.1f} MiB")
        for kind in ("trunk", "lorenz"):
            a, b = mem_all.get(f"{kind}-6000", {}), mem_all.get(f"{kind}-20000", {})
            if "tracemalloc_peak_mib" in a and "tracemalloc_peak_mib" in b:
                print(f"  {kind}: tracemalloc peak ratio N=20000 / N=6000 = "
                      f"{b['tracemalloc_peak_mib'] / a['tracemalloc_peak_mib']:.2f} "
                      f"(N ratio 3.33: linear)")
        results["memory"] = {k: {kk: v for kk, v in r.items() if kk != "curve"}
                             for k, r in mem.items()}
        results["memory_every_vector"] = {k: {kk: v for kk, v in r.items() if kk != "curve"}
                                          for k, r in mem_all.items()}
        # max_lyapunov's loops are C kernels compiled once per machine into the cache
        # (numba kernels where no C compiler is). Every measurement above and below is in
        # a fresh interpreter, so its first call pays the kernels' loading (best-of
        # excludes it; it is printed). Once, with empty caches: the compile.
        with tempfile.TemporaryDirectory(prefix="kernels_cold_") as cold_dir:
            cold = run_child(spec("trunk-6000", "trunkdyn", repeats=1),
                             env={"NUMBA_CACHE_DIR": cold_dir, "TRUNKDYN_CACHE": cold_dir})
        if "error" in cold:
            print(f"  cold start: FAILED {cold['error']}")
        else:
            print(f"  cold start (empty caches, trunk-6000): first call "
                  f"{_fmt_s(cold['times_s'][0])} s = compilation of the kernels "
                  "(once per machine; later processes load them from the cache)")
        results["cold_start"] = {k: v for k, v in cold.items() if k != "curve"}

        # 2. λmax --------------------------------------------------------------------
        print("\n[2] λmax (Rosenstein) at identical settings, each method in its own "
              f"subprocess (load {_loadavg()})")
        for name in series:
            x, dt, info = series[name]
            n = x.size
            recs = {}
            for method in ("trunkdyn", "trunkdyn-all", "nolds", "neurokit2"):
                if method == "trunkdyn" and name in mem and "error" not in mem[name]:
                    recs[method] = mem[name]  # same run: timing + memory
                    continue
                if method == "trunkdyn-all" and name in mem_all and "error" not in mem_all[name]:
                    recs[method] = mem_all[name]
                    continue
                if not method.startswith("trunkdyn"):
                    need = peer_matrix_bytes(method, n) / GIB
                    if args.quick and n > 6000:
                        recs[method] = {"method": method, "skipped": "--quick"}
                        continue
                    avail = _mem_available_gib()
                    if need > MAX_PEER_GIB or (avail is not None and need > 0.8 * avail):
                        recs[method] = {"method": method, "skipped":
                                        f"needs ≈{need:.1f} GiB for its N×N matrices "
                                        f"(limit {MAX_PEER_GIB:g} GiB, available {avail:.1f})"}
                        continue
                recs[method] = run_child(spec(name, method))
            td = recs["trunkdyn"]
            print(f"  {name} (N={n}, W={info['theiler']}):")
            for method, rec in recs.items():
                row = {"section": "lambda_max", "series": name, "n": n, "method": method}
                if "skipped" in rec or "error" in rec:
                    why = rec.get("skipped") or rec.get("error")
                    print(f"    {method:<10} skipped: {why}")
                    row.update(value=None, note=why)
                    results["summary"].append(row)
                    results["lyapunov"].append({"series": name, **rec})
                    continue
                lam = rec["lambda_"]
                d_pct = None if method == "trunkdyn" else 100 * abs(lam - td["lambda_"]) / abs(td["lambda_"])
                curve_diff = None
                if method != "trunkdyn":
                    curve_diff = float(np.nanmax(np.abs(np.asarray(rec["curve"]) - np.asarray(td["curve"]))))
                ratio = None if method.startswith("trunkdyn") else rec["best_s"] / td["best_s"]
                tda = recs.get("trunkdyn-all", {})
                ratio_all = (rec["best_s"] / tda["best_s"]
                             if not method.startswith("trunkdyn") and "best_s" in tda else None)
                rec.update(delta_pct=d_pct, curve_max_abs_diff=curve_diff, ratio=ratio,
                           ratio_every_vector=ratio_all)
                extra = (f"  (first call {_fmt_s(rec['times_s'][0])} s: the kernels' "
                         "loading)") if method.startswith("trunkdyn") else ""
                if method == "trunkdyn-all":
                    extra += (f"  λ differs from the followable pool's by {_fmt_pct(d_pct)} % "
                              "(another estimate, not the peers' curve)")
                elif method != "trunkdyn":
                    same = "same curve" if curve_diff <= CURVE_TOL else "CURVE DIFFERS"
                    extra = (f"  |Δλ| {_fmt_pct(d_pct)} %  max|Δcurve| {curve_diff:.1e} ({same})"
                             f"  {ratio:.1f}× trunkdyn's time (same pool)"
                             + (f", {ratio_all:.1f}× trunkdyn's default (every vector)"
                                if ratio_all is not None else ""))
                print(f"    {method:<10} λ = {lam:.6f} /s  best {_fmt_s(rec['best_s'])} s of "
                      f"{len(rec['times_s'])}  peak RSS {rec['rss_peak_mib']:.0f} MiB{extra}")
                for w in rec.get("warnings", []):
                    print(f"      warning: {w}")
                row.update(value=f"λ={lam:.6f}", delta_pct=d_pct, best_s=rec["best_s"],
                           runs=len(rec["times_s"]), ratio=ratio, ratio_all=ratio_all,
                           peak_rss_mib=rec["rss_peak_mib"])
                results["summary"].append(row)
                results["lyapunov"].append({"series": name, **{k: v for k, v in rec.items()
                                                               if k != "curve"}})
        print("  neurokit2 differences that the API does not let us remove: no sampling-rate "
              "argument (its slope is per sample; divided by dt here), no fit window (it "
              "always fits the whole trajectory, so the horizon must equal the fit window), "
              "distances from sklearn's |a|²+|b|²−2a·b (BLAS, last-bit differences), x axis "
              "1..H+1 (same slope).")

        # 3. AMI + FNN ---------------------------------------------------------------
        print(f"\n[3] AMI delay + FNN dimension (in-process; load {_loadavg()})")
        print(f"  trunkdyn: ami_delay(max_lag={AMI_MAX_LAG}; 16 equal bins, nats, 9-lag "
              "smoothed first minimum) + fnn_dimension(delay_samples=30, max_dim=10, rtol 15, atol 2, "
              "Theiler W, Euclidean, first d with ≤1 % false)")
        print(f"  neurokit2: complexity_delay(delay_max={AMI_MAX_LAG}, 'fraser1986': normalised "
              "MI of a Gaussian-smoothed 2-D histogram with per-lag Hacine-Gharbi bins, first "
              "peak of −MI by signal_findpeaks); complexity_dimension('fnn', R=15, A=2, "
              "metric='euclidean', window=W: Kennel tests with test II on the Chebyshev "
              "distance, zero-distance neighbours skipped, 2W+3 candidates per point; returns "
              "the 0-based index of the first f ≤ 1.85·min nonzero f) and ('afnn', window=W: "
              "Cao 1997 E1, Chebyshev; first d with E1 ≥ 0.85·max)")
        print("  nolds 0.6.2 has no delay or FNN estimator (it has lyap_r, lyap_e, sampen, "
              "hurst_rs, corr_dim, dfa, mfhurst_b/dm)")
        for name in series:
            x, dt, info = series[name]
            n = x.size
            if args.quick and n > 6000:
                r = bench_ami_fnn_trunkdyn_only(x, info["theiler"], repeats)
            else:
                r = bench_ami_fnn(x, info["theiler"], repeats, SLOW_RUN_S)
            results["ami_fnn"][name] = r
            ta, tf = r["trunkdyn_ami"], r["trunkdyn_fnn"]
            td_total = ta["best_s"] + tf["best_s"]
            print(f"  {name} (N={n}, W={info['theiler']}):")
            print(f"    trunkdyn   delay {ta['delay']:<4d} ({ta['criterion']}) {_fmt_s(ta['best_s'])} s"
                  f"   FNN dim {tf['dimension']} ({tf['criterion']}) {_fmt_s(tf['best_s'])} s"
                  f"   total {_fmt_s(td_total)} s")
            base = {"section": "ami_fnn", "series": name, "n": n}
            results["summary"] += [
                {**base, "method": "trunkdyn ami_delay", "value": f"delay={ta['delay']}",
                 "best_s": ta["best_s"], "runs": len(ta["times_s"])},
                {**base, "method": "trunkdyn fnn_dimension", "value": f"dim={tf['dimension']}",
                 "best_s": tf["best_s"], "runs": len(tf["times_s"])}]
            if "nk_delay" not in r:
                print("    neurokit2  skipped (--quick)")
                results["summary"].append({**base, "method": "neurokit2", "value": None,
                                           "note": "--quick"})
                continue
            kd, kf, ka = r["nk_delay"], r["nk_fnn"], r["nk_afnn"]
            print(f"    neurokit2  delay {kd['delay']:<4d} {_fmt_s(kd['best_s'])} s "
                  f"({kd['best_s'] / ta['best_s']:.1f}×)   fnn returns {kf['returned']} "
                  f"(= dimension {kf['returned'] + 1}) {_fmt_s(kf['best_s'])} s "
                  f"({kf['best_s'] / tf['best_s']:.1f}×), max|Δ fraction| vs trunkdyn "
                  f"{kf['max_abs_diff_vs_trunkdyn']:.4f}   afnn dim {ka['returned']} "
                  f"{_fmt_s(ka['best_s'])} s ({ka['best_s'] / tf['best_s']:.1f}×)")
            print(f"    delay+fnn: neurokit2 {_fmt_s(kd['best_s'] + kf['best_s'])} s vs trunkdyn "
                  f"{_fmt_s(td_total)} s = {(kd['best_s'] + kf['best_s']) / td_total:.1f}×")
            for w in r.get("warnings", []):
                print(f"      warning: {w}")
            results["summary"] += [
                {**base, "method": "neurokit2 complexity_delay fraser1986",
                 "value": f"delay={kd['delay']}", "best_s": kd["best_s"],
                 "runs": len(kd["times_s"]), "ratio": kd["best_s"] / ta["best_s"]},
                {**base, "method": "neurokit2 complexity_dimension fnn",
                 "value": f"index={kf['returned']} (dim={kf['returned'] + 1})",
                 "best_s": kf["best_s"], "runs": len(kf["times_s"]),
                 "ratio": kf["best_s"] / tf["best_s"]},
                {**base, "method": "neurokit2 complexity_dimension afnn",
                 "value": f"dim={ka['returned']}", "best_s": ka["best_s"],
                 "runs": len(ka["times_s"]), "ratio": ka["best_s"] / tf["best_s"]}]

        # 5. cohort ------------------------------------------------------------------
        print("\n[5] Whole SYNTHETIC cohort: synth_stage + analyze_cohort"
              f"(workers={args.workers}) (load {_loadavg()})")
        if args.quick:
            print("  skipped (--quick)")
            results["summary"].append({"section": "cohort", "series": "160 trials",
                                       "method": "analyze_cohort", "value": None,
                                       "note": "--quick"})
        else:
            c = bench_cohort(work, args.workers)
            results["cohort"] = c
            st_ = c["one_trial_stages_s"]
            print(f"  synth_stage: {c['trials']} trials of {c['subjects']} subjects written in "
                  f"{_fmt_s(c['synth_stage_s'])} s (not part of the throughput)")
            print(f"  analyze_cohort: {_fmt_s(c['analyze_cohort_s'])} s for {c['trials']} trials "
                  f"= {c['trials_per_s']:.2f} trials/s on {c['workers']} workers "
                  f"(≤ {c['cpu_s_per_trial_upper']:.2f} CPU s per trial); λmax mean "
                  f"{c['lambda_max_mean']:.3f} ± {c['lambda_max_sd']:.3f} /s")
            print("  one trial, serial, pipeline settings (horizon 4 s, fit 0-1.5 s): "
                  + ", ".join(f"{k} {v:.3f} s" for k, v in st_.items())
                  + f"; sum {sum(st_.values()):.3f} s")
            results["summary"].append({"section": "cohort", "series": f"{c['trials']} trials",
                                       "n": c["trials"], "method": f"analyze_cohort workers={c['workers']}",
                                       "value": f"{c['trials_per_s']:.2f} trials/s",
                                       "best_s": c["analyze_cohort_s"], "runs": 1})

    for name, rec in mem.items():
        if "error" not in rec:
            results["summary"].append({
                "section": "memory", "series": name, "n": rec["n"],
                "method": "trunkdyn max_lyapunov (subprocess)",
                "value": (f"ru_maxrss {rec['rss_peak_mib']:.1f} MiB (+{rec['rss_peak_mib'] - rec['rss_before_mib']:.1f}),"
                          f" tracemalloc {rec['tracemalloc_peak_mib']:.1f} MiB"),
                "best_s": rec["best_s"], "runs": len(rec["times_s"]),
                "peak_rss_mib": rec["rss_peak_mib"]})

    meta["total_s"] = time.perf_counter() - t_start
    meta["loadavg_end"] = _loadavg()
    print_summary(results["summary"])
    print(f"\ntotal benchmark time {meta['total_s']:.0f} s; load average at the end "
          f"{meta['loadavg_end']}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1, default=float) + "\n", encoding="utf-8")
    print(f"results written to {out}")
    return 0


def bench_ami_fnn_trunkdyn_only(x, theiler, repeats):
    from trunkdyn.stability import ami_delay, fnn_dimension
    b, t, r = best_of(lambda: ami_delay(x, max_lag=AMI_MAX_LAG), max(repeats, 5))
    out = {"trunkdyn_ami": {"best_s": b, "times_s": t, "delay": r.delay, "criterion": r.criterion}}
    b, t, r = best_of(lambda: fnn_dimension(x, delay_samples=LAG, max_dim=FNN_MAX_DIM, theiler_samples=theiler),
                      max(repeats, 5))
    out["trunkdyn_fnn"] = {"best_s": b, "times_s": t, "dimension": r.dimension,
                           "criterion": r.criterion, "fraction": r.fraction.tolist()}
    return out


def print_summary(rows):
    head = ("section", "series", "method", "result", "|Δλ| %", "best s", "runs", "peer/td",
            "peer/td-all", "peak RSS MiB")
    table = []
    for r in rows:
        table.append((r["section"], r["series"], r["method"],
                      r.get("value") or f"skipped: {r.get('note', '')}",
                      _fmt_pct(r.get("delta_pct")) if r["section"] == "lambda_max" and r.get("value") else "",
                      _fmt_s(r.get("best_s")) if r.get("best_s") is not None else "",
                      str(r.get("runs", "")),
                      f"{r['ratio']:.1f}" if r.get("ratio") is not None else "",
                      f"{r['ratio_all']:.1f}" if r.get("ratio_all") is not None else "",
                      f"{r['peak_rss_mib']:.0f}" if r.get("peak_rss_mib") is not None else ""))
    widths = [max(len(h), *(len(t[i]) for t in table)) for i, h in enumerate(head)]
    widths[3] = min(widths[3], 60)
    line = "  ".join("{:<%d}" % w for w in widths)
    print("\nSummary")
    print(line.format(*head))
    print(line.format(*("-" * w for w in widths)))
    for t in table:
        print(line.format(*t))


if __name__ == "__main__":
    sys.exit(main())
