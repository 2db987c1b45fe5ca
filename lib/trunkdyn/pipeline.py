"""Stage functions of the study, called by the ``trunkdyn`` command line and DVC.

Data flow (see DESIGN): sensor files → :func:`analyze_trial` (one small netCDF per trial)
→ :func:`aggregate` (one Dataset with dims subject × fatigue × task × pelvis × replicate)
→ :func:`anova_report` (ANOVA tables). File writing happens only here and in ``io``.
"""

from __future__ import annotations

import json
import os
from functools import partial
from pathlib import Path

import pandas as pd
import xarray as xr

from . import __version__
from . import kinematics as kin
from . import stability as st
from .errors import InputError
from .io import read_recording
from .io.atomic import atomic_path, write_text_atomic
from .params import cohort_subjects, load_params, synth_params
from .stats import FACTORS, LEVELS, cell_summary, rm_anova, tukey_interaction
from .synth.cohort import write_cohort

__all__ = ["analyze_recording", "analyze_trial", "write_netcdf", "synth_stage",
           "trials_stage", "aggregate", "dataset_to_trials", "anova_report", "analyze_cohort",
           "parse_trial_name"]


def write_netcdf(ds: xr.Dataset, path: str | os.PathLike) -> None:
    """Write ``ds`` to netCDF atomically (temp file, then rename).

    netCDF3 (scipy engine) is used because its bytes depend only on the content, so
    reruns are byte-identical and DVC's cache hashes are stable.
    """
    with atomic_path(path, suffix=".nc") as tmp:
        ds.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")


def analyze_recording(ds: xr.Dataset, params: dict | None = None) -> xr.Dataset:
    """Preprocess one recording and compute delay, dimension and λmax.

    λmax uses the fixed ``stability.dim`` and ``stability.delay_samples`` (the
    dissertation's n = 6, Td = 200 ms "to ensure that all trials were treated similarly");
    the AMI delay and FNN dimension of the trial are reported beside it.

    Returns
    -------
    xarray.Dataset
        Scalars ``lambda_max`` (1/s), ``lambda_per_cycle``, ``delay`` (samples, AMI),
        ``dimension`` (FNN), ``cycles_detected``; curves ``x`` (sample), ``divergence``
        (lag_time), ``ami`` (lag), ``fnn`` (dim); attrs with the preprocessing summary.
    """
    p = load_params() if params is None else params
    pp_, sp = p["preprocess"], p["stability"]
    pre = kin.preprocess(ds, method=pp_["angles"], cutoff=pp_["cutoff_hz"], order=pp_["order"],
                         drop_first=pp_["drop_first"], keep=pp_["keep"],
                         drop_last=pp_["drop_last"], n_samples=pp_["resample"])
    x = pre.x
    delay = st.ami_delay(x, bins=sp["ami_bins"], smooth=sp["ami_smooth"])
    theiler = sp["theiler_samples"]
    if theiler is None:
        theiler = st.mean_period(x)
    dim = st.fnn_dimension(x, delay=sp["delay_samples"], max_dim=sp["fnn_max_dim"],
                           rtol=sp["fnn_rtol"], atol=sp["fnn_atol"],
                           threshold=sp["fnn_threshold"], theiler=theiler, full_curve=False)
    lyap = st.max_lyapunov(x, dt=sp["dt_s"], dim=sp["dim"], delay=sp["delay_samples"],
                           theiler=theiler, horizon=sp["horizon_s"], fit=tuple(sp["fit_s"]),
                           cycle_period=sp["cycle_period_s"])
    summary = pre.summary()
    out = xr.Dataset(
        {
            "lambda_max": ((), lyap.lambda_max, {"units": "1/s", "long_name": "λmax (Rosenstein)"}),
            "lambda_per_cycle": ((), lyap.lambda_per_cycle, {"units": "1/cycle"}),
            "delay": ((), delay.delay, {"units": "samples", "long_name": "AMI first-minimum delay"}),
            "dimension": ((), dim.dimension, {"long_name": "FNN embedding dimension"}),
            "cycles_detected": ((), summary["cycles_detected"]),
            "x": ("sample", x, {"units": "rad", "long_name": "norm of lumbar Euler angles"}),
            "divergence": ("lag_time", lyap.divergence, {"units": "ln(rad)"}),
            "ami": ("lag", delay.ami, {"units": "nats"}),
            "fnn": ("fnn_dim", dim.fraction, {"long_name": "fraction of false neighbours"}),
        },
        coords={"lag_time": lyap.time, "lag": delay.lags, "fnn_dim": dim.dims},
    )
    out["lag_time"].attrs["units"] = "s"
    out.attrs.update({
        "source": str(ds.attrs.get("source", "")),
        "synthetic": int(ds.attrs.get("synthetic", 0)),
        "theiler_samples": int(theiler),
        "embedding_dim_used": int(sp["dim"]),
        "delay_samples_used": int(sp["delay_samples"]),
        "dt_s": float(sp["dt_s"]),
        "fit_start_s": float(sp["fit_s"][0]), "fit_end_s": float(sp["fit_s"][1]),
        "kept_start_s": summary["kept_start_s"], "kept_end_s": summary["kept_end_s"],
        "cycles_outside_tolerance": json.dumps(summary["cycles_outside_tolerance"]),
        "max_flexion_deg": summary["max_flexion_deg"],
        "delay_criterion": delay.criterion, "dimension_criterion": dim.criterion,
        "trunkdyn_version": __version__,
    })
    if out.attrs["synthetic"]:
        out.attrs["note"] = "SYNTHETIC DATA: computed from a trunkdyn.synth trial"
    for key in ("subject", "condition", "lambda_true_per_s"):
        if key in ds.attrs:
            out.attrs[key] = ds.attrs[key]
    return out


def analyze_trial(path, params: dict | None = None) -> xr.Dataset:
    """:func:`analyze_recording` of a file (sensor export or C3D)."""
    return analyze_recording(read_recording(path), params)


def parse_trial_name(name: str) -> dict:
    """``before_symmetric_constrained_r1`` → its factor levels and replicate."""
    parts = Path(name).stem.split("_")
    if len(parts) != 4 or not parts[3].startswith("r"):
        raise InputError(f"trial name {name!r} is not <fatigue>_<task>_<pelvis>_r<k>")
    f, t, p, r = parts
    for factor, level in zip(FACTORS, (f, t, p)):
        if level not in LEVELS[factor]:
            raise InputError(f"trial name {name!r}: unknown {factor} level {level!r}")
    return {"fatigue": f, "task": t, "pelvis": p, "replicate": int(r[1:])}


def synth_stage(out_dir, params: dict) -> dict:
    """Write the SYNTHETIC cohort and its ground truth ``truth.csv`` into ``out_dir``."""
    sp = synth_params(params)
    out = Path(out_dir)
    rows = write_cohort(out, sp, subjects=cohort_subjects(params))
    table = pd.DataFrame(rows)
    text = ("# SYNTHETIC cohort ground truth (trunkdyn.synth); lambda_true: local divergence "
            "rate of the generating model, 1/s\n" + table.to_csv(index=False))
    write_text_atomic(out / "truth.csv", text)
    return {"trials": len(rows), "subjects": int(table["subject"].nunique()),
            "directory": str(out), "synthetic": True}


def _labelled_trial(path, params: dict, subject: str) -> xr.Dataset:
    """:func:`analyze_trial` with the subject and trial name in the attributes."""
    res = analyze_trial(path, params)
    res.attrs["subject"] = subject
    res.attrs["condition"] = Path(path).stem
    return res


def trials_stage(raw_dir, subject: str, condition: str, out_dir, params: dict, *,
                 progress: bool = False) -> list[str]:
    """Analyse the replicates of one subject × condition; one netCDF per trial.

    ``condition`` is ``<fatigue>_<task>_<pelvis>``; files
    ``<raw_dir>/<subject>/<condition>_r<k>.exp`` (or ``.c3d``) are analysed, through
    :func:`trunkdyn.parallel.map_items` on the Dask cluster of
    ``compute.scheduler_address`` (or ``TRUNKDYN_SCHEDULER``) if one is given, else in
    this process: a local cluster is not started for a stage's two replicates, since its
    start-up (measured on 2 cores: about 1 s, then about 4 s in each worker to import the
    library and load the compiled kernels) exceeds their analysis (about 1 s in-process).
    """
    from .parallel import compute_options, map_items

    raw = Path(raw_dir) / subject
    files = sorted(list(raw.glob(f"{condition}_r*.exp")) + list(raw.glob(f"{condition}_r*.c3d")))
    if not files:
        raise InputError(f"no trials {condition}_r*.exp or .c3d", source=str(raw))
    # Every replicate is analysed before any is written: a bad file leaves no output.
    address = compute_options(params)["scheduler_address"]
    results = map_items(partial(_labelled_trial, params=params, subject=subject), files,
                        scheduler_address=address, workers=1, progress=progress,
                        label=f"{subject} {condition}")
    targets = [Path(out_dir) / subject / f"{f.stem}.nc" for f in files]
    for target, res in zip(targets, results):
        write_netcdf(res, target)
    return [str(target) for target in targets]


def _scalar_row(path: Path) -> dict:
    with xr.open_dataset(path, engine="scipy") as ds:
        row = {"subject": ds.attrs.get("subject", path.parent.name),
               **parse_trial_name(ds.attrs.get("condition", path.stem)),
               "lambda_max": float(ds["lambda_max"]), "dimension": int(ds["dimension"]),
               "delay": int(ds["delay"]), "synthetic": int(ds.attrs.get("synthetic", 0))}
        if "lambda_true_per_s" in ds.attrs:
            row["lambda_true"] = float(ds.attrs["lambda_true_per_s"])
    return row


def trial_files(trial_dir, subjects=None, conditions=None) -> list[Path]:
    """The per-trial netCDFs ``<trial_dir>/<subject>/<condition>_r<k>.nc``, sorted.

    With ``subjects`` and ``conditions`` (``params.yaml``'s ``cohort``) exactly those
    trials, a missing one being an error (results left over from a larger earlier cohort
    are not picked up); otherwise every ``*/*.nc``.
    """
    root = Path(trial_dir)
    if subjects is None or conditions is None:
        files = sorted(root.glob("*/*.nc"))
    else:
        files = []
        for subj in subjects:
            for cond in conditions:
                found = sorted((root / subj).glob(f"{cond}_r*.nc"))
                if not found:
                    raise InputError(f"no results for {subj} {cond} ({cond}_r*.nc)",
                                     source=str(root / subj))
                files += found
    if not files:
        raise InputError("no per-trial results (<subject>/<trial>.nc)", source=str(trial_dir))
    return files


def aggregate(trial_dir, out_path, *, subjects=None, conditions=None) -> xr.Dataset:
    """Gather per-trial netCDFs into one Dataset (subject, fatigue, task, pelvis, replicate).

    With ``subjects`` and ``conditions`` (as in ``params.yaml``'s ``cohort`` section) only
    those trials are gathered — results left over from a larger earlier cohort are not —
    and a missing one is an error; otherwise every ``<subject>/<trial>.nc`` is.
    """
    files = trial_files(trial_dir, subjects, conditions)
    table = pd.DataFrame([_scalar_row(f) for f in files])
    ds = (table.set_index(["subject", "fatigue", "task", "pelvis", "replicate"])
          .drop(columns="synthetic").to_xarray())
    ds = ds.reindex(fatigue=list(LEVELS["fatigue"]), task=list(LEVELS["task"]),
                    pelvis=list(LEVELS["pelvis"]))
    synthetic = int(table["synthetic"].any())
    ds.attrs.update({"synthetic": synthetic, "trials": len(files),
                     "description": "λmax (1/s), FNN dimension and AMI delay per trial"})
    if synthetic:
        ds.attrs["note"] = "SYNTHETIC DATA: results of the trunkdyn.synth cohort"
    ds["lambda_max"].attrs["units"] = "1/s"
    ds["delay"].attrs["units"] = "samples"
    write_netcdf(ds, out_path)
    return ds


def dataset_to_trials(ds: xr.Dataset) -> pd.DataFrame:
    """The aggregated Dataset back to a tidy per-trial table (missing trials dropped)."""
    df = ds.to_dataframe().reset_index().dropna(subset=["lambda_max"])
    return df


def anova_report(df: pd.DataFrame, measures=("lambda_max", "dimension")) -> dict:
    """ANOVA tables, cell summaries and the Chapter 3 post-hoc tests for each measure."""
    report = {}
    for dv in measures:
        if dv not in df.columns:
            continue
        if df[dv].nunique() < 2:
            report[dv] = {"effects": {}, "note": f"{dv} is the same in every trial "
                          f"({df[dv].iloc[0]}); its ANOVA is undefined"}
            continue
        table = rm_anova(df, dv)
        entry = {"effects": {eff: {"F": float(r.F), "p": float(r.p), "df_num": int(r.df_num),
                                   "df_den": int(r.df_den)} for eff, r in table.iterrows()}}
        entry["means"] = {
            "overall": cell_summary(df, dv, []).iloc[0][["mean", "sd"]].astype(float).to_dict(),
            "fatigue": {k: v[["mean", "sd"]].astype(float).to_dict()
                        for k, v in cell_summary(df, dv, "fatigue").iterrows()},
        }
        posthoc = []
        for pair in (("task", "pelvis"), ("fatigue", "pelvis")):
            t = tukey_interaction(df, dv, pair)
            t.insert(0, "factors", ":".join(pair))
            posthoc += t.to_dict(orient="records")
        entry["posthoc"] = posthoc
        report[dv] = entry
    return report


def _analyze_one(path, params: dict):
    res = analyze_trial(path, params)
    return str(path), float(res["lambda_max"]), int(res["dimension"]), int(res["delay"])


def analyze_cohort(raw_dir, params: dict | None = None, *, workers: int | None = None,
                   scheduler_address: str | None = None,
                   progress: bool = False) -> pd.DataFrame:
    """Analyse every ``<subject>/<trial>.exp`` under ``raw_dir`` with Dask.

    Parameters
    ----------
    raw_dir : path-like
        Directory of ``<subject>/<trial>.exp``.
    params : dict, optional
        Study parameters (default: the dissertation's).
    workers : int, optional
        Local worker processes (default ``compute.workers``; 0 or 1: in this process).
    scheduler_address : str, optional
        A running Dask scheduler (default ``TRUNKDYN_SCHEDULER``, else
        ``compute.scheduler_address``); ``workers`` is then ignored.
    progress : bool
        Progress bar on standard error.

    Notes
    -----
    Results are independent of where they are computed (each trial is analysed on its
    own, by the same compiled code; :func:`trunkdyn.parallel.map_items` returns them in
    file order).
    """
    from .parallel import compute_options, map_items

    params = load_params() if params is None else params
    files = sorted(Path(raw_dir).glob("*/*.exp"))
    if not files:
        raise InputError("no sensor files <subject>/<trial>.exp", source=str(raw_dir))
    comp = compute_options(params)
    out = map_items(partial(_analyze_one, params=params), files,
                    scheduler_address=scheduler_address or comp["scheduler_address"],
                    workers=comp["workers"] if workers is None else workers,
                    progress=progress, label="trials")
    rows = []
    for path, lam, dim, delay in out:
        p = Path(path)
        rows.append({"subject": p.parent.name, **parse_trial_name(p.stem), "lambda_max": lam,
                     "dimension": dim, "delay": delay})
    return pd.DataFrame(rows)
