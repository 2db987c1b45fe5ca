"""Probes of eq. 5.18's shape for the benchmarks (not the model's cost).

:func:`tangent_cost` builds problems whose cost has eq. 5.18's sine term replaced by its
tangent at α = 0, m [37 (π/2) α + 55.5 (1 − cos(απ/2))]: convex in every activation, with
eq. 5.18's marginal cost at α = 0, so it removes the concave half and nothing else. The
machine's problem cache is bypassed while it is active (its key does not see the probe).
"""

from __future__ import annotations

import contextlib
import functools

import numpy as np


def _tangent_metabolic_power(alpha, mass_kg, cost=None, ops=np):
    from trunkdyn.optimize import formulation

    cost = formulation.COST if cost is None else cost
    return sum(float(m) * (cost.sin_coefficient_W_kg * (np.pi / 2) * a
                           + cost.cos_coefficient_W_kg * (1 - ops.cos(a * np.pi / 2)))
               for a, m in zip(alpha, mass_kg))


@contextlib.contextmanager
def tangent_cost():
    """While active, problems built by ``optimize.assembly.problem_for`` have the tangent
    probe's cost (module docstring) and are not read from or written to the cache."""
    from trunkdyn.optimize import formulation, schemes

    saved_power, saved_step = formulation.metabolic_power, schemes.step_problem

    @functools.wraps(saved_step)        # the signature, which ``Section.feed`` reads
    def uncached(*args, **kwargs):
        kwargs["cache"] = False
        return saved_step(*args, **kwargs)

    formulation.metabolic_power, schemes.step_problem = _tangent_metabolic_power, uncached
    try:
        yield
    finally:
        formulation.metabolic_power, schemes.step_problem = saved_power, saved_step
