"""SYNTHETIC data with known ground truth (every output says it is synthetic).

- :mod:`trunkdyn.synth.cohort`: the stability study's cohort as sensor exports.
"""

from .cohort import (FATIGUE, PELVIS, REPLICATES, TASK, SynthParams, conditions,
                     simulate_trial, subject_name, trial_name, trial_rotations, true_lambda,
                     write_cohort)

__all__ = ["SynthParams", "FATIGUE", "TASK", "PELVIS", "REPLICATES", "conditions",
           "simulate_trial", "trial_rotations", "true_lambda", "write_cohort",
           "subject_name", "trial_name"]
