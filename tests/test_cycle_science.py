"""A solved cycle's science beyond the dissertation's checks: the loads with and without
inertia, the anatomical profile, the smoothness of the translations and a closed cycle,
the extensors' recruitment and the moment arms at a solved cycle's translations."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trunkdyn.config import DEFAULTS

from .conftest import run_cli
from .states import step_state


def _kin_and_subject(r):
    from trunkdyn.optimize import assembly

    kin = assembly.cycle_kinematics(1, r["ds"].sizes["time"])
    return kin, assembly.setup_for(1, r["config"].model, kin).subject


def test_the_disc_force_is_the_static_sum_minus_the_superstructure_s_inertia(tiny_muscle_results):
    """S1 compression and shear are reported twice: the L5–S1 disc's force (inertia
    included) and Chapter 6's static sum (muscles across S1 plus the trunk's weight).
    Newton's second law for the six bodies above S1 ties them: disc − static = −Σ m a_G,
    resolved in the disc frame, at every step (the accelerations of the chain's own
    recursion, model.newton_euler)."""
    from trunkdyn.model import geometry as geo
    from trunkdyn.model.newton_euler import body_accelerations
    from trunkdyn.model.statics import s1_frame

    r = tiny_muscle_results
    ds = r["ds"]
    kin, subject = _kin_and_subject(r)
    gap = []
    for t in range(ds.sizes["time"]):
        q, qd, qdd = step_state(ds, kin, t)
        ma = (subject.mass[:, None] * body_accelerations(q, qd, qdd, subject.height,
                                                         subject.com)["com_acc"]).sum(0)
        x_d, y_d = s1_frame(q[geo.theta_index(5)])
        d_comp = ds.s1_disc_compression_N.values[t] - ds.s1_compression_N.values[t]
        d_shear = ds.s1_disc_shear_N.values[t] - ds.s1_shear_N.values[t]
        assert d_comp == pytest.approx(float(ma @ y_d), abs=1e-5)
        assert d_shear == pytest.approx(-float(ma @ x_d), abs=1e-5)
        gap.append(abs(d_comp))
    assert max(gap) > 0.1                           # inertia is not negligible
    from trunkdyn.optimize.results import summary

    s = summary(ds)
    assert s["max_compression_N"] == pytest.approx(float(ds.s1_disc_compression_N.max()))
    assert s["max_compression_static_N"] == pytest.approx(float(ds.s1_compression_N.max()))


def test_the_anatomical_profile_sets_its_cited_fields_only():
    model = DEFAULTS.model
    assert model.resolved() is model
    anat = model.updated({"profile": "anatomical"}, where="model").resolved()
    a = model.anatomical
    assert (anat.sacral_slope_deg, anat.head_arms, anat.passive_tissues) == (
        a.sacral_slope_deg, a.head_arms, a.passive_tissues) == (41.0, True, True)
    assert (anat.discs.k_axial_N_m, anat.discs.k_shear_N_m) == (a.k_axial_N_m, a.k_shear_N_m)
    assert anat.discs.k_rot_N_m_rad == model.discs.k_rot_N_m_rad
    assert anat.rest_posture == model.rest_posture and anat.hill == model.hill
    from trunkdyn.optimize import assembly

    kin = assembly.cycle_kinematics(1, 8)
    setup = assembly.setup_for(1, anat.updated({"profile": "dissertation"}, where="model"), kin)
    assert setup.sacral_slope_deg == 41.0 and setup.passive_tissues
    assert setup.props.k_axial_N_m == a.k_axial_N_m
    assert setup.subject.thorax_com_m is not None                       # head and arms


def test_the_anatomical_profile_brings_its_jerk_weight():
    assert DEFAULTS.resolved() is DEFAULTS
    user = DEFAULTS.updated({"muscle_forces": {"jerk_weight": 0.05}})
    assert user.resolved().muscle_forces.jerk_weight == 0.05      # dissertation: the user's
    anat = user.updated({"model": {"profile": "anatomical"}}).resolved()
    assert anat.muscle_forces.jerk_weight == DEFAULTS.model.anatomical.jerk_weight != 0.05
    assert anat.model.head_arms and anat.model.sacral_slope_deg == 41.0
    assert anat.resolved() == anat                                 # resolving twice: the same
    assert anat.muscle_forces.model_copy(update={"jerk_weight": 0.05}) == \
        user.muscle_forces                                         # nothing else moves


@pytest.fixture(scope="module")
def closed_cycle():
    """Subject 1's SYNTHETIC cycle in 20 steps by the simultaneous scheme: closed (periodic
    kinematics), with the default translational jerk weight and, beside it, without."""
    from trunkdyn.optimize import assembly, schemes as sc

    out = {}
    for w in (DEFAULTS.muscle_forces.jerk_weight, 0.0):
        cfg = DEFAULTS.updated({"muscle_forces": {"n_steps": 20, "jerk_weight": w}})
        kin = assembly.cycle_kinematics(1, 20)
        problem = assembly.problem_for(assembly.setup_for(1, cfg.model, kin), kin,
                                       cfg.muscle_forces)
        sol = sc.solve_simultaneous(problem, kin)
        out[w] = (problem, sol, sc.to_dataset(problem, sol, kin, synthetic=True), kin)
    return out


def test_a_closed_cycle_ends_in_the_state_it_starts_in(closed_cycle):
    """The simultaneous scheme links the first step of a periodic cycle to its last by the
    same average-acceleration rule as every other pair of steps, rates included."""
    problem, sol, ds, kin = closed_cycle[DEFAULTS.muscle_forces.jerk_weight]
    assert ds.attrs["periodic"] == 1 and kin.attrs["periodic"] == 1
    dt = problem.dt
    for c in ("y", "z"):
        x, v, a = (ds[f"{c}{s}"].values for s in ("_m", "_dot_m_s", "_ddot_m_s2"))
        v_pred = v[-1] + dt / 2 * (a[-1] + a[0])
        x_pred = x[-1] + dt * v[-1] + dt ** 2 / 4 * (a[-1] + a[0])
        np.testing.assert_allclose(v[0], v_pred, atol=1e-9)
        np.testing.assert_allclose(x[0], x_pred, atol=1e-11)
    assert np.abs(ds.y_dot_m_s.values[0]).max() > 1e-6      # not forced to rest


def test_the_jerk_term_smooths_the_translations_and_is_reported_apart(closed_cycle):
    """With the jerk term the accelerations stop alternating from step to step (fewer
    sign reversals of their change) and stay inside their bounds; the reported objective
    is the metabolic power alone (eq. 5.18 of the activations), the term beside it."""
    from trunkdyn.optimize.formulation import metabolic_power
    from trunkdyn.optimize.results import translation_smoothness

    smooth = translation_smoothness(closed_cycle[DEFAULTS.muscle_forces.jerk_weight][2])
    rough = translation_smoothness(closed_cycle[0.0][2])
    for key in ("y", "z"):
        assert smooth[f"reversal_share_{key}"] < rough[f"reversal_share_{key}"]
    problem, sol, ds, _ = closed_cycle[DEFAULTS.muscle_forces.jerk_weight]
    alpha = sol.x[:, problem.pos["alpha"]]
    power = sum(metabolic_power(a, problem.setup.mass_kg, problem.cost) for a in alpha)
    assert ds.attrs["objective_W"] == pytest.approx(power, rel=1e-9)
    assert ds.attrs["jerk_penalty_W"] > 0
    # the solver's objective is the power, the jerk term and the reserves' cost
    assert (ds.attrs["objective_W"] + ds.attrs["jerk_penalty_W"]
            + ds.attrs.get("reserve_cost_W", 0.0)) == pytest.approx(sol.objective)
    lim = problem.nlp.ubx[problem.pos["ay_mm_s2"]].min(), problem.nlp.ubx[problem.pos["az_mm_s2"]].min()
    assert smooth["max_acceleration_y_mm_s2"] < lim[0] and smooth["max_acceleration_z_mm_s2"] < lim[1]
    assert closed_cycle[0.0][2].attrs["jerk_penalty_W"] == 0.0
    seam = {w: abs(r["demand_first_N_m"] - r["demand_at_end_N_m"])
            for w, r in (("smooth", smooth), ("rough", rough))}
    assert seam["smooth"] < 1.0 < seam["rough"], seam   # the demand jumps where it alternates


def test_extensor_recruitment_prices_the_fascicles(tiny_muscle_results):
    """The extensor groups' shares sum to one; the price of a fascicle is its metabolic
    slope at zero activation over its isometric moment, m a π/2 / (f_max r)."""
    from trunkdyn.model.moments import EXTENSORS
    from trunkdyn.optimize.results import extensor_recruitment

    ds = tiny_muscle_results["ds"]
    cost = DEFAULTS.muscle_forces.cost.sin_coefficient_W_kg
    rec = extensor_recruitment(ds, DEFAULTS.model.hill.stress_Pa, cost)
    g = rec["groups"]
    assert set(g) <= set(EXTENSORS) and "MF" in g
    for key in ("max_force_share", "pcsa_share"):
        assert sum(v[key] for v in g.values()) == pytest.approx(1.0)
    assert sum(v["moment_share"] for v in g.values()) == pytest.approx(1.0)
    name, price = next(iter(rec["price_W_per_N_m"].items()))
    k = list(ds.muscle.values).index(name)
    arm = float(ds.moment_arm_m.sel(disc="L5-S1").values[rec["step"], k])
    assert price == pytest.approx(float(ds.muscle_mass_kg.values[k]) * cost * np.pi / 2
                                  / (float(ds.f_max_N.values[k]) * arm))


def test_moment_arms_of_a_solved_cycle(tiny_muscle_results, tmp_path):
    """``trunkdyn moment-arms --solved``: the moment arms at the solved cycle's
    translations (they differ from the standing ones) and its balance about L5–S1; a file of
    another subject is an input error naming it."""
    r = tiny_muscle_results
    args = ("moment-arms", "--subject", 1, "--params", r["params_path"], "--json")
    standing = json.loads(run_cli(*args).stdout)
    res = run_cli(*args, "--solved", r["nc"])
    assert res.returncode == 0, res.stderr
    solved = json.loads(res.stdout)
    assert solved["translations"].startswith("solved")
    a, b = (x["peak_flexion"]["MF"]["mean_m"]["L5-S1"] for x in (standing, solved))
    assert a != b and abs(a - b) < 0.02
    assert solved["l5s1_balance"]["share"]["extensors"] > 0
    bad = run_cli("moment-arms", "--subject", 2, "--solved", r["nc"])
    assert bad.returncode == 2 and "not subject 2" in bad.stderr and str(r["nc"]) in bad.stderr


@pytest.mark.slow
@pytest.mark.parametrize("profile", ["dissertation", "anatomical"])
def test_every_subject_s_cycle_is_smooth_closes_and_balances(profile):
    """Every model subject's 60-step cycle, in both profiles: the change of each
    translational acceleration reverses its sign at no more than 30 % of the steps, no
    acceleration bound is active at the optimum, the demand about L5–S1 at step 0 and at
    the cycle's end (the same state; extrapolated from the last three steps) agree within
    1 N·m, and the balance about L5–S1 closes against the Newton–Euler demand at every
    step. In the dissertation's profile the first and the last step (adjacent phases)
    agree within 1 N·m as well; the anatomical profile's heavier trunk changes its demand
    by up to 1.6 N·m from step to step there (docs/decisions.md, 'The anatomical
    profile')."""
    from trunkdyn.model.newton_euler import level_demand
    from trunkdyn.optimize import assembly, schemes as sc
    from trunkdyn.optimize.results import l5s1_balance, translation_smoothness

    cfg = DEFAULTS.updated({"model": {"profile": profile}}).resolved()
    for k in cfg.model.subjects:
        kin = assembly.cycle_kinematics(k, cfg.muscle_forces.n_steps)
        setup = assembly.setup_for(k, cfg.model, kin)
        problem = assembly.problem_for(setup, kin, cfg.muscle_forces)
        sol = sc.solve_simultaneous(problem, kin)
        ds = sc.to_dataset(problem, sol, kin, synthetic=True)
        sm = translation_smoothness(ds)
        assert sm["reversal_share_y"] <= 0.30 and sm["reversal_share_z"] <= 0.30, (k, sm)
        assert abs(sm["demand_first_N_m"] - sm["demand_at_end_N_m"]) <= 1.0, (k, sm)
        if profile == "dissertation":
            assert abs(sm["demand_first_N_m"] - sm["demand_last_N_m"]) <= 1.0, (k, sm)
        for name in ("ay_mm_s2", "az_mm_s2"):
            a = sol.x[:, problem.pos[name]]
            lo, hi = problem.nlp.lbx[problem.pos[name]], problem.nlp.ubx[problem.pos[name]]
            assert np.all(a > lo + 1e-3) and np.all(a < hi - 1e-3), (k, name)
        for t in range(ds.sizes["time"]):
            q, qd, qdd = step_state(ds, kin, t)
            total = sum(l5s1_balance(ds, t)["moment_N_m"].values())
            assert total == pytest.approx(level_demand(setup.subject, q, qd, qdd), abs=1e-5)


def test_bounds_in_force_counts_the_steps_on_a_bound(tiny_muscle_results):
    """The Dataset carries the solve's bounds (the relaxed set, in SI); a translation moved
    onto its bound is counted at that step and body, one inside it is not."""
    from trunkdyn.config import RELAXED_BOUNDS
    from trunkdyn.optimize.results import bounds_in_force, summary

    ds = tiny_muscle_results["ds"].copy(deep=True)
    lo = ds.translation_bounds_m.sel(coordinate="y", side="lower").values
    np.testing.assert_allclose(lo, 1e-3 * np.array(RELAXED_BOUNDS["y_mm_lower"]))
    np.testing.assert_allclose(ds.acceleration_bounds_m_s2.sel(coordinate="z", side="upper"),
                               1e-3 * np.array(RELAXED_BOUNDS["az_mm_s2_upper"]))
    before = bounds_in_force(ds)
    assert summary(ds)["bounds_in_force"] == before
    y = ds.y_m.values.copy()
    hi = ds.translation_bounds_m.sel(coordinate="y", side="upper").values
    free = ~((y[:, -1] <= lo[-1] + 1e-9) | (y[:, -1] >= hi[-1] - 1e-9))
    count = before.get("y", {}).get("L5", 0) + int(free[2]) - int(not free[3])
    y[2, -1] = lo[-1]                                       # L5 at its lower bound, step 2
    y[3, -1] = lo[-1] + 1e-6                                # 1 µm inside: free
    ds["y_m"] = (("time", "body"), y)
    assert bounds_in_force(ds)["y"]["L5"] == count
