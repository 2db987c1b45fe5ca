"""The model options beyond the dissertation (``model.head_arms``, ``model.passive_tissues``,
``model.sacral_slope_deg``): off they leave the model as it was; on, each equation against
an independent check. Also the literature anchors and the penalty experiment's set-up."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from trunkdyn.config import DEFAULTS
from trunkdyn.errors import InputError
from trunkdyn.model import actuation as act
from trunkdyn.model import anthropometry as an
from trunkdyn.model import eom
from trunkdyn.model import geometry as geo
from trunkdyn.model import passive as pa
from trunkdyn.model import statics as stt

from .conftest import ROOT
from .test_model import assert_lagrange_equals_newton_euler


def _random_state(rng, s):
    q = geo.standing_q(s.disc_height) + rng.normal(0, 1e-3, 18)
    q[0::3] = rng.uniform(0, 0.8, 6)
    return q, rng.normal(0, 0.5, 18), rng.normal(0, 2.0, 18)


# --- off: the dissertation's model ------------------------------------------------------

def test_options_are_off_by_default_and_leave_the_setup_unchanged():
    m = DEFAULTS.model
    assert (m.head_arms, m.passive_tissues, m.sacral_slope_deg) == (False, False, 0.0)
    from trunkdyn.optimize.assembly import cycle_kinematics, setup_for

    setup = setup_for(2, m, cycle_kinematics(2))
    s = an.subject(2)
    assert setup.subject.thorax_com_m is None and setup.ligaments is None
    assert not setup.passive_tissues and setup.sacral_slope_deg == 0.0
    assert np.array_equal(setup.subject.mass, s.mass)
    # the parameter vector is the concatenation it always was (bit for bit)
    rest = stt.rest_lengths(s)
    expected = np.concatenate([s.mass, s.height, s.inertia, [DEFAULTS.model.gravity_m_s2],
                               rest.ravel(), [150e3, 200e3, 50.0, 1500.0, 2000.0, 0.5]])
    assert np.array_equal(eom.parameter_vector(s, rest), expected)


def test_off_adds_no_variable_and_no_expression_to_the_step_model():
    """With passive tissues off the Pyomo step model has the components it had (no
    passive wrench), and the same constraint count as with the option's code absent."""
    from trunkdyn.optimize.formulation import build_step_model
    from trunkdyn.optimize.assembly import cycle_kinematics, setup_for

    kin = cycle_kinematics(2)
    model = build_step_model(setup_for(2, DEFAULTS.model, kin))
    assert not hasattr(model, "passive_wrench")
    on = build_step_model(setup_for(2, DEFAULTS.model.updated(
        {"passive_tissues": True}, where="model"), kin))
    assert hasattr(on, "passive_wrench")
    assert len(list(on.component_data_objects())) > len(list(model.component_data_objects()))


def test_zero_sacral_slope_is_the_disc_frame_bit_for_bit():
    rng = np.random.default_rng(3)
    th = rng.uniform(0, 0.5, 20)
    force = rng.normal(0, 300, (20, 2))
    c0, s0 = stt.s1_loads(th, force, 500.0)
    x_d = np.stack([np.cos(th / 2), -np.sin(th / 2)], -1)
    y_d = np.stack([np.sin(th / 2), np.cos(th / 2)], -1)
    total = force + np.array([0.0, -500.0])
    assert np.array_equal(c0, -(total * y_d).sum(-1))
    assert np.array_equal(s0, (total * x_d).sum(-1))


# --- head and arms ----------------------------------------------------------------------

def test_head_arms_masses_and_combined_body_against_moments_about_the_origin():
    s = an.subject(1)
    h = an.with_head_arms(s)
    t = an.DE_LEVA_1996
    m_head = t["head_mass_fraction"] * s.total_mass_kg
    m_arms = 2 * (t["upper_arm_mass_fraction"] + t["forearm_mass_fraction"]
                  + t["hand_mass_fraction"]) * s.total_mass_kg
    assert h.mass[0] == pytest.approx(s.mass[0] + m_head + m_arms, rel=1e-12)
    assert np.array_equal(h.mass[1:], s.mass[1:]) and np.array_equal(h.height, s.height)
    # independent: first and second moments about the thorax origin
    ell = t["head_length_m"] * s.torso_length_m / t["trunk_length_m"]
    z = np.array([s.height[0] / 2, s.height[0] + (1 - t["head_com_from_vertex"]) * ell,
                  s.height[0]])
    m = np.array([s.mass[0], m_head, m_arms])
    i_own = np.array([s.inertia[0], m_head * (t["head_radius_gyration_sagittal"] * ell) ** 2,
                      0.0])
    assert h.thorax_com_m == pytest.approx(m @ z / m.sum(), rel=1e-12)
    i_origin = float(np.sum(i_own + m * z ** 2))
    assert h.inertia[0] == pytest.approx(i_origin - m.sum() * h.thorax_com_m ** 2, rel=1e-10)
    # the head and arms move the thorax's centre of mass up
    assert h.thorax_com_m > s.height[0] / 2


def test_head_arms_lagrange_equals_newton_euler():
    """The equations of motion pass 2 x thorax CoM for h_0; Newton-Euler uses the real
    h_0 and the CoM directly, so the two agree only if h_0 enters through the CoM alone."""
    assert_lagrange_equals_newton_euler(
        [an.with_head_arms(an.subject(sid)) for sid in (1, 5)], np.random.default_rng(7), 4,
        random_state=_random_state)


def test_head_arms_standing_compression_is_the_larger_weight():
    s = an.with_head_arms(an.subject(3))
    loads = stt.standing_loads(s)
    assert loads["compression_N"] == pytest.approx(s.mass.sum() * DEFAULTS.model.gravity_m_s2)
    assert loads["disc_compression_N"] == pytest.approx(loads["compression_N"], rel=1e-9)


# --- passive tissues --------------------------------------------------------------------

def test_equivalent_ligament_has_the_pull_and_the_moment_of_the_five():
    ligs = pa.POSTERIOR_LIGAMENTS
    k_eq, d_eq = pa.equivalent_ligament(ligs)
    assert k_eq * d_eq == pytest.approx(sum(k * d for k, d in ligs.values()), rel=1e-12)
    assert k_eq * d_eq ** 2 == pytest.approx(sum(k * d * d for k, d in ligs.values()),
                                             rel=1e-12)


@pytest.mark.parametrize("level", [0, 3, 5])
def test_ligament_path_tension_and_moment_against_the_small_angle_closed_form(level):
    """Flex one level by phi beyond its slack angle: tension ≈ Σkd (phi − phi_slack) and
    the generalised force on the upper body's rotation ≈ −Σkd² (phi − phi_slack)."""
    s = an.subject(1)
    paths = pa.ligament_paths(s)
    phi_s = pa.LIGAMENT_SLACK_RAD[level]
    pull, rot = pa.ligament_stiffness()
    for extra in (0.01, 0.03):
        q = geo.standing_q(s.disc_height)
        q[0:3 * (level + 1):3] = phi_s + extra        # bodies above the level turn together
        b, p = paths.point_body[level], paths.point_local[level]
        f = pa.ligament_tension(act.path_length(act.path_points(q, s.height, b, p)),
                                paths.rest_length_m[level], paths.stiffness_N_m)
        assert f == pytest.approx(pull * extra, rel=0.06)
        gen = f * np.asarray(act.unit_generalized_forces(q, s.height, b, p))
        assert -gen[geo.theta_index(level)] == pytest.approx(rot * extra, rel=0.08)
    # slack below phi_slack (only the smooth clamp's residue)
    q = geo.standing_q(s.disc_height)
    q[0:3 * (level + 1):3] = 0.5 * phi_s
    b, p = paths.point_body[level], paths.point_local[level]
    f = pa.ligament_tension(act.path_length(act.path_points(q, s.height, b, p)),
                            paths.rest_length_m[level], paths.stiffness_N_m)
    assert 0 < f < 1.0


def test_thelen_passive_curve_published_points():
    """Thelen (2003): F_PE = 0 at the optimal length, = F_o at strain ε_0 = 0.6."""
    assert pa.passive_force_factor(0.6) == pytest.approx(1.0, rel=1e-3)
    assert pa.passive_force_factor(-0.2) < 1e-6
    assert pa.passive_force_factor(0.0) < 1e-4
    assert pa.passive_force_factor(0.3) == pytest.approx(
        (math.exp(2.0) - 1) / (math.exp(4.0) - 1), rel=1e-3)


def test_pyomo_and_numpy_equations_of_motion_agree_with_passive_tissues():
    """The CasADi/Pyomo residual of the equations of motion at a start point equals the
    NumPy recomputation (evaluate_solution), passive tissues on and flexed enough for the
    ligaments and passive muscle forces to be large."""
    from trunkdyn.optimize import schemes as sc, starts
    from trunkdyn.optimize.assembly import cycle_kinematics as kinematics, problem_for, setup_for

    m = DEFAULTS.model.updated({"passive_tissues": True}, where="model")
    kin = kinematics(1, 30)
    setup = setup_for(1, m, kin)
    problem = problem_for(setup, kin)
    t = int(np.argmax(kin["theta"].values[:, 0]))
    one = kin.isel(time=[t])
    x = starts.initial_guess(problem, one)
    th, thd, thdd = (np.asarray(kin[v].values[t], float)
                     for v in ("theta", "theta_dot", "theta_ddot"))
    _, g = problem.nlp.evaluate(x[0], starts.step_params(problem, th, thd, thdd))
    sol = sc.CycleSolution("test", x, ["-"], np.zeros(1), np.zeros(1), 0.0)
    ev = sc.evaluate_solution(problem, sol, one)
    assert ev["ligament_tension"][0].max() > 100.0
    assert ev["passive_tension"][0].max() > 10.0
    assert np.allclose(g[problem.pos["eom"]], ev["residual"][0], rtol=1e-7, atol=1e-6)


# --- sacral slope -----------------------------------------------------------------------

def test_sacral_slope_turns_the_loads_two_ways():
    rng = np.random.default_rng(5)
    th = rng.uniform(0, 0.4, 10)
    force = rng.normal(0, 300, (10, 2))
    slope = math.radians(41.0)
    c0, s0 = stt.s1_loads(th, force, 600.0)
    c1, s1 = stt.s1_loads(th, force, 600.0, sacral_slope_rad=slope)
    ct, st = stt.turn_s1_loads(c0, s0, slope)
    assert np.allclose(c1, ct, rtol=1e-12, atol=1e-9)
    assert np.allclose(s1, st, rtol=1e-12, atol=1e-9)
    # standing without muscles: the weight on a plate inclined by s
    c, s = stt.s1_loads(0.0, np.zeros(2), 600.0, sacral_slope_rad=slope)
    assert c == pytest.approx(600.0 * math.cos(slope)) and s == pytest.approx(
        600.0 * math.sin(slope))


def test_sacral_slope_range_is_checked():
    with pytest.raises(InputError, match="sacral_slope_deg"):
        DEFAULTS.model.updated({"sacral_slope_deg": 95.0}, where="model")


def test_passive_muscles_alone_has_no_ligaments():
    from trunkdyn.stages.model_options import option_config
    from trunkdyn.optimize.assembly import cycle_kinematics, setup_for

    kin = cycle_kinematics(2)
    setup = setup_for(2, option_config("passive_muscles").model, kin)
    assert setup.passive_tissues and setup.ligaments is None
    assert setup_for(2, option_config("passive_tissues").model, kin).ligaments is not None


def test_option_config_and_unknown_option():
    from trunkdyn.stages.model_options import OPTIONS, option_config

    assert option_config("baseline") is DEFAULTS
    assert option_config("passive_tissues").model.passive_tissues
    assert option_config("sacral_slope").model.sacral_slope_deg == OPTIONS[
        "sacral_slope"]["sacral_slope_deg"]
    with pytest.raises(InputError, match="unknown model option"):
        option_config("wings")


# --- literature anchors -----------------------------------------------------------------

def test_literature_rows_are_cited_and_listed_in_the_readme():
    from trunkdyn.report.literature import anchors, wilke_forces

    rows = anchors()
    readme = (ROOT / "data" / "literature" / "README.md").read_text()
    for key, r in rows.items():
        assert r["source"].strip(), key
        assert key.split("_")[0] in readme, key
    w = wilke_forces(rows)
    area = 1e-4 * rows["endplate_area"]["value"]
    assert w["flexed"] == pytest.approx(1e6 * rows["wilke_flexed"]["value"] * area
                                        / rows["nachemson_factor"]["value"])
    assert w["ratio"] == pytest.approx(w["flexed"] / w["standing"])


def test_penalty_config_uses_appendix_b_bounds_upright_rest_and_no_reserves():
    from trunkdyn.stages.penalty import penalty_config

    cfg = penalty_config(DEFAULTS, 12)
    assert cfg.muscle_forces.bound_set == "appendix_b" and cfg.muscle_forces.n_steps == 12
    assert cfg.model.rest_posture == "upright" and not cfg.muscle_forces.reserves
    assert DEFAULTS.muscle_forces.reserves


def _penalty_first_step():
    """Subject 2's first step under Appendix B's penalty configuration (4 steps): the
    problem, its free first-step bounds (lbx, ubx, lbg, ubg), parameters and start."""
    from trunkdyn.optimize import schemes as sc, starts
    from trunkdyn.optimize.assembly import cycle_kinematics as kinematics, problem_for, setup_for
    from trunkdyn.stages.penalty import penalty_config

    cfg = penalty_config(DEFAULTS, 4)
    kin = kinematics(2, 4)
    problem = problem_for(setup_for(2, cfg.model, kin), kin, cfg.muscle_forces)
    lbx, ubx, lbg, ubg = sc.first_step_bounds(problem, "free")
    th, thd, thdd = (np.asarray(kin[v].values[0], float)
                     for v in ("theta", "theta_dot", "theta_ddot"))
    p = starts.step_params(problem, th, thd, thdd)
    x0 = starts.initial_guess(problem, kin.isel(time=[0]))[0]
    return problem, sc.first_step_bounds(problem, "free"), p, x0


def test_penalty_step_is_no_worse_than_the_exact_step():
    """On the first step (free within Appendix B's bounds, no Newmark link), the exact
    solution is feasible for the penalty problem with zero penalty, so the penalty
    optimum's P = p + 10^6 Σ r² cannot exceed the exact optimum's power p by more than
    the solver's accuracy on this ill-conditioned objective (measured: 0.13 %; 1 %
    allowed), and its residual must then be small."""
    from trunkdyn.optimize.baseline import PENALTY
    from trunkdyn.stages.penalty import _penalty_solver

    problem, (lbx, ubx, lbg, ubg), p, x0 = _penalty_first_step()
    exact = problem.nlp.solve(x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, write_back=False)
    assert exact.success
    solver, keep = _penalty_solver(problem)
    sol = solver(x0=np.clip(x0, lbx, ubx), p=p, lbx=lbx, ubx=ubx, lbg=lbg[keep], ubg=ubg[keep])
    x = np.asarray(sol["x"]).ravel()
    f, g = problem.nlp.evaluate(x, p)
    r = np.asarray(g)[problem.pos["eom"]]
    assert float(sol["f"]) == pytest.approx(float(f) + PENALTY * float(r @ r), rel=1e-9)
    assert float(sol["f"]) <= exact.objective * 1.01
    assert np.max(np.abs(r)) < math.sqrt(0.01 * exact.objective / PENALTY)
    x_exact = exact.x
    f_e, g_e = problem.nlp.evaluate(x_exact, p)
    r_e = np.asarray(g_e)[problem.pos["eom"]]
    assert float(f_e) + PENALTY * float(r_e @ r_e) == pytest.approx(exact.objective, rel=1e-6)



@pytest.mark.skipif(shutil.which("tcc") is None, reason="tcc is not installed")
def test_penalty_solver_on_compiled_derivatives_iterates_as_casadi_s_own(monkeypatch, tmp_path):
    """Appendix B's penalty step on compiled derivative functions takes the same iterations
    to the same bits as a plain CasADi solver of the same NLP."""
    import casadi as ca

    from trunkdyn.optimize.compiled import ENV_CACHE, ENV_COMPILE
    from trunkdyn.stages.penalty import PENALTY_OPTIONS, _penalty_nlp, _penalty_solver

    problem, (lbx, ubx, lbg, ubg), p, x0 = _penalty_first_step()
    x0 = np.clip(x0, lbx, ubx)
    monkeypatch.setenv(ENV_CACHE, str(tmp_path))
    monkeypatch.setenv(ENV_COMPILE, "1")
    solver, keep = _penalty_solver(problem)
    assert list(tmp_path.glob("trunkdyn_*.so"))
    # the same NLP and options without the compiled functions: CasADi derives its own
    plain = ca.nlpsol("plain", "ipopt", _penalty_nlp(problem)[0], PENALTY_OPTIONS)
    out = {}
    for name, s in (("plain", plain), ("compiled", solver)):
        sol = s(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg[keep], ubg=ubg[keep])
        out[name] = (np.asarray(sol["x"]).ravel(), s.stats()["iter_count"])
    assert out["plain"][1] == out["compiled"][1] > 3
    np.testing.assert_array_equal(out["plain"][0], out["compiled"][0])

def test_passive_balance_gravity_is_minus_the_potentials_derivative():
    """The balance's gravity demand about each level equals −dV_g/dφ, the change of the
    gravitational potential when the bodies above the level turn together (finite
    difference; a second method beside the lever arms of passive_balance)."""
    from trunkdyn.optimize.assembly import passive_balance
    from trunkdyn.optimize.assembly import cycle_kinematics as kinematics, setup_for

    bal = passive_balance(4)
    kin = kinematics(4)
    s = setup_for(4, DEFAULTS.model, kin).subject
    q0 = geo.standing_q(s.disc_height)
    q0[0::3] = kin["theta"].values[bal["step"]]

    def v_g(q):
        com = geo.centres_of_mass(q, s.height, s.com)
        return sum(m * DEFAULTS.model.gravity_m_s2 * c[1] for m, c in zip(s.mass, com))

    eps = 1e-6
    for j, disc in enumerate(an.DISCS):
        up, down = q0.copy(), q0.copy()
        up[0:3 * (j + 1):3] += eps
        down[0:3 * (j + 1):3] -= eps
        assert bal["gravity"][disc] == pytest.approx(-(v_g(up) - v_g(down)) / (2 * eps),
                                                     rel=1e-6)


def test_defended_range_in_body_weights_is_wilkes_pressure_over_his_volunteers_weight():
    """1.1 MPa × 15 cm² / 1.5 = 1100 N and × 20 cm² = 1467 N over 70 kg × 9.81 m/s²: 1.60
    and 2.14 body weights; the musculoskeletal model's 1.748 BW at 20° lies inside, so
    the lower end is Wilke's. Changing the volunteer's mass moves both ends."""
    from trunkdyn.report.literature import anchors, defended_range_bw

    low, high = defended_range_bw()
    assert low == pytest.approx(1100.0 / (70 * 9.81), rel=1e-9)
    assert high == pytest.approx(1.1e6 * 20e-4 / 1.5 / (70 * 9.81), rel=1e-9)
    rows = anchors()
    rows["wilke_mass"] = {**rows["wilke_mass"], "value": 80.0}
    low80, high80 = defended_range_bw(rows)
    assert high80 == pytest.approx(high * 70 / 80) and low80 < low
