"""Stage ``synth``: the SYNTHETIC cohort of the stability study, with its ground truth."""

from __future__ import annotations

from pathlib import Path

from ..config import Config
from ..io.atomic import write_text_atomic

__all__ = ["synth"]


def synth(out_dir, config: Config) -> dict:
    """Write the SYNTHETIC cohort (``config.synth``, subjects of ``config.cohort``) as
    sensor exports ``<out_dir>/<subject>/<trial>.exp`` and its ground truth
    ``truth.csv``."""
    import pandas as pd

    from ..synth.cohort import write_cohort

    out = Path(out_dir)
    rows = write_cohort(out, config.synth, subjects=config.cohort.subject_numbers)
    table = pd.DataFrame(rows)
    text = ("# SYNTHETIC cohort ground truth (trunkdyn.synth); lambda_true: local divergence "
            "rate of the generating model, 1/s\n" + table.to_csv(index=False))
    write_text_atomic(out / "truth.csv", text)
    return {"trials": len(rows), "subjects": int(table["subject"].nunique()),
            "directory": str(out), "synthetic": True}
