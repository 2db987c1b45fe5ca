"""One trial of the stability study (Chapter 3): a recording → its lumbar angle cycles →
AMI delay, FNN dimension and λmax, as a labelled Dataset.

:func:`analyze_recording` is the whole per-trial analysis on a recording read by
:func:`trunkdyn.segments.read_recording`; :func:`analyze_trial` reads the file first;
:func:`trial_payload` is the JSON summary of a result (``trunkdyn trial --json``). The
``trials`` stage runs it on every replicate of a subject × condition, the notebooks on
single recordings.
"""

from __future__ import annotations

import json

from . import __version__
from . import kinematics as kin
from . import stability as st
from .config import DEFAULTS, Preprocess, Stability
from .segments import read_recording

__all__ = ["analyze_recording", "analyze_trial", "trial_payload", "RECORDING_ATTRS"]


def analyze_recording(ds, preprocess: Preprocess = DEFAULTS.preprocess,
                      stability: Stability = DEFAULTS.stability):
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
    import xarray as xr

    pre = preprocess.feed(kin.preprocess, ds)
    x = pre.x
    delay = stability.ami.feed(st.ami_delay, x)
    theiler = stability.theiler_samples
    if theiler is None:
        theiler = st.mean_period(x)
    dim = stability.fnn.feed(st.fnn_dimension, x, delay_samples=stability.delay_samples,
                             theiler_samples=theiler, full_curve=False)
    lyap = stability.feed(st.max_lyapunov, x, theiler_samples=theiler)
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
        "embedding_dim_used": int(stability.dim),
        "delay_samples_used": int(stability.delay_samples),
        "dt_s": float(stability.dt_s),
        "fit_start_s": float(stability.fit_s[0]), "fit_end_s": float(stability.fit_s[1]),
        "kept_start_s": summary["kept_start_s"], "kept_end_s": summary["kept_end_s"],
        "cycles_kept": summary["cycles_kept"],
        "cycles_outside_tolerance": json.dumps(summary["cycles_outside_tolerance"]),
        "cycle_period_s": summary["cycle_period_s"],
        "cycle_period_detected": int(summary["cycle_period_detected"]),
        "cycles_dropped_first": summary["cycles_dropped_first"],
        "cycles_dropped_last": summary["cycles_dropped_last"],
        "neighbours": lyap.neighbours, "horizon_s": float(stability.horizon_s),
        "max_flexion_deg": summary["max_flexion_deg"],
        "delay_criterion": delay.criterion, "dimension_criterion": dim.criterion,
        "trunkdyn_version": __version__,
    })
    if out.attrs["synthetic"]:
        out.attrs["note"] = "SYNTHETIC DATA: computed from a trunkdyn.synth trial"
    for key in ("subject", "condition", "lambda_true_per_s") + RECORDING_ATTRS:
        if key in ds.attrs:
            out.attrs[key] = ds.attrs[key]
    return out


#: Attributes of a C3D recording (:mod:`trunkdyn.segments.recording`) kept in the result.
RECORDING_ATTRS = ("format", "c3d_content", "thorax_definition", "pelvis_definition",
                   "labels_used", "frames_trimmed_start", "frames_trimmed_end", "gaps_filled",
                   "gap_frames", "rigid_tolerance_mm", "rigid_outlier_frames",
                   "sampling_rate_hz")


def analyze_trial(path, preprocess: Preprocess = DEFAULTS.preprocess,
                  stability: Stability = DEFAULTS.stability, *, markers=None,
                  fs: float | None = None):
    """:func:`analyze_recording` of a file: a sensor export or a C3D file
    (:func:`trunkdyn.segments.read_recording`; ``markers`` a marker map for C3D, ``fs`` the
    rate of a file that gives none)."""
    ds = read_recording(path, markers=markers, fs=fs, max_gap_s=preprocess.max_gap_s,
                        rigid_tolerance_mm=preprocess.rigid_tolerance_mm)
    return analyze_recording(ds, preprocess, stability)


def trial_payload(res, stability: Stability) -> dict:
    """The JSON summary of one analysed trial (``trunkdyn trial --json``)."""
    return {
        "source": res.attrs["source"], "synthetic": bool(res.attrs["synthetic"]),
        "cycles_detected": int(res["cycles_detected"]),
        "cycles_outside_tolerance": json.loads(res.attrs["cycles_outside_tolerance"]),
        "kept_s": [res.attrs["kept_start_s"], res.attrs["kept_end_s"]],
        "max_flexion_deg": res.attrs["max_flexion_deg"],
        "delay": int(res["delay"]), "dimension": int(res["dimension"]),
        "lambda_max": float(res["lambda_max"]),
        "lambda_per_cycle": float(res["lambda_per_cycle"]),
        "dim_used": stability.dim, "delay_used": stability.delay_samples,
        "theiler": res.attrs["theiler_samples"], "neighbours": res.attrs["neighbours"],
        "horizon_s": res.attrs["horizon_s"], "fit_s": [res.attrs["fit_start_s"], res.attrs["fit_end_s"]],
        "cycle_period_s": res.attrs["cycle_period_s"],
        "cycle_period_detected": bool(res.attrs["cycle_period_detected"]),
        "cycles_kept": int(res.attrs.get("cycles_kept", 0)),
        "cycles_dropped": [res.attrs["cycles_dropped_first"], res.attrs["cycles_dropped_last"]],
        "recording": {k: _json_attr(res.attrs[k]) for k in RECORDING_ATTRS if k in res.attrs},
    }


def _json_attr(value):
    """An attribute for JSON: the JSON-encoded ones decoded, numbers as numbers."""
    if isinstance(value, str) and value[:1] in "[{":
        return json.loads(value)
    return value.item() if hasattr(value, "item") else value
