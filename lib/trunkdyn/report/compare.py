"""The published tables beside the compendium's results: Chapter 3, Appendix C, Tables 6.4-6.5.

Each function reads one pipeline output (:mod:`.inputs`) and the table transcribed under
``data/published/`` and returns a :class:`pandas.DataFrame` with the published value, the
reproduced one, their difference and the reason they differ (:data:`.catalogue.REASONS`).
Tables built from the SYNTHETIC cohort or from SYNTHETIC kinematics say so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..stats import ALPHA, matches_printed
from .catalogue import reason
from .inputs import (LOADS_CSV, MEANS, OUTPUT_STAGES, POSTHOC, PUBLISHED_JSON, REST_CSV, REST_DIR,
                     SYNTHETIC_JSON, TABLE_3_2, TABLES_CSV, check_columns, model_subjects,
                     read_csv, read_json)

__all__ = ["table_3_2_comparison", "chapter3_text_comparison", "synthetic_anova_comparison",
           "rest_length_comparison", "tables_6_comparison"]


# --------------------------------------------------------------------------- Chapter 3

def _printed_float(text) -> float:
    return float(str(text).strip())


def table_3_2_comparison(published_json=PUBLISHED_JSON, printed_csv=TABLE_3_2) -> pd.DataFrame:
    """Table 3.2 as printed beside the ANOVA of Appendix C's per-trial λmax.

    Returns
    -------
    pandas.DataFrame
        One row per printed F and p: ``measure``, ``effect``, ``statistic`` (F | p),
        ``printed`` (as printed), ``published`` (float), ``reproduced`` (from
        ``published_json``; NaN for the embedding dimension, whose per-trial values are not
        published), ``difference`` (reproduced − published), ``matches printed precision``
        and ``reason``.
    """
    report = read_json(published_json, OUTPUT_STAGES[PUBLISHED_JSON])
    printed = read_csv(printed_csv, None, dtype={"F": str, "p": str})
    check_columns(printed, ("measure", "effect", "F", "p", "source"), printed_csv)
    rows = []
    for r in printed.itertuples(index=False):
        eff = (report.get(r.measure) or {}).get("effects", {}).get(r.effect)
        for stat in ("F", "p"):
            text = getattr(r, stat)
            pub = _printed_float(text)
            rep = float(eff[stat]) if eff else np.nan
            rows.append({"measure": r.measure, "effect": r.effect, "statistic": stat,
                         "printed": text, "published": pub, "reproduced": rep,
                         "difference": rep - pub,
                         "matches printed precision": bool(eff) and matches_printed(rep, text),
                         "source": r.source,
                         "reason": reason(("same",) if eff else ("not_published",))})
    return pd.DataFrame(rows)


def chapter3_text_comparison(published_json=PUBLISHED_JSON, means_csv=MEANS,
                             posthoc_csv=POSTHOC) -> pd.DataFrame:
    """The Chapter 3 text's fatigue means (± SD) and post-hoc p beside Appendix C's analysis.

    Only the values ``published_json`` holds are compared (the fatigue means and the
    post-hoc tests of each measure it analysed); the embedding dimension's rows have no
    reproduced value (its per-trial values are not published).
    """
    report = read_json(published_json, OUTPUT_STAGES[PUBLISHED_JSON])
    means = read_csv(means_csv, None, dtype={"mean": str, "sd": str})
    check_columns(means, ("measure", "fatigue", "task", "pelvis", "mean", "sd"), means_csv)
    rows = []
    for r in means.itertuples(index=False):
        only_fatigue = isinstance(r.fatigue, str) and not isinstance(r.task, str) \
            and not isinstance(r.pelvis, str)
        if not only_fatigue:
            continue
        entry = (report.get(r.measure) or {}).get("means", {}).get("fatigue", {}).get(r.fatigue)
        for stat in ("mean", "sd"):
            text = getattr(r, stat)
            rep = float(entry[stat]) if entry else np.nan
            rows.append({"measure": r.measure, "value": f"{stat} {r.fatigue} fatigue",
                         "printed": text, "published": _printed_float(text), "reproduced": rep,
                         "difference": rep - _printed_float(text),
                         "matches printed precision": bool(entry) and matches_printed(rep, text),
                         "reason": reason(("same",) if entry else ("not_published",))})
    posthoc = read_csv(posthoc_csv, None, dtype={"p": str})
    check_columns(posthoc, ("measure", "factors", "cell_a", "cell_b", "p"), posthoc_csv)
    for r in posthoc.itertuples(index=False):
        found = [c for c in (report.get(r.measure) or {}).get("posthoc", [])
                 if c["factors"] == r.factors and {c["cell_a"], c["cell_b"]} == {r.cell_a, r.cell_b}]
        rep = float(found[0]["p"]) if found else np.nan
        rows.append({"measure": r.measure, "value": f"post-hoc p, {r.cell_a} vs. {r.cell_b}",
                     "printed": r.p, "published": _printed_float(r.p), "reproduced": rep,
                     "difference": rep - _printed_float(r.p),
                     "matches printed precision": bool(found) and matches_printed(rep, r.p),
                     "reason": reason(("same",) if found else ("not_published",))})
    return pd.DataFrame(rows)


def _fatigue_direction(after: float, before: float) -> str:
    if not (np.isfinite(after) and np.isfinite(before)):
        return "—"
    return "after > before" if after > before else ("after < before" if after < before
                                                     else "no change")


def synthetic_anova_comparison(synthetic_json=SYNTHETIC_JSON, printed_csv=TABLE_3_2,
                               means_csv=MEANS) -> pd.DataFrame:
    """Table 3.2's effects beside the ANOVA of the SYNTHETIC cohort: significance only.

    The SYNTHETIC cohort has no measured counterpart, so its F and p are not differences
    from the published ones; what is compared is whether each effect is significant at
    α = 0.05 in both, and for the fatigue effect the direction of the change of the means.

    Returns
    -------
    pandas.DataFrame
        ``data`` (``SYNTHETIC cohort``, or ``cohort`` if the report is not marked
        synthetic), ``measure``, ``effect``, ``published p``, ``published significant``,
        ``reproduced F``, ``reproduced p``, ``reproduced significant``,
        ``significance agrees``, ``published direction``, ``reproduced direction``
        (fatigue only), ``reason``.
    """
    report = read_json(synthetic_json, OUTPUT_STAGES[SYNTHETIC_JSON])
    synthetic = bool(report.get("synthetic", False))
    printed = read_csv(printed_csv, None, dtype={"F": str, "p": str})
    check_columns(printed, ("measure", "effect", "F", "p"), printed_csv)
    means = read_csv(means_csv, None)
    only_fatigue = means["fatigue"].notna() & means["task"].isna() & means["pelvis"].isna()
    rows = []
    for r in printed.itertuples(index=False):
        entry = report.get(r.measure) or {}
        eff = entry.get("effects", {}).get(r.effect)
        pub_p = _printed_float(r.p)
        rep_p = float(eff["p"]) if eff else np.nan
        row = {"data": "SYNTHETIC cohort" if synthetic else "cohort", "measure": r.measure,
               "effect": r.effect, "published p": pub_p, "published significant": pub_p < ALPHA,
               "reproduced F": float(eff["F"]) if eff else np.nan, "reproduced p": rep_p,
               "reproduced significant": bool(eff) and rep_p < ALPHA,
               "significance agrees": bool(eff) and (pub_p < ALPHA) == (rep_p < ALPHA),
               "published direction": "—", "reproduced direction": "—"}
        if r.effect == "fatigue":
            pm = means[only_fatigue & (means["measure"] == r.measure)].set_index("fatigue")["mean"]
            row["published direction"] = _fatigue_direction(pm.get("after", np.nan),
                                                            pm.get("before", np.nan))
            fm = entry.get("means", {}).get("fatigue", {})
            row["reproduced direction"] = _fatigue_direction(
                fm.get("after", {}).get("mean", np.nan), fm.get("before", {}).get("mean", np.nan))
        keys = ["synthetic_cohort"] if synthetic else []
        if r.measure == "dimension":
            keys.append("generator_dimension")
        elif r.effect != "fatigue" and synthetic:
            keys.append("fatigue_only")
        if not eff:
            row["reason"] = (entry.get("note") or "no ANOVA in the report") + (
                "; " + reason(keys) if keys else "")
        else:
            row["reason"] = reason(keys) if keys else reason(("same",))
        rows.append(row)
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- Chapters 5-6

def rest_length_comparison(rest_dir=REST_DIR, rest_csv=REST_CSV, loads_csv=LOADS_CSV,
                           subjects=None, params_yaml="params.yaml") -> pd.DataFrame:
    """Appendix C's disc rest lengths and standing S1 loads beside ``trunkdyn rest-lengths``.

    Parameters
    ----------
    rest_dir : path-like
        Directory of the ``sub<k>.json`` reports of the ``rest_lengths`` stages.
    rest_csv, loads_csv : path-like
        Appendix C as transcribed (``disc, standing_mm, sub<k>_mm``; ``subject,
        compression_N, shear_N``).
    subjects : sequence of int, optional
        Model subjects; default ``model.subjects`` of ``params_yaml``.

    Returns
    -------
    pandas.DataFrame
        ``subject``, ``quantity``, ``unit``, ``published``, ``reproduced``,
        ``difference`` (reproduced − published), ``reason``.
    """
    subjects = model_subjects(subjects, params_yaml)
    rest = read_csv(rest_csv, None)
    loads = read_csv(loads_csv, None)
    check_columns(rest, ["disc"] + [f"sub{k}_mm" for k in subjects], rest_csv)
    check_columns(loads, ("subject", "compression_N", "shear_N"), loads_csv)
    loads = loads.set_index("subject")
    rows = []
    for k in subjects:
        rep = read_json(Path(rest_dir, f"sub{k}.json"), OUTPUT_STAGES[REST_DIR])
        for disc, pub in zip(rest["disc"], rest[f"sub{k}_mm"]):
            val = float(rep["rest_lengths_mm"][disc])
            rows.append({"subject": k, "quantity": f"rest length {disc}", "unit": "mm",
                         "published": float(pub), "reproduced": val,
                         "difference": val - float(pub), "reason": reason(("posture",))})
        for q, key, col, why in (("standing compression at S1", "standing_compression_N",
                                  "compression_N", "same"),
                                 ("standing shear at S1", "standing_shear_N", "shear_N",
                                  "posture")):
            pub, val = float(loads.loc[k, col]), float(rep[key])
            rows.append({"subject": k, "quantity": q, "unit": "N", "published": pub,
                         "reproduced": val, "difference": val - pub, "reason": reason((why,))})
    return pd.DataFrame(rows)


def _number(text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return np.nan


def tables_6_comparison(tables_csv=TABLES_CSV) -> pd.DataFrame:
    """Tables 6.4 (maximum activation, %) and 6.5 (maximum S1 loads, N) with differences.

    Reads the ``tables_6`` stage's CSV, which already holds the compendium's value beside
    the dissertation's for each subject.

    Returns
    -------
    pandas.DataFrame
        ``table``, ``subject``, ``quantity``, ``published``, ``reproduced`` (NaN for a
        group absent from the muscle geometry), ``difference``, ``data`` (``SYNTHETIC
        kinematics`` or ``measured kinematics``), ``reason``.
    """
    tab = read_csv(tables_csv, OUTPUT_STAGES[TABLES_CSV],
                    dtype={"table": str, "trunkdyn": str, "dissertation": str})
    check_columns(tab, ("table", "subject", "quantity", "trunkdyn", "dissertation",
                   "synthetic_kinematics"), tables_csv)
    rows = []
    for r in tab.itertuples(index=False):
        pub, rep = _number(r.dissertation), _number(r.trunkdyn)
        synthetic = bool(int(r.synthetic_kinematics))
        if np.isnan(rep):
            keys = ("absent_group",)
        elif np.isnan(pub):
            keys = ("not_in_table",)
        else:
            keys = (("synthetic_kinematics",) if synthetic else ()) + ("muscle_set", "exact_eom")
        rows.append({"table": r.table, "subject": int(r.subject), "quantity": r.quantity,
                     "published": pub, "reproduced": rep, "difference": rep - pub,
                     "data": "SYNTHETIC kinematics" if synthetic else "measured kinematics",
                     "reason": reason(keys)})
    return pd.DataFrame(rows)
