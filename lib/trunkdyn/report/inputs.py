"""Reading the pipeline's outputs and the transcribed tables for the Chapter 7 comparisons.

The default paths (relative to the repository root, the working directory of the
notebooks and of ``dvc repro``), the DVC stage that writes each of them
(:data:`OUTPUT_STAGES`), and readers that turn a missing or malformed file into an
:class:`~trunkdyn.errors.InputError` naming the file and the stage to rerun.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ..errors import InputError

__all__ = ["OUTPUT_STAGES", "PUBLISHED_JSON", "SYNTHETIC_JSON", "REST_DIR", "TABLES_CSV",
           "MUSCLES_DIR", "TABLE_3_2", "MEANS", "POSTHOC", "REST_CSV", "LOADS_CSV",
           "require", "read_json", "read_csv", "check_columns", "model_subjects"]

PUBLISHED_JSON = "results/stats/published.json"
SYNTHETIC_JSON = "results/stats/synthetic.json"
REST_DIR = "results/rest_lengths"
TABLES_CSV = "results/model/tables_6.csv"
MUSCLES_DIR = "results/muscles"
TABLE_3_2 = "data/published/table_3_2.csv"
MEANS = "data/published/chapter3_means.csv"
POSTHOC = "data/published/chapter3_posthoc.csv"
REST_CSV = "data/published/appendix_c_rest_lengths.csv"
LOADS_CSV = "data/published/appendix_c_standing_loads.csv"

#: The DVC stage that writes each default output (tests/test_report.py checks dvc.yaml).
OUTPUT_STAGES = {
    PUBLISHED_JSON: "stats_published",
    SYNTHETIC_JSON: "stats_synthetic",
    REST_DIR: "rest_lengths",
    TABLES_CSV: "tables_6",
    MUSCLES_DIR: "muscle_forces",
}


def _missing(path, stage: str | None) -> InputError:
    if stage is None:
        return InputError("no such file (a table transcribed from the dissertation, kept in "
                          "git under data/published)", source=str(path))
    return InputError(f"missing; it is made by the DVC stage '{stage}' (run `dvc repro "
                      f"{stage}`)", source=str(path))


def require(path, stage: str | None) -> Path:
    """``path`` as a :class:`~pathlib.Path` if it exists.

    ``stage`` is the DVC stage that makes it, None for a table kept in git; the
    :class:`~trunkdyn.errors.InputError` for a missing file names it.
    """
    p = Path(path)
    if not p.exists():
        raise _missing(p, stage)
    return p


def read_json(path, stage: str | None) -> dict:
    """A JSON report of the DVC stage ``stage``."""
    p = require(path, stage)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(f"is not valid JSON ({exc.msg}); rerun `dvc repro {stage}`",
                         source=str(p), where=f"line {exc.lineno}") from None


def read_csv(path, stage: str | None, **kw) -> pd.DataFrame:
    """A CSV table (``#`` starts a comment); ``kw`` go to :func:`pandas.read_csv`."""
    p = require(path, stage)
    try:
        return pd.read_csv(p, comment="#", **kw)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"is not a readable CSV table ({exc})", source=str(p)) from None


def check_columns(df: pd.DataFrame, needed, path) -> None:
    """Raise :class:`~trunkdyn.errors.InputError` naming the ``needed`` columns ``df`` lacks."""
    missing = [c for c in needed if c not in df.columns]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}", source=str(path))


def model_subjects(subjects, params_yaml) -> list[int]:
    """``subjects`` as ints, or ``model.subjects`` of ``params_yaml`` when None."""
    if subjects is not None:
        return [int(k) for k in subjects]
    from ..config import load_config

    return list(load_config(params_yaml).model.subjects)
