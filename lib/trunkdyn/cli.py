"""The ``trunkdyn`` command line: every stage of the study, JSON with ``--json``.

Errors in the input are one line on standard error and exit status 2; no output file is
left behind (outputs are written atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


from . import __version__
from .errors import InputError, TrunkdynError

__all__ = ["main", "build_parser"]


def _add_series_options(p: argparse.ArgumentParser, *, lyap: bool = True,
                        from_params: bool = False) -> None:
    """The series options, defaulting to the dissertation's choices. With ``from_params``
    their defaults are None: what is not given comes from ``--params`` instead (whose own
    defaults are the same values)."""
    from . import stability as st

    default = {"dt": st.DT_S, "dim": st.DIM, "delay": st.DELAY_SAMPLES,
               "horizon": st.HORIZON_S, "fit": list(st.FIT_S)}
    if from_params:
        default = dict.fromkeys(default)
    p.add_argument("--dt", type=float, default=default["dt"],
                   help="sampling interval, s (default 1/150 s: Appendix B, 300 samples per 2-s cycle)")
    p.add_argument("--dim", type=int, default=default["dim"],
                   help="embedding dimension n (default 6, Chapter 3)")
    p.add_argument("--delay", type=int, default=default["delay"],
                   help="delay Td, samples (default 30 = 200 ms at 1/150 s, Chapter 3)")
    p.add_argument("--theiler", type=int, default=None,
                   help="Theiler window, samples (default: mean period of the series)")
    if lyap:
        p.add_argument("--horizon", type=float, default=default["horizon"],
                       help="length of the divergence curve, s (default 4, Appendix B)")
        p.add_argument("--fit", type=float, nargs=2, metavar=("START", "END"),
                       default=default["fit"],
                       help="least-squares fit window, s (default 0 1.5, Appendix B)")


def _add_progress_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on standard error (default: when it is a terminal)")


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line on stderr (exit status 2)."""

    def error(self, message):  # noqa: D102
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="trunkdyn", description=__doc__.splitlines()[0])
    ap.add_argument("--version", action="version", version=f"trunkdyn {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND",
                            parser_class=_Parser)

    def cmd(name, help_):
        p = sub.add_parser(name, help=help_, description=help_)
        p.add_argument("--json", action="store_true", help="print machine-readable JSON")
        return p

    p = cmd("synth", "write the SYNTHETIC cohort as sensor exports (+ truth.csv)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--params", default=None, help="params.yaml (section synth)")
    p.add_argument("--subjects", type=int, default=None, help="number of subjects (override)")
    p.add_argument("--seed", type=int, default=None, help="random seed (override)")

    p = cmd("trial", "one sensor file (.exp or .c3d) → preprocessing, delay, dimension, λmax")
    p.add_argument("path")
    p.add_argument("--params", default=None, help="params.yaml (preprocess, stability)")
    p.add_argument("--out", default=None, help="write the per-trial netCDF here")
    _add_series_options(p, from_params=True)

    p = cmd("delay", "AMI first-minimum delay of a series (CSV, '-' or .npy)")
    p.add_argument("path")
    p.add_argument("--max-lag", type=int, default=None, help="largest lag, samples")
    p.add_argument("--bins", type=int, default=None, help="histogram partitions (default 16)")
    p.add_argument("--dt", type=float, default=None, help="sampling interval, s (to report the delay in s)")

    p = cmd("dimension", "FNN embedding dimension of a series (CSV, '-' or .npy)")
    p.add_argument("path")
    _add_series_options(p, lyap=False)
    p.add_argument("--max-dim", type=int, default=None, help="largest dimension (default 10)")

    p = cmd("lyapunov", "Rosenstein λmax of a series (CSV, '-' or .npy)")
    p.add_argument("path")
    _add_series_options(p)
    p.add_argument("--curve", default=None, help="write the divergence curve (CSV) here")

    p = cmd("anova", "repeated-measures ANOVA of a tidy per-trial CSV")
    p.add_argument("path")
    p.add_argument("--dv", default="lambda_max", help="response column (default lambda_max)")
    p.add_argument("--out", default=None, help="write the table (CSV) here")

    p = cmd("trials", "pipeline stage: analyse the replicates of one subject × condition")
    p.add_argument("--raw", required=True, help="directory of <subject>/<trial>.exp")
    p.add_argument("--subject", required=True)
    p.add_argument("--condition", required=True, help="<fatigue>_<task>_<pelvis>")
    p.add_argument("--out", required=True, help="directory for <subject>/<trial>.nc")
    p.add_argument("--params", default=None)
    _add_progress_option(p)

    p = cmd("aggregate", "pipeline stage: per-trial netCDFs → one Dataset")
    p.add_argument("--trials", required=True, help="directory of <subject>/<trial>.nc")
    p.add_argument("--out", required=True, help="output netCDF")
    p.add_argument("--params", default=None,
                   help="params.yaml: gather only cohort.subjects × cohort.conditions")

    p = cmd("stats", "pipeline stage: ANOVA of the aggregated Dataset or a published CSV")
    p.add_argument("source", help="stability .nc or a tidy CSV")
    p.add_argument("--out", required=True, help="output JSON report")

    p = cmd("sensitivity", "pipeline stage: λmax and the fatigue ANOVA for other n, Td and "
                           "fit windows")
    p.add_argument("--trials", required=True, help="directory of <subject>/<trial>.nc")
    p.add_argument("--out", required=True, help="output netCDF")
    p.add_argument("--summary", default=None, help="write the JSON summary here")
    p.add_argument("--params", default=None,
                   help="params.yaml (sections sensitivity, stability, cohort)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes over trials (default: compute.workers of --params; "
                        "results do not depend on it)")

    p = cmd("notebook", "execute a chapter notebook (papermill), strip volatile metadata, render HTML")
    p.add_argument("src", help="notebook to execute")
    p.add_argument("--out", required=True, help="executed notebook (.ipynb)")
    p.add_argument("--html", default=None, help="HTML rendering")
    p.add_argument("-p", "--parameter", nargs=2, action="append", default=[],
                   metavar=("NAME", "VALUE"), help="notebook parameter (VALUE parsed as YAML)")

    p = cmd("book", "render the executed chapter notebooks into a static HTML book (offline)")
    p.add_argument("--notebooks", default="results/notebooks",
                   help="directory of executed chapter notebooks NN_*.ipynb")
    p.add_argument("--out", default="results/book", help="book directory (replaced atomically)")
    p.add_argument("--data", default="data",
                   help="data directory read for the provenance page (published/, synthetic/, ...)")

    p = cmd("synth-cycles", "write the SYNTHETIC flexion-extension cycle of each model subject")
    p.add_argument("--out", required=True, help="output directory (sub<k>_angles.csv)")

    p = cmd("rest-lengths", "disc rest lengths and standing S1 loads of a model subject (Appendix C)")
    p.add_argument("--subject", required=True, type=int, help="model subject 1-5 (Table 6.1)")
    p.add_argument("--params", default=None, help="params.yaml (section model)")
    p.add_argument("--out", default=None, help="write the JSON report here")

    p = cmd("muscle-forces", "muscle activations and S1 loads over one cycle (Pyomo + Ipopt)")
    p.add_argument("--subject", required=True, type=int, help="model subject 1-5 (Table 6.1)")
    p.add_argument("--scheme", choices=("per-step", "simultaneous"), default=None,
                   help="solution scheme (default: params.yaml, simultaneous)")
    p.add_argument("--angles", default=None,
                   help="CSV of time, trunk and lumbar angle with units in the header "
                        "(default: the subject's SYNTHETIC cycle)")
    p.add_argument("--params", default=None, help="params.yaml (sections model, muscle_forces)")
    p.add_argument("--steps", type=int, default=None, help="time steps per cycle (default 60)")
    p.add_argument("--out", default=None, help="write the per-subject netCDF here")
    p.add_argument("--summary", default=None, help="write the JSON summary here")

    p = cmd("tables-6", "Tables 6.4 and 6.5 beside the dissertation's, from muscle-force results")
    p.add_argument("results", help="directory of sub<k>.nc (muscle-forces outputs)")
    p.add_argument("--params", default=None, help="params.yaml: only model.subjects")
    p.add_argument("--out", required=True, help="output CSV")

    p = cmd("cohort", "analyse every trial of a directory (parallel, Dask), ANOVA of λmax")
    p.add_argument("raw")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: params compute.workers; 0/1: serial)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (default: $TRUNKDYN_SCHEDULER, else "
                        "params compute.scheduler_address)")
    p.add_argument("--params", default=None)
    _add_progress_option(p)
    p.add_argument("--out", default=None, help="write the per-trial table (CSV) here")
    return ap


def _emit(args, payload: dict, text: str) -> None:
    if args.json:
        print(json.dumps(payload, indent=2, sort_keys=False))
    else:
        print(text)


def run(args) -> int:
    from . import pipeline, stability as st
    from .io import read_series
    from .io.atomic import write_text_atomic
    from .params import load_params

    c = args.command
    if c == "synth":
        params = load_params(args.params)
        if args.subjects is not None:
            if args.subjects < 1:
                raise InputError(f"--subjects must be at least 1, got {args.subjects}")
            params["cohort"]["subjects"] = [f"S{k:02d}" for k in range(1, args.subjects + 1)]
        if args.seed is not None:
            params["synth"]["seed"] = args.seed
        info = pipeline.synth_stage(args.out, params)
        _emit(args, info, f"SYNTHETIC cohort: {info['trials']} trials of {info['subjects']} "
                          f"subjects written to {info['directory']}")
        return 0

    if c == "trial":
        params = load_params(args.params)
        sp = params["stability"]
        given = {"dt_s": args.dt, "dim": args.dim, "delay_samples": args.delay,
                 "horizon_s": args.horizon, "theiler_samples": args.theiler,
                 "fit_s": None if args.fit is None else list(args.fit)}
        sp.update({k: v for k, v in given.items() if v is not None})
        res = pipeline.analyze_trial(args.path, params)
        if args.out:
            pipeline.write_netcdf(res, args.out)
        payload = {
            "source": res.attrs["source"], "synthetic": bool(res.attrs["synthetic"]),
            "cycles_detected": int(res["cycles_detected"]),
            "cycles_outside_tolerance": json.loads(res.attrs["cycles_outside_tolerance"]),
            "kept_s": [res.attrs["kept_start_s"], res.attrs["kept_end_s"]],
            "max_flexion_deg": res.attrs["max_flexion_deg"],
            "delay": int(res["delay"]), "dimension": int(res["dimension"]),
            "lambda_max": float(res["lambda_max"]),
            "lambda_per_cycle": float(res["lambda_per_cycle"]),
            "dim_used": sp["dim"], "delay_used": sp["delay_samples"],
            "theiler": res.attrs["theiler_samples"],
        }
        label = " (SYNTHETIC)" if payload["synthetic"] else ""
        _emit(args, payload,
              f"{payload['source']}{label}\n  cycles detected {payload['cycles_detected']}, "
              f"kept {payload['kept_s'][0]:.2f}-{payload['kept_s'][1]:.2f} s\n"
              f"  AMI delay {payload['delay']} samples, FNN dimension {payload['dimension']}\n"
              f"  λmax {payload['lambda_max']:.4f} /s ({payload['lambda_per_cycle']:.4f} /cycle)"
              f" at n={sp['dim']}, Td={sp['delay_samples']} samples")
        return 0

    if c == "delay":
        x = read_series(args.path)
        kw = {}
        if args.max_lag is not None:
            kw["max_lag"] = args.max_lag
        if args.bins is not None:
            kw["bins"] = args.bins
        r = st.ami_delay(x, **kw)
        payload = r.to_dict()
        if args.dt:
            payload["delay_s"] = r.delay * args.dt
        _emit(args, payload, f"delay {r.delay} samples ({r.criterion})")
        return 0

    if c == "dimension":
        x = read_series(args.path)
        kw = {} if args.max_dim is None else {"max_dim": args.max_dim}
        r = st.fnn_dimension(x, delay=args.delay, theiler=args.theiler, **kw)
        _emit(args, r.to_dict() | {"delay": args.delay},
              f"dimension {r.dimension} ({r.criterion}); false neighbours "
              + " ".join(f"{v:.3f}" for v in r.fraction))
        return 0

    if c == "lyapunov":
        x = read_series(args.path)
        r = st.max_lyapunov(x, dt=args.dt, dim=args.dim, delay=args.delay, theiler=args.theiler,
                            horizon=args.horizon, fit=tuple(args.fit))
        if args.curve:
            rows = "\n".join(f"{t:.10g},{d:.10g}" for t, d in zip(r.time, r.divergence))
            write_text_atomic(args.curve, "lag_time_s,mean_log_divergence\n" + rows + "\n")
        _emit(args, r.to_dict(), f"λmax {r.lambda_max:.6f} /s ({r.lambda_per_cycle:.6f} /cycle), "
                                 f"n={r.dim}, Td={r.delay} samples, Theiler {r.theiler}")
        return 0

    if c == "anova":
        from .stats import read_trials, rm_anova

        df = read_trials(args.path, dv=args.dv)
        table = rm_anova(df, args.dv)
        if args.out:
            write_text_atomic(args.out, table.to_csv())
        payload = {eff: {"F": float(r.F), "p": float(r.p), "df_num": int(r.df_num),
                         "df_den": int(r.df_den)} for eff, r in table.iterrows()}
        _emit(args, payload, table.to_string(float_format=lambda v: f"{v:.4f}"))
        return 0

    if c == "trials":
        params = load_params(args.params)
        from .parallel import show_progress

        written = pipeline.trials_stage(args.raw, args.subject, args.condition, args.out, params,
                                        progress=show_progress(args.progress))
        _emit(args, {"written": written}, "\n".join(written))
        return 0

    if c == "aggregate":
        kw = {}
        if args.params:
            cohort = load_params(args.params)["cohort"]
            kw = {"subjects": cohort["subjects"], "conditions": cohort["conditions"]}
        ds = pipeline.aggregate(args.trials, args.out, **kw)
        _emit(args, {"trials": int(ds.attrs["trials"]), "synthetic": bool(ds.attrs["synthetic"]),
                     "out": args.out}, f"{ds.attrs['trials']} trials → {args.out}")
        return 0

    if c == "stats":
        import xarray as xr
        from .stats import read_trials

        src = Path(args.source)
        if src.suffix == ".nc":
            if not src.exists():
                raise InputError("no such file", source=str(src))
            with xr.open_dataset(src, engine="scipy") as ds:
                synthetic = bool(ds.attrs.get("synthetic", 0))
                df = pipeline.dataset_to_trials(ds.load())
        else:
            df = read_trials(src)
            synthetic = bool(df.get("synthetic", 0).any()) if "synthetic" in df else False
        report = {"source": str(src), "synthetic": synthetic,
                  **pipeline.anova_report(df)}
        write_text_atomic(args.out, json.dumps(report, indent=2) + "\n")
        lines = [f"{dv}: " + ", ".join(f"{e} F={v['F']:.3f} p={v['p']:.3f}"
                                       for e, v in rep["effects"].items())
                 for dv, rep in report.items() if isinstance(rep, dict)]
        _emit(args, report, "\n".join(lines))
        return 0

    if c == "sensitivity":
        from .sensitivity import sensitivity_stage

        from .parallel import compute_options

        params = load_params(args.params)
        workers = compute_options(params)["workers"] if args.workers is None else args.workers
        if workers < 0:
            raise InputError(f"--workers must be at least 0, got {workers}")
        summ = sensitivity_stage(args.trials, args.out, args.summary, params,
                                 workers=workers)
        label = " (SYNTHETIC)" if summ["synthetic"] else ""
        lines = [f"{summ['trials']} trials{label}, {summ['settings']} settings: fatigue effect "
                 f"(p < {summ['alpha']:g}, after > before) in {summ['fatigue_survives']}"]
        lines += [f"  {r['label']}: F({r['df'][0]},{r['df'][1]}) = {r['fatigue_F']:.2f}, "
                  f"p = {r['fatigue_p']:.4f}, {r['mean_before']:.3f} → {r['mean_after']:.3f}"
                  f"{'' if r['survives'] else '  (lost)'}" for r in summ["per_setting"]]
        _emit(args, summ, "\n".join(lines))
        return 0

    if c == "notebook":
        import yaml

        from .notebook import run_notebook

        parameters = {name: yaml.safe_load(value) for name, value in args.parameter}
        run_notebook(args.src, args.out, args.html, parameters=parameters)
        _emit(args, {"notebook": args.out, "html": args.html},
              f"{args.src} → {args.out}" + (f", {args.html}" if args.html else ""))
        return 0

    if c == "book":
        from .book import build_book

        info = build_book(args.notebooks, args.out, data_dir=args.data)
        _emit(args, info, f"{len(info['chapters'])} chapters, {len(info['pages'])} files → "
                          f"{info['book']}/index.html")
        return 0

    if c == "synth-cycles":
        from .pipeline_model import write_synthetic_cycles

        paths = write_synthetic_cycles(args.out)
        _emit(args, {"files": paths, "synthetic": True},
              "SYNTHETIC cycles: " + ", ".join(paths))
        return 0

    if c == "rest-lengths":
        from .pipeline_model import rest_lengths_report

        report = rest_lengths_report(args.subject, load_params(args.params))
        if args.out:
            write_text_atomic(args.out, json.dumps(report, indent=2) + "\n")
        text = "\n".join(f"{d}: {v:.3f} mm (Appendix C {report['appendix_c']['rest_lengths_mm'][d]:.2f})"
                         for d, v in report["rest_lengths_mm"].items())
        text += (f"\nstanding S1 compression {report['standing_compression_N']:.2f} N, "
                 f"shear {report['standing_shear_N']:.2f} N")
        _emit(args, report, text)
        return 0

    if c == "muscle-forces":
        # Ipopt's MUMPS runs on small sparse blocks: threaded BLAS only adds system time
        # (measured: 12 s of 28 s for a cycle). One thread unless the user says otherwise.
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        from .pipeline_model import TIMING_KEYS, muscle_forces, write_netcdf

        if args.steps is not None and args.steps < 2:
            raise InputError(f"--steps must be at least 2, got {args.steps}")
        ds, summ = muscle_forces(args.subject, load_params(args.params), scheme=args.scheme,
                                 angles=args.angles, n_steps=args.steps)
        if args.out:
            write_netcdf(ds, args.out)
        if args.summary:                # the same for the same inputs: no timings
            record = {k: v for k, v in summ.items() if k not in TIMING_KEYS}
            write_text_atomic(args.summary, json.dumps(record, indent=2) + "\n")
        text = (f"subject {summ['subject']} ({summ['scheme']}, {summ['steps']} steps"
                f"{', SYNTHETIC kinematics' if summ['synthetic'] else ''}): max compression "
                f"{summ['max_compression_N']:.1f} N, max shear {summ['max_shear_N']:.1f} N, "
                f"EOM residual {summ['max_eom_residual']:.1e}, solved in "
                f"{summ['solve_time_s']:.1f} s\n"
                + "  ".join(f"{g} {100 * a:.0f}%" for g, a in summ["max_activation"].items()))
        _emit(args, summ, text)
        return 0

    if c == "tables-6":
        from .pipeline_model import tables_6

        subjects = load_params(args.params)["model"]["subjects"]
        paths = [Path(args.results) / f"sub{k}.nc" for k in subjects]
        missing = [str(p) for p in paths if not p.exists()]
        if missing:
            raise InputError(f"no muscle-force result for {', '.join(missing)}; run "
                             f"`trunkdyn muscle-forces` (or `dvc repro`) first")
        rows = tables_6(paths, args.out)
        _emit(args, {"rows": rows}, f"{len(rows)} rows → {args.out}")
        return 0

    if c == "cohort":
        from .stats import rm_anova

        from .parallel import show_progress

        params = load_params(args.params)
        if args.workers is not None and args.workers < 0:
            raise InputError(f"--workers must be at least 0, got {args.workers}")
        df = pipeline.analyze_cohort(args.raw, params, workers=args.workers,
                                     scheduler_address=args.scheduler,
                                     progress=show_progress(args.progress))
        if args.out:
            write_text_atomic(args.out, df.to_csv(index=False))
        table = rm_anova(df, "lambda_max")
        payload = {"trials": len(df),
                   "effects": {e: {"F": float(r.F), "p": float(r.p)} for e, r in table.iterrows()},
                   "mean_lambda_max": {k: float(v) for k, v in
                                       df.groupby("fatigue")["lambda_max"].mean().items()}}
        _emit(args, payload, f"{len(df)} trials\n" + table.to_string())
        return 0
    raise AssertionError(c)  # pragma: no cover


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = run(args)
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return code
    except BrokenPipeError:
        # Output piped into a reader that stopped (`| head -1`): a quiet exit 0, as other
        # Unix tools do. Before OSError, of which it is a subclass. stdout goes to devnull
        # so the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except TrunkdynError as exc:
        print(f"trunkdyn {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (OSError, MemoryError) as exc:
        print(f"trunkdyn {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"trunkdyn {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
