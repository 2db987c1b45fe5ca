"""The trunk model on a moving pelvis (model.eom's base terms): against the Newton–Euler
equations taken in the lab, against finite differences of the lab positions, the limits
of a fixed base and of a base accelerating upwards (apparent gravity)."""

from __future__ import annotations

import numpy as np
import pytest

from trunkdyn.model import anthropometry as an
from trunkdyn.model import discs as dk
from trunkdyn.model import eom
from trunkdyn.model import geometry as geo
from trunkdyn.model import newton_euler as ne
from trunkdyn.model.statics import rest_lengths

G = 9.81


@pytest.fixture(scope="module")
def model():
    s = an.subject(3)
    rest = np.asarray(rest_lengths(s, dk.DISC_PROPERTIES, G))
    return eom.TrunkModel(s, rest, gravity=G)


def _state(seed):
    rng = np.random.default_rng(seed)
    s = an.subject(3)
    q = geo.standing_q(s.disc_height)
    q[0::3] = rng.uniform(-0.3, 1.2, 6)
    q[1::3] += rng.normal(0, 2e-3, 6)
    q[2::3] += rng.normal(0, 1e-3, 6)
    qd = rng.normal(0, 1.5, 18) * np.tile([1.0, 0.02, 0.01], 6)
    qdd = rng.normal(0, 5.0, 18) * np.tile([1.0, 0.02, 0.01], 6)
    base = np.array([rng.uniform(-0.3, 1.2), rng.normal(0, 2), rng.normal(0, 8),
                     rng.normal(0, 3), rng.normal(0, 3)])
    return q, qd, qdd, base


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lagrange_on_a_moving_pelvis_equals_newton_euler_in_the_lab(model, seed):
    q, qd, qdd, base = _state(seed)
    lagrange = model.residual(q, qd, qdd, base)
    newton = ne.newton_euler_residual(model.subject, model.rest, q, qd, qdd, gravity=G,
                                      base=base)
    assert np.abs(lagrange - newton).max() < 1e-9 * np.abs(lagrange).max()
    # the base's motion matters: without its terms the two disagree by newtons
    assert np.abs(model.residual(q, qd, qdd) - newton).max() > 1.0


def test_a_fixed_base_adds_nothing(model):
    q, qd, qdd, _ = _state(4)
    np.testing.assert_array_equal(model.base_terms(q, qd, eom.FIXED_BASE), np.zeros(18))
    np.testing.assert_array_equal(model.residual(q, qd, qdd, eom.FIXED_BASE),
                                  model.residual(q, qd, qdd))


def test_a_base_accelerating_upwards_is_stronger_gravity(model):
    """Einstein's lift: the pelvis accelerating upwards at a, not turning, is gravity g + a."""
    q, qd, qdd, _ = _state(5)
    heavier = eom.TrunkModel(model.subject, model.rest, gravity=G + 2.5)
    np.testing.assert_allclose(model.residual(q, qd, qdd, [0, 0, 0, 0, 2.5]),
                               heavier.residual(q, qd, qdd), rtol=1e-12, atol=1e-9)


def test_the_base_terms_are_the_lab_accelerations_by_finite_differences(model):
    """Along a smooth motion of pelvis and spine, the lab positions P + R(φ)G_b are
    differentiated numerically; Σ_b m_b [Rᵀ(r̈_b − g) − (G̈_b − g)]·∂G_b/∂q_i + I_b φ̈ δ_iθb
    must be the base terms."""
    s = model.subject
    q0, _, _, _ = _state(6)
    a = np.random.default_rng(7).normal(0, 1, (18,)) * np.tile([0.5, 2e-3, 1e-3], 6)

    def motion(t):
        q = q0 + a * np.sin(2.0 * t)
        base = (0.8 * np.sin(1.5 * t), 0.1 * t ** 2, 0.05 * np.cos(3 * t))  # φ, P_y, P_z
        return q, base

    def lab(t):
        q, (phi, py, pz) = motion(t)
        com = geo.centres_of_mass(q, s.height, s.com)
        return np.array([np.array(geo.rotate(phi, c)) + (py, pz) for c in com]), \
            np.array(com)

    t, h = 0.4, 1e-3
    r = [lab(t + k * h) for k in (-2, -1, 0, 1, 2)]
    stencil = np.array([-1, 16, -30, 16, -1]) / (12 * h * h)
    r_dd = sum(w * x[0] for w, x in zip(stencil, r))
    g_dd = sum(w * x[1] for w, x in zip(stencil, r))
    d1 = np.array([1, -8, 0, 8, -1]) / (12 * h)
    qs = [motion(t + k * h)[0] for k in (-2, -1, 0, 1, 2)]
    q, qd = qs[2], sum(w * x for w, x in zip(d1, qs))
    phis = [motion(t + k * h)[1][0] for k in (-2, -1, 0, 1, 2)]
    phi, w_, wd = phis[2], sum(c * x for c, x in zip(d1, phis)), \
        sum(c * x for c, x in zip(stencil, phis))
    ay, az = 0.2, -0.05 * 9 * np.cos(3 * t)                    # P̈ of the motion above
    expected = np.zeros(18)
    for b in range(6):
        apparent = np.array(geo.rotate(-phi, r_dd[b] + (0.0, G))) - (g_dd[b] + (0.0, G))
        jac = geo.point_jacobian(q, s.height, b, (0.0, s.com[b]))
        expected += s.mass[b] * np.array([apparent @ np.array(j) for j in jac])
        expected[geo.theta_index(b)] += s.inertia[b] * wd
    got = model.base_terms(q, qd, [phi, w_, wd, ay, az])
    np.testing.assert_allclose(got, expected, atol=1e-6 * np.abs(expected).max())
    assert np.abs(expected).max() > 1.0


def _open_cycle(a_up: float, n_steps: int = 12):
    """Subject 1's SYNTHETIC angles as an open movement: (kinematics on a fixed pelvis,
    kinematics on a pelvis accelerating upwards at ``a_up`` m/s², not turning)."""
    from trunkdyn.io.drive import drive_dataset
    from trunkdyn.model import motion
    from trunkdyn.synth.cycles import synthetic_cycle

    ds = synthetic_cycle(1)
    ds.attrs["periodic"] = 0
    t = ds["time"].values - ds["time"].values[0]
    drive = drive_dataset(ds["time"].values, pelvis_rad=0 * t, pelvis_y_m=0 * t,
                          pelvis_z_m=1.0 + 0.5 * a_up * t ** 2,
                          trunk_rad=ds["trunk_angle"].values,
                          lumbar_rad=ds["lumbar_angle"].values, synthetic=1)
    return motion.resample_cycle(ds, n_steps, periodic=False), motion.resample_drive(drive,
                                                                                    n_steps)


def test_a_cycle_on_a_pelvis_accelerating_upwards_solves_as_under_stronger_gravity():
    """The whole optimisation on a moving pelvis (the base terms in the Pyomo model, its
    parameters through CasADi, the results' Newton–Euler check with the base) against the
    fixed pelvis under gravity g + a: the same optimum, translations and disc loads."""
    import dataclasses

    from trunkdyn.config import DEFAULTS
    from trunkdyn.optimize import assembly, schemes as sc

    a = 3.0
    fixed_kin, moving_kin = _open_cycle(a)
    np.testing.assert_allclose(moving_kin["base"].values[:, 4], a, rtol=1e-9)
    np.testing.assert_array_equal(moving_kin["theta"].values, fixed_kin["theta"].values)
    mf = DEFAULTS.muscle_forces
    setup = assembly.setup_for(1, DEFAULTS.model, fixed_kin)
    heavier = dataclasses.replace(setup, gravity=setup.gravity + a)
    moving = assembly.problem_for(setup, moving_kin, mf)
    fixed = assembly.problem_for(heavier, fixed_kin, mf)
    assert "base" in moving.pos and "base" not in fixed.pos
    sol_m = sc.solve_simultaneous(moving, moving_kin)
    sol_f = sc.solve_simultaneous(fixed, fixed_kin)
    assert sol_m.objective == pytest.approx(sol_f.objective, rel=1e-6)
    ds_m = sc.to_dataset(moving, sol_m, moving_kin, synthetic=True)
    ds_f = sc.to_dataset(fixed, sol_f, fixed_kin, synthetic=True)
    assert ds_m.attrs["max_eom_residual"] < 1e-6 and ds_m.attrs["moving_pelvis"] == 1
    np.testing.assert_allclose(ds_m["s1_disc_compression_N"], ds_f["s1_disc_compression_N"],
                               rtol=1e-4, atol=0.05)
    # and the acceleration matters: on a pelvis at rest the same posture costs less
    plain = sc.solve_simultaneous(assembly.problem_for(setup, fixed_kin, mf), fixed_kin)
    assert plain.objective < 0.95 * sol_m.objective


def test_a_moving_pelvis_needs_its_motion_and_a_fixed_one_refuses_it():
    from trunkdyn.config import DEFAULTS
    from trunkdyn.errors import ComputeError
    from trunkdyn.optimize import assembly, starts

    fixed_kin, moving_kin = _open_cycle(1.0, 4)
    setup = assembly.setup_for(1, DEFAULTS.model, fixed_kin)
    moving = assembly.problem_for(setup, moving_kin, DEFAULTS.muscle_forces)
    th, thd, thdd = starts.kinematics_arrays(fixed_kin)
    with pytest.raises(ComputeError, match="needs the pelvis's motion"):
        starts.step_params(moving, th[0], thd[0], thdd[0])
    fixed = assembly.problem_for(setup, fixed_kin, DEFAULTS.muscle_forces)
    with pytest.raises(ComputeError, match="for a problem on a fixed pelvis"):
        starts.step_params(fixed, th[0], thd[0], thdd[0], base=eom.FIXED_BASE)


def test_the_level_demand_on_a_pelvis_at_rest_is_the_fixed_ones(model):
    q, qd, qdd, base = _state(8)
    fixed = ne.level_demand(model.subject, q, qd, qdd, gravity=G)
    assert ne.level_demand(model.subject, q, qd, qdd, gravity=G,
                           base=eom.FIXED_BASE) == pytest.approx(fixed, rel=1e-12)
    assert abs(ne.level_demand(model.subject, q, qd, qdd, gravity=G, base=base) - fixed) > 1.0
