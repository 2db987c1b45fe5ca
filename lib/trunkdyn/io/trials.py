"""The per-trial result files of the stability pipeline: ``<dir>/<subject>/<trial>.nc``.

``trunkdyn trials`` (stage ``trials``) writes one netCDF per trial; the aggregate,
sensitivity and notebook stages read them back. The layout is here, once.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..design import parse_trial_name
from ..errors import InputError
from .netcdf import read_netcdf

__all__ = ["trial_files", "read_trial_series"]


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


def read_trial_series(path) -> dict:
    """The preprocessed series and settings stored for one trial.

    Returns
    -------
    dict
        ``path``, ``subject``, the factor levels and ``replicate``, ``x`` (rad),
        ``theiler`` (samples), ``dt`` (s), ``stored_lambda_max`` (1/s), ``synthetic`` and
        the stored analysis settings ``dim``, ``delay``, ``fit`` (s), ``horizon`` (s) and
        ``neighbours`` (the pool of nearest neighbours).

    Raises
    ------
    InputError
        The file is missing or is not a ``trunkdyn trials`` output.
    """
    ds = read_netcdf(path, stage="trials")
    if "x" not in ds or "theiler_samples" not in ds.attrs:
        raise InputError("holds no preprocessed series x and Theiler window "
                         "(not a `trunkdyn trials` output)", source=str(path))
    f = Path(path)
    return {
        "path": str(f), "subject": str(ds.attrs.get("subject", f.parent.name)),
        **parse_trial_name(ds.attrs.get("condition", f.stem)),
        "x": np.asarray(ds["x"].values, float),
        "theiler": int(ds.attrs["theiler_samples"]),
        "dt": float(ds.attrs["dt_s"]),
        "stored_lambda_max": float(ds["lambda_max"]) if "lambda_max" in ds else np.nan,
        "synthetic": int(ds.attrs.get("synthetic", 0)),
        "dim": int(ds.attrs["embedding_dim_used"]),
        "delay": int(ds.attrs["delay_samples_used"]),
        "fit": (float(ds.attrs["fit_start_s"]), float(ds.attrs["fit_end_s"])),
        "horizon": float(ds["lag_time"].values[-1]),
        # results written before the attribute existed used the followable pool
        "neighbours": str(ds.attrs.get("neighbours", "followable")),
    }
