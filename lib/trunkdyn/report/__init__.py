"""The study map (Chapter 1) and the published-vs-reproduced comparisons (Chapter 7).

Everything here reads what the pipeline wrote — ``dvc.yaml`` (through DVC), the
``results/`` files of its stages and the tables transcribed under ``data/published/`` —
and returns :class:`pandas.DataFrame` tables or matplotlib figures for notebooks 01 and
07. No number of the study is typed in here.

==================  ==========================================================================
module              job
==================  ==========================================================================
``pipeline``        DVC's stages of ``dvc.yaml`` grouped by family, and the graph between them
``studymap``        the study map of Chapter 1: chapters, notebooks, SYNTHETIC, the drawing
``inputs``          default paths of the pipeline's outputs, readers naming the stage to rerun
``catalogue``       the reasons values differ; the dissertation's figures and tables
``compare``         Table 3.2, the Chapter 3 text, Appendix C, Tables 6.4-6.5 beside the results
``conclusions``     the dissertation's conclusions judged from the files
``plots``           the Chapter 7 figures
==================  ==========================================================================

Paths are parameters; their defaults are relative to the repository root (the working
directory of the notebooks and of ``dvc repro``). A missing pipeline output raises
:class:`~trunkdyn.errors.InputError` naming the file and the DVC stage that makes it.
Every table built from the SYNTHETIC cohort or from SYNTHETIC kinematics says so in a
column (``data``) or in its reason.
"""

from .catalogue import PUBLISHED_ITEMS, REASONS, published_items
from .compare import (chapter3_text_comparison, rest_length_comparison,
                      synthetic_anova_comparison, table_3_2_comparison, tables_6_comparison)
from .conclusions import (CONCLUSIONS, EOM_TOLERANCE, LARGE_FLEXION_FRACTION, ONSET_FRACTION,
                          SD_RANGE, conclusions)
from .inputs import OUTPUT_STAGES
from .pipeline import Stage, stage_graph
from .plots import plot_fatigue_means, plot_published_vs_reproduced
from .studymap import (CHAPTER_TITLES, STAGE_CHAPTERS, SYNTHETIC_STAGES, chapter_overview,
                       plot_study_map, study_map)

__all__ = ["CHAPTER_TITLES", "STAGE_CHAPTERS", "SYNTHETIC_STAGES", "REASONS", "PUBLISHED_ITEMS",
           "CONCLUSIONS", "OUTPUT_STAGES", "EOM_TOLERANCE", "ONSET_FRACTION",
           "LARGE_FLEXION_FRACTION", "SD_RANGE", "Stage", "stage_graph", "study_map",
           "chapter_overview", "plot_study_map", "table_3_2_comparison",
           "chapter3_text_comparison", "synthetic_anova_comparison", "rest_length_comparison",
           "tables_6_comparison", "published_items", "conclusions",
           "plot_published_vs_reproduced", "plot_fatigue_means"]
