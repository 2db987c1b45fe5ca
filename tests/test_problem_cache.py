"""The machine's cache of a subject's setup and translated per-step problem
(optimize.assembly.setup_for, optimize.problem.step_problem, optimize.compiled_lazy):
what comes back from the cache is what a build gives, to the bit."""

from __future__ import annotations

import pickle
import shutil

import casadi as ca
import numpy as np
import pytest

from trunkdyn.config import DEFAULTS
from trunkdyn.errors import InputError
from trunkdyn.optimize import assembly, compiled as cp, schemes as sc, starts

HAVE_TCC = shutil.which("tcc") is not None


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUNKDYN_CACHE", str(tmp_path))
    return tmp_path


@pytest.fixture(scope="module")
def kin():
    return assembly.cycle_kinematics(1, DEFAULTS.muscle_forces.n_steps)


def test_a_cached_setup_is_the_computed_one(cache, kin):
    model = DEFAULTS.resolved().model
    first = assembly.setup_for(1, model, kin)
    assert len(list(cache.glob("setup_*.pickle"))) == 1
    again = assembly.setup_for(1, model, kin)
    plain = assembly.setup_for(1, model, kin, cache=False)
    assert pickle.dumps(again, 4) == pickle.dumps(first, 4) == pickle.dumps(plain, 4)
    # another model, another setup (and another file); a bad subject is still an input error
    stiffer = model.model_copy(update={"discs": model.discs.model_copy(
        update={"k_axial_N_m": 2 * model.discs.k_axial_N_m})})
    other = assembly.setup_for(1, stiffer, kin)
    assert not np.array_equal(other.rest, first.rest)
    assert len(list(cache.glob("setup_*.pickle"))) == 2
    with pytest.raises(InputError, match="unknown subject"):
        assembly.setup_for(9, model, kin)


def _same_problem(a, b):
    assert a.nlp.function.serialize() == b.nlp.function.serialize()
    assert sorted(a.pos) == sorted(b.pos)
    for name in a.pos:
        np.testing.assert_array_equal(a.pos[name], b.pos[name])
    for attr in ("lbx", "ubx", "lbg", "ubg"):
        np.testing.assert_array_equal(getattr(a.nlp, attr), getattr(b.nlp, attr))
    np.testing.assert_array_equal(a.nlp.var_values(), b.nlp.var_values())
    np.testing.assert_array_equal(a.nlp.param_values(), b.nlp.param_values())
    assert len(a.nlp.variables) == len(b.nlp.variables)
    assert len(a.nlp.params) == len(b.nlp.params)


def test_a_cached_problem_is_the_built_one_and_solves_to_the_same_bits(cache, kin):
    mf = DEFAULTS.resolved().muscle_forces
    setup = assembly.setup_for(1, DEFAULTS.resolved().model, kin)
    built = assembly.problem_for(setup, kin, mf)
    assert not built.cached and built.model is not None
    cached = assembly.problem_for(setup, kin, mf)
    assert cached.cached and cached.model is None
    _same_problem(built, cached)
    # the derivatives built on the rebuilt graph are the same graphs
    assert built.nlp.hessian_function().serialize() == cached.nlp.hessian_function().serialize()
    # and the first step solves to the same bits (Ipopt from the same start)
    th, thd, thdd = starts.kinematics_arrays(kin)
    first = dict(zip(("lbx", "ubx", "lbg", "ubg"), sc.first_step_bounds(built)))
    results = []
    for prob in (built, cached):
        x0 = starts.initial_guess(prob, kin.isel(time=[0]))[0]
        p = starts.step_params(prob, th[0], thd[0], thdd[0])
        res = prob.nlp.solve(x0, p=p, write_back=False, **first)
        assert res.success
        results.append(res)
    np.testing.assert_array_equal(results[0].x, results[1].x)
    assert results[0].iterations == results[1].iterations


def test_another_input_is_another_problem(cache, kin):
    config = DEFAULTS.resolved()
    mf = config.muscle_forces
    setup = assembly.setup_for(1, config.model, kin)
    assembly.problem_for(setup, kin, mf)
    weaker = assembly.strength_setup(setup, config.model.strength.model_copy(
        update={"factor": config.model.strength.fatigued_factor}))
    assert not np.array_equal(weaker.f_max_N, setup.f_max_N)
    other = assembly.problem_for(weaker, kin, mf)
    assert not other.cached
    again = assembly.problem_for(setup, kin, mf)
    assert again.cached and other.nlp.function.serialize() != again.nlp.function.serialize()
    cheaper = mf.model_copy(update={"jerk_weight": 0.5 * mf.jerk_weight})
    assert not assembly.problem_for(setup, kin, cheaper).cached
    # Ipopt's options are not part of the graph: the same problem, from the cache
    looser = mf.model_copy(update={"ipopt_tol": 1e-6})
    hit = assembly.problem_for(setup, kin, looser)
    assert hit.cached and hit.nlp.options["ipopt.tol"] == 1e-6


@pytest.mark.skipif(not HAVE_TCC, reason="tcc is not installed")
def test_a_cached_library_is_loaded_without_deriving_its_functions(tmp_path):
    env = {cp.ENV_CACHE: str(tmp_path)}
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    calls = []

    def build():
        calls.append(1)
        return {"f": ca.Function("f_step", [x, p], [ca.sin(x[0]) * p + x[1] ** 2])}

    key = cp.derived_key("a graph", "its links")
    first = cp.compiled_lazy(build, {"f": "f_step"}, key=key, environ=env)
    again = cp.compiled_lazy(build, {"f": "f_step"}, key=key, environ=env)
    assert len(calls) == 1                              # the second one derived nothing
    v = [np.array([0.3, -1.2]), np.array([2.0])]
    np.testing.assert_array_equal(np.asarray(first["f"].call(v)[0]),
                                  np.asarray(again["f"].call(v)[0]))
    assert cp.derived_key("a graph", "other links") != key
