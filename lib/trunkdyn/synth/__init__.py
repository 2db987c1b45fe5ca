"""SYNTHETIC data with known ground truth (every output says it is synthetic).

- :mod:`trunkdyn.synth.cohort`: the stability study's cohort as sensor exports.
- :mod:`trunkdyn.synth.cycles`: flexion-extension cycles of the model subjects.
"""

from .cohort import simulate_trial, trial_rotations, true_lambda, write_cohort

__all__ = ["simulate_trial", "trial_rotations", "true_lambda", "write_cohort"]
