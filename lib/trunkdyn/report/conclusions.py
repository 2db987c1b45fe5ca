"""The dissertation's conclusions, each judged from the compendium's files (Chapter 7).

:data:`CONCLUSIONS` declares the claims and where the dissertation states them; one small
function per claim (or per pair of claims read from the same file) computes its verdict
and the evidence, and :func:`conclusions` puts them in one table. The thresholds the
rules use are the constants of this module.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..stats import ALPHA
from .catalogue import REASONS
from .compare import tables_6_comparison
from .inputs import (MUSCLES_DIR, OUTPUT_STAGES, PUBLISHED_JSON, SYNTHETIC_JSON, TABLES_CSV,
                     model_subjects, read_json, require)

__all__ = ["CONCLUSIONS", "EOM_TOLERANCE", "ONSET_FRACTION", "LARGE_FLEXION_FRACTION",
           "SD_RANGE", "conclusions"]

#: The dissertation's conclusions (Chapter 7 and the Abstract), each with the rule that
#: judges it from the compendium's files (see :func:`conclusions`).
CONCLUSIONS = (
    {"key": "fatigue", "source": "Ch. 7; Abstract",
     "conclusion": "Muscle fatigue significantly decreased the dynamic stability of torso "
                   "movement (λmax increased with fatigue)."},
    {"key": "fatigue_task", "source": "Ch. 7 (Ch. 3); Abstract",
     "conclusion": "Fatigue-by-task asymmetry interactions did not influence spinal "
                   "stability."},
    {"key": "asymmetry", "source": "Ch. 7",
     "conclusion": "Asymmetric movements were more stable than symmetric movements when the "
                   "pelvis was restrained."},
    {"key": "dimension", "source": "Ch. 3",
     "conclusion": "The embedding dimension decreased with fatigue (reduced dynamic "
                   "complexity)."},
    {"key": "method", "source": "Ch. 7",
     "conclusion": "Kinematics-driven optimisation of a 6-body lumped-parameter model "
                   "estimates time-dependent muscle forces over one flexion-extension "
                   "movement."},
    {"key": "literature", "source": "Ch. 7",
     "conclusion": "The estimated time-dependent activation patterns agree with the published "
                   "literature."},
    {"key": "psoas", "source": "Ch. 7; Abstract",
     "conclusion": "The psoas muscles play an important role during trunk flexion-extension "
                   "with the pelvis restrained."},
    {"key": "loads", "source": "Abstract; Ch. 6",
     "conclusion": "Compression at S1 peaks at the onset of flexion, shear at large flexion "
                   "angles."},
)

#: Largest equation-of-motion residual (N or N·m) counted as "satisfied" (trunkdyn choice:
#: Ipopt's default constraint tolerance is 1e-8; 1e-6 leaves room for the recomputation).
EOM_TOLERANCE = 1e-6
#: "Onset of flexion": the first quarter of the cycle (trunkdyn choice; the cycle starts
#: upright and reaches full flexion at mid-cycle, Ch. 6).
ONSET_FRACTION = 0.25
#: "Large flexion angle": at least 80 % of the cycle's maximum trunk angle (trunkdyn choice).
LARGE_FLEXION_FRACTION = 0.8
#: A reproduced mean "differs" outside the published mean ± this many between-subject SDs
#: (trunkdyn choice).
SD_RANGE = 2.0

_NO_EFFECT = {"F": np.nan, "p": np.nan}


def _judge_synthetic(holds: bool, synthetic: bool) -> str:
    if synthetic:
        return "cannot test (SYNTHETIC)" if holds else "differs (SYNTHETIC kinematics)"
    return "supports" if holds else "differs"


def _mean(means: dict, level: str) -> float:
    return float(means.get(level, {}).get("mean", np.nan))


def _cohort_label(syn: dict) -> str:
    return "SYNTHETIC cohort" if syn.get("synthetic") else "cohort"


# --------------------------------------------------------------------------- Chapter 3

def _fatigue(pub: dict, syn: dict) -> tuple[str, str]:
    """Fatigue raises λmax: the ANOVA of Appendix C, with the SYNTHETIC cohort as evidence."""
    lam = pub.get("lambda_max", {})
    f = lam.get("effects", {}).get("fatigue", _NO_EFFECT)
    fat = lam.get("means", {}).get("fatigue", {})
    slam = syn.get("lambda_max", {})
    sfat = slam.get("means", {}).get("fatigue", {})
    sp = float(slam.get("effects", {}).get("fatigue", {}).get("p", np.nan))
    b, a = _mean(fat, "before"), _mean(fat, "after")
    return ("supports" if f["p"] < ALPHA and a > b else "differs",
            f"Appendix C re-analysed: F(1, 9) = {f['F']:.2f}, p = {f['p']:.3f}; λmax "
            f"{b:.3f} → {a:.3f} 1/s. {_cohort_label(syn)}: {_mean(sfat, 'before'):.3f} → "
            f"{_mean(sfat, 'after'):.3f} 1/s, p = {sp:.4f} "
            "(shows the pipeline detects a fatigue effect built into the generator).")


def _fatigue_task(pub: dict) -> tuple[str, str]:
    """No fatigue × asymmetry interaction in the ANOVA of Appendix C."""
    ft = pub.get("lambda_max", {}).get("effects", {}).get("fatigue:task", _NO_EFFECT)
    return ("supports" if ft["p"] >= ALPHA else "differs",
            f"Appendix C re-analysed: fatigue × asymmetry F(1, 9) = {ft['F']:.2f}, "
            f"p = {ft['p']:.3f}.")


def _asymmetry(pub: dict, published_json) -> tuple[str, str]:
    """Asymmetric below symmetric λmax with the pelvis constrained (task × pelvis, post hoc)."""
    lam = pub.get("lambda_max", {})
    tp = lam.get("effects", {}).get("task:pelvis", _NO_EFFECT)
    cells = {"asymmetric:constrained", "symmetric:constrained"}
    post = [c for c in lam.get("posthoc", [])
            if c["factors"] == "task:pelvis" and {c["cell_a"], c["cell_b"]} == cells]
    if not post:
        return "differs", "no post-hoc comparison in " + str(published_json)
    c = post[0]
    diff = c["diff"] if c["cell_a"] == "asymmetric:constrained" else -c["diff"]
    return ("supports" if tp["p"] < ALPHA and diff < 0 else "differs",
            f"Appendix C re-analysed: asymmetry × constraint F(1, 9) = {tp['F']:.2f}, "
            f"p = {tp['p']:.3f}; constrained pelvis, asymmetric − symmetric λmax = "
            f"{diff:+.4f} 1/s, Tukey p = {c['p']:.3f} (the dissertation printed the same "
            "post-hoc p).")


def _dimension(syn: dict) -> tuple[str, str]:
    """Not testable: Appendix C lists no embedding dimensions; the SYNTHETIC one as evidence."""
    sdim = syn.get("dimension", {}).get("means", {}).get("fatigue", {})
    return ("cannot test (SYNTHETIC)",
            "Appendix C lists no per-trial embedding dimensions; "
            f"{_cohort_label(syn)}: FNN dimension {_mean(sdim, 'before'):.2f} → "
            f"{_mean(sdim, 'after'):.2f} (a property of the generator).")


# --------------------------------------------------------------------------- Chapters 5-6

def _method(summaries: dict, kin_synthetic: bool) -> tuple[str, str]:
    """Every subject solved, no failed step, equations of motion within :data:`EOM_TOLERANCE`."""
    ok = [k for k, s in summaries.items() if s.get("ipopt_status") == "Solve_Succeeded"
          and not s.get("failed_steps") and float(s["max_eom_residual"]) <= EOM_TOLERANCE]
    worst = max(float(s["max_eom_residual"]) for s in summaries.values())
    schemes = sorted({str(s.get("scheme")) for s in summaries.values()})
    return ("supports" if len(ok) == len(summaries) else "differs",
            f"{len(ok)} of {len(summaries)} subjects solved ({', '.join(schemes)}), largest "
            f"equation-of-motion residual {worst:.1e}"
            + (" (on SYNTHETIC kinematics)" if kin_synthetic else "") + ".")


def _literature(kin_synthetic: bool) -> tuple[str, str]:
    """Not testable without measured kinematics and EMG or published activation curves."""
    return ("cannot test (SYNTHETIC)" if kin_synthetic else "cannot test",
            "needs the measured kinematics and EMG or published activation curves; the "
            "compendium's activations are computed from "
            + ("SYNTHETIC cycles." if kin_synthetic else "the given kinematics."))


def _psoas(tab: pd.DataFrame, subjects, kin_synthetic: bool) -> tuple[str, str]:
    """Mean maximum PS activation within the published mean ± :data:`SD_RANGE` SD (Table 6.4)."""
    ps = tab[(tab["table"] == "6.4") & (tab["quantity"] == "PS max activation %")]
    ps = ps[ps["subject"].isin(subjects)]
    pub_ps, rep_ps = ps["published"].dropna(), ps["reproduced"].dropna()
    spread = SD_RANGE * pub_ps.std(ddof=1) if len(pub_ps) > 1 else 0.0
    lo, hi = pub_ps.mean() - spread, pub_ps.mean() + spread
    holds = bool(len(rep_ps)) and lo <= rep_ps.mean() <= hi
    return (_judge_synthetic(holds, kin_synthetic),
            f"mean maximum PS activation {rep_ps.mean():.1f} % (compendium, {len(rep_ps)} "
            f"subjects) vs. {pub_ps.mean():.1f} % (Table 6.4; range mean ± {SD_RANGE:g} SD "
            f"{lo:.1f}-{hi:.1f} %). {REASONS['muscle_set']}.")


def _loads(data: dict, kin_synthetic: bool) -> tuple[str, str]:
    """Compression peaks in the first :data:`ONSET_FRACTION` of the cycle, shear at
    ≥ :data:`LARGE_FLEXION_FRACTION` of the trunk-angle range, in every subject."""
    onsets, angles = [], []
    for ds in data.values():
        t = ds["time"].values
        onsets.append((t[int(np.argmax(ds["s1_compression_N"].values))] - t[0]) / (t[-1] - t[0]))
        trunk = ds["theta_rad"].sel(body="thorax").values
        at_shear = trunk[int(np.argmax(np.abs(ds["s1_shear_N"].values)))]
        angles.append((at_shear - trunk.min()) / (trunk.max() - trunk.min()))
    holds = all(o <= ONSET_FRACTION for o in onsets) and all(
        x >= LARGE_FLEXION_FRACTION for x in angles)
    return (_judge_synthetic(holds, kin_synthetic),
            "compression peaks at " + ", ".join(f"{100 * o:.0f}" for o in onsets)
            + " % of the cycle; shear peaks at " + ", ".join(f"{100 * x:.0f}" for x in angles)
            + " % of the trunk-angle range (subjects " + ", ".join(map(str, data)) + ")"
            + ("; SYNTHETIC kinematics." if kin_synthetic else "."))


def _muscle_datasets(muscles_dir, subjects) -> dict:
    import xarray as xr

    out = {}
    for k in subjects:
        p = require(Path(muscles_dir, f"sub{k}.nc"), OUTPUT_STAGES[MUSCLES_DIR])
        with xr.open_dataset(p, engine="scipy") as ds:
            out[k] = ds.load()
    return out


def conclusions(published_json=PUBLISHED_JSON, synthetic_json=SYNTHETIC_JSON,
                tables_csv=TABLES_CSV, muscles_dir=MUSCLES_DIR, subjects=None,
                params_yaml="params.yaml") -> pd.DataFrame:
    """The dissertation's conclusions (:data:`CONCLUSIONS`) judged from the compendium's files.

    Verdicts: ``supports`` (the published per-trial data re-analysed, or the method, give
    the same conclusion), ``differs`` and ``cannot test (SYNTHETIC)`` (the claim rests on
    recordings that are not public; the compendium's SYNTHETIC result is stated as
    evidence, not as a test). On SYNTHETIC kinematics a Chapter 6 claim the compendium's
    result does not reproduce is ``differs (SYNTHETIC kinematics)``.

    Rules (constants of this module): fatigue — fatigue p < α and mean λmax after >
    before; fatigue × asymmetry — p ≥ α; asymmetry — task × pelvis p < α and post-hoc
    mean asymmetric − symmetric (pelvis constrained) < 0; method — every subject solved,
    no failed step, EOM residual ≤ :data:`EOM_TOLERANCE`; psoas — the compendium's mean
    maximum PS activation within the published mean ± :data:`SD_RANGE` SD; loads — in
    every subject compression peaks in the first :data:`ONSET_FRACTION` of the cycle and
    shear at ≥ :data:`LARGE_FLEXION_FRACTION` of the maximum trunk angle.

    Returns
    -------
    pandas.DataFrame
        ``conclusion``, ``source`` (where the dissertation states it), ``verdict``,
        ``evidence`` (numbers from the files).
    """
    pub = read_json(published_json, OUTPUT_STAGES[PUBLISHED_JSON])
    syn = read_json(synthetic_json, OUTPUT_STAGES[SYNTHETIC_JSON])
    subjects = model_subjects(subjects, params_yaml)
    tab = tables_6_comparison(tables_csv)
    summaries = {k: read_json(Path(muscles_dir, f"sub{k}.json"), OUTPUT_STAGES[MUSCLES_DIR])
                 for k in subjects}
    data = _muscle_datasets(muscles_dir, subjects)
    kin_synthetic = any(bool(s.get("synthetic")) for s in summaries.values())
    verdicts = {
        "fatigue": _fatigue(pub, syn),
        "fatigue_task": _fatigue_task(pub),
        "asymmetry": _asymmetry(pub, published_json),
        "dimension": _dimension(syn),
        "method": _method(summaries, kin_synthetic),
        "literature": _literature(kin_synthetic),
        "psoas": _psoas(tab, subjects, kin_synthetic),
        "loads": _loads(data, kin_synthetic),
    }
    return pd.DataFrame([{"conclusion": c["conclusion"], "source": c["source"],
                          "verdict": verdicts[c["key"]][0], "evidence": verdicts[c["key"]][1]}
                         for c in CONCLUSIONS])
