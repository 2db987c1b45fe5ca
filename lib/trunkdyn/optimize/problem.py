"""The per-step problem of a setup: the Pyomo formulation translated to CasADi, or the same
translation from the machine's cache.

:func:`step_problem` builds the per-step Pyomo model (:func:`~.formulation.build_step_model`)
and translates it (:class:`~.step_nlp.CasadiNLP`): a couple of seconds per subject and
variant, every process. What it produces is a pure function of its inputs — the setup's
numbers, the bounds, the cost, the time step, the jerk weight — and of the package's model
and optimisation code, so it is kept in the machine's cache
(:func:`trunkdyn.runtime.cache.cached_pickle`) under a key of exactly those: the SHA-256 of
the pickled setup and arguments, the text of every module of :mod:`trunkdyn.model` and
:mod:`trunkdyn.optimize`, and the versions of CasADi, Pyomo and sympy. A later process
with the same inputs rebuilds the NLP from its serialised expression graph
(:meth:`~.step_nlp.CasadiNLP.from_parts`): the same graph, so the same derivatives,
compiled functions and iterates, without Pyomo (tested). Ipopt's options are not part of
the graph and not of the key.
"""

from __future__ import annotations

import hashlib
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import DEFAULTS, RELAXED_BOUNDS
from ..errors import InputError
from .formulation import (APPENDIX_B_BOUNDS, COST, STATE, STEP_S, Bounds, CostParameters,
                          Setup, build_step_model, reserve_weight)
from .step_nlp import CasadiNLP

__all__ = ["StepProblem", "step_problem", "problem_key_sources"]


@dataclass
class StepProblem:
    """A translated per-step model and the positions of its parts in the NLP vectors.

    ``model`` is the Pyomo model it was translated from, or None when the translation came
    from the machine's cache (:func:`step_problem`); ``cached`` says which."""

    setup: Setup
    model: object
    nlp: CasadiNLP
    bounds: Bounds
    cost: CostParameters
    dt: float
    pos: dict = field(default_factory=dict)
    build_s: float = 0.0
    jerk_weight: float = 0.0
    cached: bool = False
    #: W/(N·m)², the reserve torques' cost coefficient (0: no reserves;
    #: :func:`~.formulation.reserve_weight`)
    reserve_weight: float = 0.0


def problem_key_sources() -> list[Path]:
    """The modules whose text is part of the cache key: all of :mod:`trunkdyn.model` and
    :mod:`trunkdyn.optimize`."""
    root = Path(__file__).resolve().parents[1]
    return sorted([*(root / "model").glob("*.py"), *(root / "optimize").glob("*.py")])


def _positions(nlp: CasadiNLP, model, jerk_weight: float) -> dict:
    """Positions of the model's parts in the NLP's vectors (variables, parameters,
    constraints), by name."""
    pos = {"alpha": nlp.var_positions(model.alpha)}
    for name in STATE:
        pos[name] = nlp.var_positions(getattr(model, name))
        pos[f"prev_{name}"] = nlp.param_positions(getattr(model, f"prev_{name}"))
    for name in ("theta", "theta_dot", "theta_ddot"):
        pos[name] = nlp.param_positions(getattr(model, name))
    if hasattr(model, "base"):                    # a model on a moving pelvis
        pos["base"] = nlp.param_positions(model.base)
        pos["hand"] = nlp.param_positions(model.hand)
    if hasattr(model, "reserve"):                 # reserve torques at the discs
        pos["reserve"] = nlp.var_positions(model.reserve)
    pos["origin"] = nlp.var_positions(model.origin)
    pos["origin_dot"] = nlp.var_positions(model.origin_dot)
    pos["muscle_wrench"] = nlp.var_positions(model.muscle_wrench)
    pos["eom"] = nlp.constraint_positions(model.eom)
    pos["wrench_def"] = nlp.constraint_positions(model.wrench_def)
    links = [model.newmark_v, model.newmark_x]
    if jerk_weight > 0:
        links.append(model.jerk)
        pos["jerk_y"] = nlp.var_positions(model.jy_mm_s3)
        pos["jerk_z"] = nlp.var_positions(model.jz_mm_s3)
    # the constraints that link a step to its predecessor (freed at an unlinked first step)
    pos["newmark"] = np.concatenate([nlp.constraint_positions(c) for c in links])
    return pos


def _inputs_key(setup: Setup, bounds: Bounds, cost: CostParameters, dt: float,
                jerk_weight: float, moving_base: bool, reserves: bool,
                reserve_torque_N_m: float) -> str:
    """SHA-256 of everything the translated problem is a function of, besides the code."""
    h = hashlib.sha256(pickle.dumps(setup, protocol=4))
    h.update(pickle.dumps((bounds.model_dump(), cost.model_dump(), float(dt),
                           float(jerk_weight)), protocol=4))
    if moving_base:
        h.update(b"moving base")
    if reserves:
        h.update(f"reserves {float(reserve_torque_N_m)!r}".encode())
    return h.hexdigest()


def step_problem(setup: Setup, *, bounds: Bounds = APPENDIX_B_BOUNDS,
                 cost: CostParameters = COST, dt: float = STEP_S,
                 ipopt_tol: float = DEFAULTS.muscle_forces.ipopt_tol,
                 bound_set: str = DEFAULTS.muscle_forces.bound_set,
                 jerk_weight: float = DEFAULTS.muscle_forces.jerk_weight,
                 max_iter: int = DEFAULTS.muscle_forces.max_iter,
                 options: dict | None = None, cache: bool = True,
                 moving_base: bool = False,
                 reserves: bool = DEFAULTS.muscle_forces.reserves,
                 reserve_torque_N_m: float = DEFAULTS.muscle_forces.reserve_torque_N_m
                 ) -> StepProblem:
    """Build the Pyomo per-step model and translate it to CasADi/Ipopt once, or take the
    translation from the machine's cache (module docstring; ``cache=False`` always builds).

    ``bounds``, ``cost``, ``ipopt_tol``, ``bound_set``, ``jerk_weight`` and ``max_iter``
    are fields of :class:`trunkdyn.config.MuscleForces` (defaults: Appendix B's bounds, eq.
    5.18, Ipopt's 1e-8 and 3000 iterations, the translational jerk's weight); ``bound_set``
    ``relaxed`` uses
    :data:`trunkdyn.config.RELAXED_BOUNDS` in place of ``bounds``; ``options`` are further
    CasADi/Ipopt options. ``moving_base``: the pelvis moves as each step's parameters
    ``base`` say (:func:`~.formulation.build_step_model`); ``reserves``: a reserve torque at
    each disc, heavily weighted (:func:`~.formulation.reserve_weight`, optimal torque
    ``reserve_torque_N_m``; both fields of the section too).
    """
    from importlib.metadata import version

    from ..runtime.cache import cached_pickle

    if bound_set not in ("appendix_b", "relaxed"):
        raise InputError(f"bound_set must be appendix_b or relaxed, got {bound_set!r}")
    if bound_set == "relaxed":
        bounds = Bounds(**RELAXED_BOUNDS)
    t0 = time.perf_counter()
    nlp_options = {"ipopt.tol": ipopt_tol, "ipopt.max_iter": int(max_iter), **(options or {})}
    built: dict = {}

    def build():
        model = build_step_model(setup, bounds=bounds, cost=cost, dt=dt,
                                 jerk_weight=jerk_weight, moving_base=moving_base,
                                 reserves=reserves, reserve_torque_N_m=reserve_torque_N_m)
        nlp = CasadiNLP(model, options=nlp_options)
        built.update(model=model, nlp=nlp, pos=_positions(nlp, model, jerk_weight))
        return {"nlp": nlp.parts(), "pos": built["pos"]}

    if cache:
        versions = {lib: version(lib) for lib in ("casadi", "pyomo", "sympy")}
        versions["inputs"] = _inputs_key(setup, bounds, cost, dt, jerk_weight, moving_base,
                                         reserves, reserve_torque_N_m)
        parts = cached_pickle("step_problem", build, problem_key_sources(), versions)
    else:
        parts = build()
    if built:
        model, nlp, pos = built["model"], built["nlp"], built["pos"]
    else:
        model, pos = None, parts["pos"]
        nlp = CasadiNLP.from_parts(parts["nlp"], options=nlp_options)
    return StepProblem(setup=setup, model=model, nlp=nlp, bounds=bounds, cost=cost, dt=dt,
                       pos=pos, build_s=time.perf_counter() - t0, jerk_weight=float(jerk_weight),
                       cached=not built,
                       reserve_weight=(reserve_weight(setup, cost, reserve_torque_N_m)
                                       if reserves else 0.0))
