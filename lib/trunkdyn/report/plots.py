"""The Chapter 7 figures: reproduced against published values, and the fatigue means.

Functions take the tables of :mod:`.compare` or the pipeline's files and return a
matplotlib figure.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .inputs import MEANS, OUTPUT_STAGES, PUBLISHED_JSON, SYNTHETIC_JSON, read_csv, read_json

__all__ = ["plot_published_vs_reproduced", "plot_fatigue_means"]


def plot_published_vs_reproduced(df: pd.DataFrame, *, title: str, unit: str = "",
                                 by: str = "quantity", ax=None):
    """Scatter of ``reproduced`` against ``published`` (rows with both), with y = x.

    Points are coloured by ``by`` (e.g. the quantity); returns the figure.
    """
    import matplotlib.pyplot as plt

    d = df.dropna(subset=["published", "reproduced"])
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.5, 4.8))
    else:
        fig = ax.figure
    groups = list(dict.fromkeys(d[by]))
    cmap = plt.get_cmap("tab20")
    for i, g in enumerate(groups):
        s = d[d[by] == g]
        ax.plot(s["published"], s["reproduced"], "o", ms=5, color=cmap(i % 20), label=str(g))
    if len(d):
        lo = float(min(d["published"].min(), d["reproduced"].min()))
        hi = float(max(d["published"].max(), d["reproduced"].max()))
        pad = 0.05 * (hi - lo or 1.0)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=0.8, label="y = x")
    u = f" ({unit})" if unit else ""
    ax.set(xlabel=f"published{u}", ylabel=f"reproduced{u}", title=title)
    ax.legend(fontsize=6, ncol=2 if len(groups) > 8 else 1, loc="best")
    return fig


def plot_fatigue_means(published_json=PUBLISHED_JSON, synthetic_json=SYNTHETIC_JSON,
                       means_csv=MEANS, measure: str = "lambda_max", ylabel: str = "λmax (1/s)"):
    """Figure 3.4/3.5-style bars: printed means ± SD, Appendix C re-analysed, SYNTHETIC cohort.

    A source without the measure (Appendix C has no embedding dimensions) is left out.
    """
    import matplotlib.pyplot as plt

    pub = read_json(published_json, OUTPUT_STAGES[PUBLISHED_JSON])
    syn = read_json(synthetic_json, OUTPUT_STAGES[SYNTHETIC_JSON])
    means = read_csv(means_csv, None)
    only = means["fatigue"].notna() & means["task"].isna() & means["pelvis"].isna()
    printed = means[only & (means["measure"] == measure)].set_index("fatigue")
    levels = ("before", "after")
    series = []
    if len(printed):
        series.append(("printed (Ch. 3 text)", [printed.loc[lv, "mean"] for lv in levels],
                       [printed.loc[lv, "sd"] for lv in levels], "0.75"))
    for label, rep, color in (("Appendix C re-analysed", pub, "tab:blue"),
                              ("SYNTHETIC cohort" if syn.get("synthetic") else "cohort", syn,
                               "tab:orange")):
        fm = (rep.get(measure) or {}).get("means", {}).get("fatigue")
        if fm:
            series.append((label, [fm[lv]["mean"] for lv in levels],
                           [fm[lv]["sd"] for lv in levels], color))
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    width = 0.8 / max(len(series), 1)
    for i, (label, m, s, color) in enumerate(series):
        x = np.arange(len(levels)) + (i - (len(series) - 1) / 2) * width
        ax.bar(x, m, width, yerr=s, capsize=4, color=color, edgecolor="k", label=label)
    ax.set_xticks(range(len(levels)), [f"{lv} fatigue" for lv in levels])
    ax.set(ylabel=ylabel, title=f"{ylabel.split(' (')[0]} before and after fatigue (mean ± SD)")
    ax.legend(fontsize=7, loc="lower right")
    return fig
