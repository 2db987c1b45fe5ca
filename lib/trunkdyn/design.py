"""The within-subject design of the stability study (Chapter 3).

Three factors, two levels each, two replicates per cell: fatigue (before, after the
extensor fatigue protocol) × task (symmetric, asymmetric one-handed reach) × pelvis
(lower limbs constrained, free), 16 trials per subject. Every module that names a factor,
a level, a condition or a trial takes them from here.
"""

from __future__ import annotations

import itertools
from pathlib import Path

from .errors import InputError

__all__ = ["FACTORS", "LEVELS", "REPLICATES", "ALPHA", "CONDITIONS", "condition_name",
           "trial_name", "subject_name", "cells", "parse_trial_name"]

#: Within-subject factors, in the order of the design.
FACTORS: tuple[str, ...] = ("fatigue", "task", "pelvis")
#: Their levels (Chapter 3, "Experimental design").
LEVELS: dict[str, tuple[str, str]] = {"fatigue": ("before", "after"),
                                      "task": ("symmetric", "asymmetric"),
                                      "pelvis": ("constrained", "free")}
#: Replicates of each condition (Chapter 3: two trials per condition).
REPLICATES: tuple[int, ...] = (1, 2)
#: Significance level (Chapter 3: "a significance level of α < 0.05").
ALPHA = 0.05


def condition_name(fatigue: str, task: str, pelvis: str) -> str:
    """``before_symmetric_constrained``: one cell of the design."""
    return f"{fatigue}_{task}_{pelvis}"


def trial_name(fatigue: str, task: str, pelvis: str, replicate: int) -> str:
    """``before_symmetric_constrained_r1``: one trial (a file stem)."""
    return f"{condition_name(fatigue, task, pelvis)}_r{replicate}"


def subject_name(k: int) -> str:
    """``S01`` for subject 1."""
    return f"S{k:02d}"


def cells() -> list[tuple[str, str, str, int]]:
    """Every (fatigue, task, pelvis, replicate), in the design's fixed order."""
    return list(itertools.product(*(LEVELS[f] for f in FACTORS), REPLICATES))


#: The eight conditions, in the design's order (fatigue slowest).
CONDITIONS: tuple[str, ...] = tuple(condition_name(*c)
                                    for c in itertools.product(*(LEVELS[f] for f in FACTORS)))


def parse_trial_name(name: str) -> dict:
    """``before_symmetric_constrained_r1`` (or a path with that stem) → its factor levels
    and replicate: ``{"fatigue": …, "task": …, "pelvis": …, "replicate": 1}``.

    Raises
    ------
    InputError
        The name is not ``<fatigue>_<task>_<pelvis>_r<k>`` with known levels.
    """
    parts = Path(name).stem.split("_")
    if len(parts) != 4 or not parts[3].startswith("r") or not parts[3][1:].isdigit():
        raise InputError(f"trial name {name!r} is not <fatigue>_<task>_<pelvis>_r<k>")
    f, t, p, r = parts
    for factor, level in zip(FACTORS, (f, t, p)):
        if level not in LEVELS[factor]:
            raise InputError(f"trial name {name!r}: unknown {factor} level {level!r}")
    return {"fatigue": f, "task": t, "pelvis": p, "replicate": int(r[1:])}
