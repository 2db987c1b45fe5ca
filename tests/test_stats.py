"""Table 3.2 and the Chapter 3 statistics reproduced from the published Appendix C."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from trunkdyn.errors import InputError
from trunkdyn.stats import (cell_summary, matches_printed, read_trials, rm_anova,
                            tukey_interaction)

from .conftest import DISSERTATION, ROOT

PUB = ROOT / "data" / "published"


@pytest.fixture(scope="module")
def appendix_c():
    return read_trials(PUB / "appendix_c_lambda.csv", dv="lambda_max")


def _printed(measure):
    t = pd.read_csv(PUB / "table_3_2.csv", comment="#", dtype=str)
    return t[t.measure == measure]


def test_appendix_c_table_shape(appendix_c):
    assert len(appendix_c) == 160
    assert appendix_c.subject.nunique() == 10
    assert appendix_c.groupby(["subject", "fatigue", "task", "pelvis"]).size().eq(2).all()


@pytest.mark.skipif(not DISSERTATION.exists(), reason="the dissertation text is not beside the repo")
def test_appendix_c_transcription_matches_dissertation(appendix_c):
    """Each printed row of Appendix C equals the CSV's values for that subject."""
    text = DISSERTATION.read_text(encoding="utf-8")
    block = text[text.index("The Lyapunov Exponents"):text.index("IVD Rest Lengths")]
    seen = 0
    for header, body in re.findall(r"sub\tgen\t([^\n]+)\n((?:\d+\t[fm]\t[^\n]+\n?)+)", block):
        cols = header.split("\t")
        for line in body.strip().splitlines():
            sub, gen, *vals = line.split("\t")
            for col, v in zip(cols, vals):
                parts = col.split("-")
                row = appendix_c[(appendix_c.subject == f"{gen.upper()}{sub}")
                                 & (appendix_c.fatigue == {"bf": "before", "af": "after"}[parts[1]])
                                 & (appendix_c.task == ("asymmetric" if parts[0].startswith("as") else "symmetric"))
                                 & (appendix_c.pelvis == ("free" if "nps" in parts else "constrained"))
                                 & (appendix_c.replicate == int(parts[0][-1]))]
                assert len(row) == 1 and row.lambda_max.iloc[0] == float(v)
                seen += 1
    assert seen == 160


def test_table_3_2_lambda_reproduced(appendix_c):
    table = rm_anova(appendix_c, "lambda_max")
    printed = _printed("lambda_max")
    assert len(printed) == 6  # five rows of Table 3.2 + asymmetry × constraint in the text
    for _, row in printed.iterrows():
        got = table.loc[row.effect]
        assert got.df_num == 1 and got.df_den == 9
        assert matches_printed(got.F, row.F), (row.effect, got.F, row.F)
        assert matches_printed(got.p, row.p), (row.effect, got.p, row.p)
    # Three-way interaction "not statistically significant" (Table 3.2 caption).
    assert table.loc["fatigue:task:pelvis", "p"] > 0.05


def test_published_means_reproduced(appendix_c):
    means = pd.read_csv(PUB / "chapter3_means.csv", comment="#", dtype=str)
    lam = means[means.measure == "lambda_max"]
    assert len(lam) == 5
    for _, row in lam.iterrows():
        by = [f for f in ("fatigue", "task", "pelvis") if isinstance(row[f], str)]
        summary = cell_summary(appendix_c, "lambda_max", by)
        key = tuple(row[f] for f in by)
        got = summary.loc[key if len(key) > 1 else key[0]]
        assert matches_printed(got["mean"], row["mean"]), (key, got["mean"])
        assert matches_printed(got["sd"], row["sd"]), (key, got["sd"])


def test_posthoc_tukey_reproduces_text(appendix_c):
    ph = pd.read_csv(PUB / "chapter3_posthoc.csv", comment="#", dtype=str)
    tk = tukey_interaction(appendix_c, "lambda_max", ("task", "pelvis"))
    for _, row in ph[ph.measure == "lambda_max"].iterrows():
        hit = tk[((tk.cell_a == row.cell_a) & (tk.cell_b == row.cell_b))
                 | ((tk.cell_a == row.cell_b) & (tk.cell_b == row.cell_a))]
        assert len(hit) == 1
        assert matches_printed(hit.p.iloc[0], row.p), (row.cell_a, row.cell_b, hit.p.iloc[0])



def test_tukey_with_a_zero_error_term_is_undefined_not_infinite():
    """A measure that is additive in subject and cell (zero interaction residual, as an
    integer dimension equal in every trial gives): q and p are NaN, with no division
    warning; a measure with noise gets finite q."""
    import warnings

    rows = [{"subject": s, "fatigue": f, "task": t, "pelvis": pv,
             "lambda_max": s + 2.0 * (t == "asymmetric")}
            for s in range(1, 4) for f in ("before", "after") for t in ("symmetric", "asymmetric")
            for pv in ("constrained", "free")]
    df = pd.DataFrame(rows)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tk = tukey_interaction(df, "lambda_max", ("task", "pelvis"))
    assert tk.q.isna().all() and tk.p.isna().all()
    df["lambda_max"] += np.random.default_rng(0).normal(0, 0.1, len(df))
    tk = tukey_interaction(df, "lambda_max", ("task", "pelvis"))
    assert np.isfinite(tk.q).all() and tk.p.between(0, 1).all()

def test_anova_against_closed_form_for_one_factor():
    """A 2-level within factor: F equals the squared paired t statistic."""
    rng = np.random.default_rng(0)
    rows = []
    for s in range(8):
        base = rng.normal()
        for f in ("before", "after"):
            for t in ("symmetric", "asymmetric"):
                for p in ("constrained", "free"):
                    rows.append({"subject": s, "fatigue": f, "task": t, "pelvis": p,
                                 "y": base + (0.3 if f == "after" else 0) + rng.normal(0, .2)})
    df = pd.DataFrame(rows)
    table = rm_anova(df, "y")
    d = (df[df.fatigue == "after"].groupby("subject").y.mean()
         - df[df.fatigue == "before"].groupby("subject").y.mean())
    t = d.mean() / (d.std(ddof=1) / np.sqrt(len(d)))
    assert table.loc["fatigue", "F"] == pytest.approx(t**2, rel=1e-10)


def test_matches_printed():
    assert matches_printed(13.948391, "13.950")   # printed 13.95, padded
    assert matches_printed(0.004663, "0.005")
    assert matches_printed(5.269507, "5.270")
    assert not matches_printed(5.2640, "5.270")
    assert not matches_printed(0.0536, "0.053")


def test_bad_tables(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("subject,fatigue,task,lambda_max\n1,before,symmetric,0.9\n")
    with pytest.raises(InputError, match="missing column"):
        read_trials(p)
    p.write_text("subject,fatigue,task,pelvis,lambda_max\n1,tired,symmetric,free,0.9\n")
    with pytest.raises(InputError, match="unknown level"):
        read_trials(p)
    p.write_text("subject,fatigue,task,pelvis,lambda_max\n1,before,symmetric,free,abc\n")
    with pytest.raises(InputError, match="non-numeric"):
        read_trials(p, dv="lambda_max")
    df = pd.DataFrame({"subject": [1, 1], "fatigue": ["before", "after"],
                       "task": ["symmetric"] * 2, "pelvis": ["free"] * 2, "y": [1.0, 2.0]})
    with pytest.raises(InputError, match="lack some of the 8 conditions"):
        rm_anova(df, "y")
