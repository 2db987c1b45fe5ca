"""The dissertation's figures and tables, where the compendium shows each, and why it differs.

:data:`REASONS` are the short, declared reasons a reproduced value differs from (or equals)
the published one, used by every comparison of Chapter 7; :data:`PUBLISHED_ITEMS` lists
the dissertation's figures and tables with the notebook and caption that show each.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..errors import InputError

__all__ = ["REASONS", "PUBLISHED_ITEMS", "reason", "published_items"]

#: Why a reproduced value differs from (or equals) the published one: short and factual.
REASONS = {
    "same": "same data, same method",
    "not_published": "per-trial values not published: cannot be recomputed",
    "synthetic_cohort": "SYNTHETIC cohort (the recordings are not public)",
    "fatigue_only": "SYNTHETIC generator has a fatigue effect only",
    "generator_dimension": "SYNTHETIC dimension is the generator's, not the trunk's",
    "synthetic_kinematics": "SYNTHETIC kinematics (measured cycles not public)",
    "muscle_set": "different muscle set (MyoTorso, no LD)",
    "absent_group": "group absent from the MyoTorso geometry",
    "not_in_table": "group not reported in Table 6.4",
    "exact_eom": "equations of motion exact (dissertation: penalty term)",
    "posture": "Appendix C's standing posture and solver not reported",
    "photograph": "photograph or schematic: no data to reproduce",
    "demographics": "description of the participants: nothing to compute",
    "generated_series": "same system, series generated here",
    "matched_input": "input: SYNTHETIC cycles matched to the printed extremes",
}

#: The dissertation's figures and tables, where the compendium shows each (notebook and
#: the caption it uses there), on which data, and the reason(s) it differs.
PUBLISHED_ITEMS = (
    {"item": "Figure 2.1", "title": "Lorenz attractor", "notebook": "02_stability_background",
     "shown_as": "Figure 2.1", "data": "Lorenz system integrated by scipy (DOP853)",
     "reasons": ("generated_series",)},
    {"item": "Figure 2.2", "title": "AMI vs. time lag", "notebook": "02_stability_background",
     "shown_as": "Figure 2.2", "data": "x(t) of the Lorenz system",
     "reasons": ("generated_series",)},
    {"item": "Figure 2.3", "title": "false nearest neighbours vs. dimension",
     "notebook": "02_stability_background", "shown_as": "Figure 2.3",
     "data": "x(t) of the Lorenz system", "reasons": ("generated_series",)},
    {"item": "Figure 2.4", "title": "reconstructed Lorenz dynamics",
     "notebook": "02_stability_background", "shown_as": "Figure 2.4",
     "data": "x(t) of the Lorenz system", "reasons": ("generated_series",)},
    {"item": "Figure 2.5", "title": "mean log divergence vs. time",
     "notebook": "02_stability_background", "shown_as": "Figure 2.5",
     "data": "x(t) of the Lorenz system", "reasons": ("generated_series",)},
    {"item": "Table 3.1", "title": "subject demographics", "notebook": None, "shown_as": None,
     "data": None, "reasons": ("demographics",)},
    {"item": "Figure 3.1", "title": "stability assessment protocol", "notebook": None,
     "shown_as": None, "data": None, "reasons": ("photograph",)},
    {"item": "Figure 3.2", "title": "fatigue protocol", "notebook": None, "shown_as": None,
     "data": None, "reasons": ("photograph",)},
    {"item": "Figure 3.3", "title": "reconstructed trunk dynamics (3 delay coordinates)",
     "notebook": "03_fatigue_stability", "shown_as": "Figure 3.3",
     "data": "one SYNTHETIC trial (data/synthetic)", "reasons": ("synthetic_cohort",)},
    {"item": "Table 3.2", "title": "ANOVA of n and λmax", "notebook": "03_fatigue_stability",
     "shown_as": "Table 3.2", "data": "Appendix C (λmax of 160 trials); SYNTHETIC cohort",
     "reasons": ("same", "not_published")},
    {"item": "Figure 3.4", "title": "embedding dimension before/after fatigue",
     "notebook": "03_fatigue_stability", "shown_as": "Figure 3.4",
     "data": "printed means (Ch. 3 text) beside the SYNTHETIC cohort",
     "reasons": ("not_published", "generator_dimension")},
    {"item": "Figure 3.5", "title": "λmax before/after fatigue",
     "notebook": "03_fatigue_stability", "shown_as": "Figure 3.5",
     "data": "Appendix C (160 trials) beside the SYNTHETIC cohort",
     "reasons": ("same", "synthetic_cohort")},
    {"item": "Figure 5.1", "title": "sagittal rigid-body model, upright",
     "notebook": "04_biomechanical_modeling", "shown_as": "Figure 5.1",
     "data": "Table 6.1 and MyoTorso muscle paths", "reasons": ("muscle_set",)},
    {"item": "Figures 5.2-5.7", "title": "schematics of kinematics, discs, muscles, inertia",
     "notebook": None, "shown_as": None, "data": None, "reasons": ("photograph",)},
    {"item": "Table 6.1", "title": "physical properties of subjects",
     "notebook": "05_model_construction", "shown_as": "Table 6.1",
     "data": "data/published/table_6_1.csv (input)", "reasons": ("same",)},
    {"item": "Figure 6.1", "title": "sagittal rigid-body model, upright",
     "notebook": "04_biomechanical_modeling", "shown_as": "Figure 5.1",
     "data": "Table 6.1 and MyoTorso muscle paths", "reasons": ("muscle_set",)},
    {"item": "Tables 6.2-6.3", "title": "extreme angles and angular velocities",
     "notebook": "05_model_construction", "shown_as": "Tables 6.2 and 6.3",
     "data": "SYNTHETIC cycles (data/synthetic_cycles)", "reasons": ("matched_input",)},
    {"item": "Figures 6.2-6.11", "title": "angles, velocities and activations per subject",
     "notebook": "06_muscle_forces", "shown_as": "Figures 6.2–6.11",
     "data": "results/muscles (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set", "exact_eom")},
    {"item": "Figure 6.12", "title": "compression at S1 vs. time",
     "notebook": "06_muscle_forces", "shown_as": "Figures 6.12–6.13",
     "data": "results/muscles (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set")},
    {"item": "Figure 6.13", "title": "shear at S1 vs. time",
     "notebook": "06_muscle_forces", "shown_as": "Figures 6.12–6.13",
     "data": "results/muscles (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set")},
    {"item": "Tables 6.4-6.5", "title": "maximum activations; maximum S1 loads",
     "notebook": "06_muscle_forces", "shown_as": "Tables 6.4 and 6.5",
     "data": "results/model/tables_6.csv (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set", "exact_eom")},
    {"item": "Appendix C rest lengths", "title": "disc rest lengths, standing S1 loads",
     "notebook": "05_model_construction", "shown_as": "Appendix C",
     "data": "results/rest_lengths", "reasons": ("posture",)},
)


def reason(keys) -> str:
    """The :data:`REASONS` of ``keys``, joined by ``; ``."""
    return "; ".join(REASONS[k] for k in keys)


def published_items(items=PUBLISHED_ITEMS, notebooks_dir="notebooks") -> pd.DataFrame:
    """The dissertation's figures and tables and where the compendium reproduces each.

    ``notebook`` is the chapter notebook that shows it (``—``: not reproduced),
    ``shown as`` the caption used there, ``data`` what it is drawn from and ``difference``
    the reasons it differs (:data:`REASONS`). ``notebooks_dir`` is only used to check the
    notebooks exist.
    """
    rows = []
    for it in items:
        nb = it["notebook"]
        if nb is not None and not Path(notebooks_dir, f"{nb}.ipynb").exists():
            raise InputError(f"{it['item']} is listed as shown in {nb}, which does not exist",
                             source=str(notebooks_dir))
        rows.append({"item": it["item"], "title": it["title"], "notebook": nb or "—",
                     "shown as": it["shown_as"] or "—", "data": it["data"] or "—",
                     "difference": reason(it["reasons"])})
    return pd.DataFrame(rows)
