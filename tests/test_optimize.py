"""The muscle-force problem: Pyomo formulation, its translation to CasADi, schemes, results."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from trunkdyn.errors import InputError, SolverError
from trunkdyn.model import actuation as act
from trunkdyn.model import anthropometry as an
from trunkdyn.model import eom
from trunkdyn.model import geometry as geo
from trunkdyn.model import motion
from trunkdyn.model.muscles import myotorso_muscles
from trunkdyn.model.statics import rest_lengths
from trunkdyn.optimize import cycle_nlp, step_nlp, symbolic, translate
from trunkdyn.optimize import formulation as fm
from trunkdyn.optimize import schemes as sc, starts
from trunkdyn.synth.cycles import synthetic_cycle

from .states import step_state


@pytest.fixture(scope="module")
def problem():
    s = an.subject(1)
    kin = motion.resample_cycle(synthetic_cycle(1))
    q0 = geo.standing_q(s.disc_height)
    q0[0::3] = kin.theta.values[-1]
    setup = fm.make_setup(s, myotorso_muscles(s), rest=rest_lengths(s, q_standing=q0))
    return sc.step_problem(setup), kin


def test_translation_solves_a_known_problem():
    """min (x−1)² + (y−2)² s.t. x + y = p, x ≥ 0: x = (p − 1)/2, y = (p + 1)/2 for p ≥ 1."""
    import pyomo.environ as pyo

    m = pyo.ConcreteModel()
    m.p = pyo.Param(mutable=True, initialize=4.0)
    m.x = pyo.Var(bounds=(0, None), initialize=0.3)
    m.y = pyo.Var(initialize=0.1)
    m.c = pyo.Constraint(expr=m.x + m.y == m.p)
    m.e = pyo.Expression(expr=pyo.sin(m.x) ** 2 + pyo.cos(m.x) ** 2)      # ≡ 1, shared node
    m.o = pyo.Objective(expr=(m.x - 1) ** 2 * m.e + (m.y - 2) ** 2 / pyo.sqrt(m.e))
    nlp = step_nlp.CasadiNLP(m)
    for p in (3.0, 7.0):
        m.p.set_value(p)
        res = nlp.solve()
        assert res.success
        assert m.x.value == pytest.approx((p - 1) / 2, abs=1e-7)
        assert m.y.value == pytest.approx((p + 1) / 2, abs=1e-7)
    m.p.set_value(-5.0)                      # x ≥ 0 binds: x = 0, y = −5
    assert nlp.solve().success and m.x.value == pytest.approx(0.0, abs=1e-7)


def test_translation_walks_deep_trees_and_translates_shared_expressions_once():
    """An expression tree nested deeper than Python's recursion limit translates (without
    changing the limit) and evaluates as NumPy does; a named Expression used many times is
    translated once, so the CasADi graph does not grow with its uses."""
    import sys

    import casadi as ca
    import pyomo.environ as pyo

    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=0.3)
    m.p = pyo.Param(mutable=True, initialize=1.5)
    depth = 25_000                  # deeper than a recursive walk under a 20 000-frame limit
    e = m.x
    for _ in range(depth):
        e = pyo.sin(e) * m.p
    x, p = ca.SX.sym("x"), ca.SX.sym("p")
    limit = sys.getrecursionlimit()
    (out,) = translate.pyomo_to_casadi([e], {id(m.x): 0}, {id(m.p): 0}, x, p)
    assert sys.getrecursionlimit() == limit
    ref = 0.3
    for _ in range(depth):
        ref = np.sin(ref) * 1.5
    assert float(ca.Function("f", [x, p], [out])(0.3, 1.5)) == pytest.approx(ref, rel=1e-12)

    m.e = pyo.Expression(expr=sum(pyo.cos(m.x * k) for k in range(1, 41)))

    def nodes(uses):
        exprs = [m.e * k for k in range(1, uses + 1)]
        outs = translate.pyomo_to_casadi(exprs, {id(m.x): 0}, {id(m.p): 0}, x, p)
        return ca.Function("g", [x, p], [ca.vertcat(*outs)]).n_nodes()

    assert nodes(50) - nodes(1) < 4 * 49            # a product and its constant per use


def test_eom_cse_has_only_operations_pyomo_converts_directly():
    """The common sub-expressions of M and b, converted by Pyomo's sympy2pyomo_expression,
    hold sums, products, squares, sin and cos only: Pyomo would turn a square root or a
    reciprocal into a float power (``x**0.5``, ``x**-1.0``), another CasADi graph."""
    import sympy as sp

    _, _, repl, reduced = symbolic.eom_cse()
    kinds, exponents = set(), set()
    for e in [e for _, e in repl] + list(reduced):
        for node in sp.preorder_traversal(e):
            if node.args:
                kinds.add(node.func)
            if node.is_Pow:
                exponents.add(node.exp)
    assert kinds <= {sp.Add, sp.Mul, sp.Pow, sp.sin, sp.cos}
    assert exponents == {2}


def test_translated_eom_equal_the_numpy_equations(problem):
    """Pyomo (sympy CSE + global-origin muscle terms) → CasADi equals E(q, q̇, q̈) − Σα f Q̂
    computed with NumPy from the library's own kinematics and eqs. 5.10–5.16; the
    muscle-wrench variables vanish their constraints at the bodies' net node forces and
    moments about their origins."""
    prob, kin = problem
    setup, nlp, pos = prob.setup, prob.nlp, prob.pos
    rng = np.random.default_rng(5)
    s = setup.subject
    model = eom.TrunkModel(s, setup.rest)
    for t in (0, 20, 41):
        th, thd, thdd = (kin[v].values[t] for v in ("theta", "theta_dot", "theta_ddot"))
        x = starts.initial_guess(prob, kin.isel(time=[t]))[0]
        x[pos["alpha"]] = rng.uniform(0, 1, len(pos["alpha"]))
        for name, scale in (("y_mm", 1.5), ("vy_mm_s", 5), ("ay_mm_s2", 50),
                            ("vz_mm_s", 2), ("az_mm_s2", 20)):
            x[pos[name]] = rng.normal(0, scale, 6)
        x[pos["z_mm"]] += rng.normal(0, 0.5, 6)
        q, qd, qdd = sc._states(prob, x[None, :], kin.isel(time=[t]))
        q, qd, qdd = q[0], qd[0], qdd[0]
        # consistent origins and origin velocities (the chain constraints)
        o, od = starts.chain_origins(q, qd, s.height)
        x[pos["origin"]], x[pos["origin_dot"]] = o.ravel(), od.ravel()
        p = starts.step_params(prob, th, thd, thdd)
        gen = np.zeros(18)
        wrench = np.zeros((6, 3))          # net muscle force and moment about O_b per body
        alpha = x[pos["alpha"]]
        for k, (bodies, local) in enumerate(zip(setup.muscles.point_body,
                                                setup.muscles.point_local)):
            pts = act.path_points(q, s.height, bodies, local)
            jac = act.path_jacobians(q, s.height, bodies, local)
            f = act.hill_tension(alpha[k], setup.f_max_N[k], act.path_length(pts),
                                 act.path_length_rate(pts, jac, qd), setup.rest_length_m[k])
            forces = act.node_forces(pts, f)
            gen += np.asarray(act.generalized_force(forces, jac))
            for b, pt, fn in zip(bodies, pts, forces):
                if b != geo.PELVIS:
                    arm = np.asarray(pt) - o[b]          # R(θ_b) r; R'(θ_b) r = S arm
                    wrench[b] += (fn[0], fn[1], fn[0] * arm[1] - fn[1] * arm[0])
        expected = model.residual(q, qd, qdd) - gen
        # the wrench variables at their defining values: the constraints vanish there
        x[pos["muscle_wrench"]] = wrench.ravel()
        _, g = nlp.evaluate(x, p)
        assert np.max(np.abs(g[pos["wrench_def"]])) < 1e-9 * np.max(np.abs(wrench))
        assert np.max(np.abs(g[pos["eom"]] - expected)) < 1e-7 * np.max(np.abs(expected))


def test_generalized_force_equals_virtual_work_of_the_tension():
    """eq. 5.16 with the node forces of eq. 5.11 equals −f ∂L/∂q (complex-step derivative)."""
    s = an.subject(3)
    mus = myotorso_muscles(s)
    rng = np.random.default_rng(2)
    q = geo.standing_q(s.disc_height) + rng.normal(0, [0.3, 1e-3, 1e-3] * 6)
    for k in range(0, len(mus), 13):
        b, loc = mus.point_body[k], mus.point_local[k]
        unit = np.asarray(act.unit_generalized_forces(q, s.height, b, loc))
        grad = np.zeros(18)
        for i in range(18):
            dq = np.zeros(18, complex)
            dq[i] = 1e-20j
            pts = act.path_points(q + dq, s.height, b, loc, np)
            length = sum(np.sqrt((c[0] - a[0]) ** 2 + (c[1] - a[1]) ** 2)
                         for a, c in zip(pts[:-1], pts[1:]))
            grad[i] = length.imag / 1e-20
        assert np.allclose(unit, -grad, atol=1e-12)


def test_simultaneous_scheme_restarts_from_its_own_primal_dual_solution(problem):
    """A reduced cycle solved again from its own solution and multipliers converges at
    once to the same optimum (measured: 3 iterations against 26 cold, and 13 from the
    solution without its multipliers), and the solution carries multipliers of its
    constraints and bounds per step."""
    prob, kin = problem
    part = kin.isel(time=slice(0, 8))
    cold = sc.solve_simultaneous(prob, part)
    assert cold.lam_g.shape == (8, len(prob.nlp.lbg))
    assert cold.lam_x.shape == cold.x.shape
    warm = sc.solve_simultaneous(prob, part, x0=cold.x,
                                 multipliers=(cold.lam_g, cold.lam_x))
    primal = sc.solve_simultaneous(prob, part, x0=cold.x, options=sc.WARM_OPTIONS)
    assert warm.iterations[0] <= 5 < primal.iterations[0] < cold.iterations[0]
    assert warm.objective == pytest.approx(cold.objective, rel=1e-9)


def test_simultaneous_scheme_satisfies_the_model(problem):
    """A reduced cycle (first 8 steps): converged, EOM residual (recomputed by NumPy)
    tiny, activations in [0, 1], Newmark's rule between steps, cost = eq. 5.18."""
    prob, kin = problem
    part = kin.isel(time=slice(0, 8))
    sol = sc.solve_simultaneous(prob, part)
    ds = sc.to_dataset(prob, sol, part, synthetic=True)
    assert ds.attrs["ipopt_status"] == "Solve_Succeeded"
    assert ds.attrs["max_eom_residual"] < 1e-6
    a = ds.activation.values
    assert a.min() > -1e-8 and a.max() < 1 + 1e-8
    dt = prob.dt
    for c in ("y", "z"):
        x, v, acc = ds[f"{c}_m"].values, ds[f"{c}_dot_m_s"].values, ds[f"{c}_ddot_m_s2"].values
        assert np.allclose(v[1:], v[:-1] + dt / 2 * (acc[:-1] + acc[1:]), atol=1e-9)
        assert np.allclose(x[1:], x[:-1] + dt * v[:-1] + dt ** 2 / 4 * (acc[:-1] + acc[1:]),
                           atol=1e-11)
    power = (ds.muscle_mass_kg * (37 * np.sin(ds.activation * np.pi / 2)
                                  + 55.5 * (1 - np.cos(ds.activation * np.pi / 2)))).sum()
    assert float(power) == pytest.approx(ds.attrs["objective_W"], rel=1e-6)
    # the solver's objective is the power, the jerk term and the reserves' cost (P_max
    # (τ/τ_opt)² per disc and step, recomputed here)
    tau = ds["reserve_torque_N_m"].values
    reserve = prob.reserve_weight * float((tau ** 2).sum())
    # eq. 5.18 at α = 1 of the heaviest fascicle, over the optimal torque of 0.1 N·m
    p_max = float(ds.muscle_mass_kg.max()) * (37 + 55.5)
    assert prob.reserve_weight == pytest.approx(p_max / 0.1 ** 2, rel=1e-12)
    assert reserve == pytest.approx(ds.attrs["reserve_cost_W"], rel=1e-12)
    assert (ds.attrs["objective_W"] + ds.attrs["jerk_penalty_W"]
            + reserve) == pytest.approx(sol.objective)
    assert ds.attrs["periodic"] == 0                     # a part of the cycle: open, from rest
    # the problem's bounds hold (the configured set, muscle_forces.bound_set)
    b = prob.bounds
    assert np.all(ds.z_m.values >= 1e-3 * np.array(b.z_mm_lower) - 1e-9)
    assert np.all(ds.z_dot_m_s.values <= 1e-3 * np.array(b.vz_mm_s_upper) + 1e-9)
    # the loads are in N and compression is positive (trunk weight at least)
    assert float(ds.s1_compression_N.min()) > 0.5 * prob.setup.subject.trunk_weight_N


def test_per_step_scheme_and_warm_start(problem):
    """Per-step (each step alone, Appendix B) on the first three steps: each step solved,
    linked by Newmark's rule, and no worse than the simultaneous optimum of the same steps
    (which also sees ahead)."""
    prob, kin = problem
    part = kin.isel(time=slice(0, 3))
    step = sc.solve_per_step(prob, part, look_ahead_steps=1)
    assert all(s == "Solve_Succeeded" for s in step.status)
    joint = sc.solve_simultaneous(prob, part)
    assert joint.objective <= step.objective + 1e-6
    ds = sc.to_dataset(prob, step, part, synthetic=True)
    assert ds.attrs["max_eom_residual"] < 1e-6


def _chain_point(prob, kin, n: int, seed: int):
    """Parameters, a perturbed start and random multipliers of an n-step chain."""
    th, thd, thdd = starts.kinematics_arrays(kin)
    P = np.array([starts.step_params(prob, th[t], thd[t], thdd[t]) for t in range(n)]).ravel()
    rng = np.random.default_rng(seed)
    x0 = starts.initial_guess(prob, kin.isel(time=slice(0, n)))
    X = (x0 * (1 + 0.05 * rng.standard_normal(x0.shape))).ravel()
    return P, X, rng.standard_normal(n * prob.nlp.function.size1_out(1))


def test_chain_derivatives_equal_automatic_ones(problem, monkeypatch):
    """CycleNLP assembles the chain's Jacobian and Hessian from per-step blocks; at a
    random point they equal CasADi's own derivatives of the chained graph, and the
    Jacobian has the automatic one's sparsity (a dense link block once padded it with
    structural zeros that MUMPS factorised). The step functions stay CasADi's here, which
    can be differentiated twice (compiled ones give the same blocks:
    test_compiled_chain_gives_the_same_derivatives)."""
    import casadi as ca

    from trunkdyn.optimize.compiled import ENV_COMPILE
    from trunkdyn.optimize.cycle_nlp import CycleNLP

    monkeypatch.setenv(ENV_COMPILE, "0")
    prob, kin = problem
    n = 3
    links = [(prob.pos[f"prev_{name}"], prob.pos[name]) for name in sc.STATE]
    cyc = CycleNLP(prob.nlp, links, n, options=dict(sc.CYCLE_OPTIONS))
    P, X, lam = _chain_point(prob, kin, n, seed=7)
    solver = cyc.solver
    jac = solver.get_function("nlp_jac_g")(X, P)[1]
    hess = solver.get_function("nlp_hess_l")(X, P, 0.7, lam)
    # the reference: differentiate the chained (x, p) → g, f graph as a whole
    xs, ps = ca.MX.sym("x", X.size), ca.MX.sym("p", P.size)
    f_sym = solver.get_function("nlp_f")(xs, ps)
    g_sym = solver.get_function("nlp_g")(xs, ps)
    ref_jac = ca.Function("j", [xs, ps], [ca.jacobian(g_sym, xs)])(X, P)
    lag = 0.7 * f_sym + ca.dot(ca.DM(lam), g_sym)
    ref_hess = ca.Function("h", [xs, ps], [ca.triu(ca.hessian(lag, xs)[0])])(X, P)
    assert np.allclose(np.asarray(jac), np.asarray(ref_jac), rtol=1e-9, atol=1e-9)
    assert np.allclose(np.asarray(hess), np.asarray(ref_hess), rtol=1e-9, atol=1e-7)
    # same structure as the automatic Jacobian: no structural zeros
    assert jac.sparsity() == ref_jac.sparsity()


def test_threaded_chain_solves_to_the_same_bits(problem):
    """Two threads evaluating the mapped step functions give the serial chain's solution
    bit for bit (each block is one thread's work with the same instructions), and the
    thread count comes from TRUNKDYN_THREADS, with a clear error for a bad value."""
    prob, kin = problem
    n = 4
    part = kin.isel(time=slice(0, n))
    th, thd, thdd = starts.kinematics_arrays(part)
    params = np.array([starts.step_params(prob, th[t], thd[t], thdd[t]) for t in range(n)])
    links = [(prob.pos[f"prev_{name}"], prob.pos[name]) for name in sc.STATE]
    x0 = starts.initial_guess(prob, part)
    out = []
    for threads in (1, 2):
        cyc = cycle_nlp.CycleNLP(prob.nlp, links, n, dict(sc.CYCLE_OPTIONS), threads=threads)
        assert cyc.threads == threads
        out.append(cyc.solve(x0, params, *sc._chain_bounds(prob, n, first=True)))
    assert out[0].success and out[0].iterations == out[1].iterations
    assert np.array_equal(out[0].x, out[1].x)
    assert out[0].objective == out[1].objective
    assert cycle_nlp.evaluation_threads({"TRUNKDYN_THREADS": "3"}) == 3
    assert cycle_nlp.evaluation_threads({}) >= 1
    for bad in ("0", "two", "-1"):
        with pytest.raises(InputError, match="TRUNKDYN_THREADS"):
            cycle_nlp.evaluation_threads({"TRUNKDYN_THREADS": bad})


def test_per_step_look_ahead(problem):
    """The look-ahead per-step scheme: with a window as long as the cycle it is the
    simultaneous problem (same optimum); with a shorter window every step is solved,
    Newmark's rule links the kept steps, and it costs at least the simultaneous optimum."""
    prob, kin = problem
    part = kin.isel(time=slice(0, 6))
    joint = sc.solve_simultaneous(prob, part)
    whole = sc.solve_per_step(prob, part, look_ahead_steps=6)
    assert whole.objective == pytest.approx(joint.objective, rel=1e-6)
    assert np.allclose(whole.x[:, prob.pos["alpha"]], joint.x[:, prob.pos["alpha"]],
                       atol=1e-4)
    short = sc.solve_per_step(prob, part, look_ahead_steps=3)
    assert len(short.status) == 6 and all(s == "Solve_Succeeded" for s in short.status)
    assert short.objective >= joint.objective - 1e-6
    ds = sc.to_dataset(prob, short, part, synthetic=True)
    assert ds.attrs["max_eom_residual"] < 1e-6
    v, a = ds["z_dot_m_s"].values, ds["z_ddot_m_s2"].values
    assert np.allclose(v[1:], v[:-1] + prob.dt / 2 * (a[:-1] + a[1:]), atol=1e-9)
    with pytest.raises(InputError, match="look-ahead must be at least 1"):
        sc.solve_per_step(prob, part, look_ahead_steps=0)


def test_slsqp_baseline_on_the_penalty(problem):
    """Appendix B's penalty formulation by SLSQP on one step: it reaches a small EOM
    residual (the scaled objective; unscaled it stops at residuals of newtons) and does not
    beat Ipopt's optimum of the same constrained problem."""
    from trunkdyn.optimize.baseline import solve_step_penalty

    prob, kin = problem
    part = kin.isel(time=slice(0, 2))
    ref = sc.solve_per_step(prob, part, look_ahead_steps=1)
    th, thd, thdd = (part[v].values for v in ("theta", "theta_dot", "theta_ddot"))
    p = starts.step_params(prob, th[1], thd[1], thdd[1], ref.x[0])
    r = solve_step_penalty(prob, p, starts.predicted_start(prob, ref.x[0], th[1], thd[1]))
    assert r.max_eom_residual < 1e-3
    ipopt_power = prob.nlp.evaluate(ref.x[1], p)[0]
    assert r.power_W >= ipopt_power * (1 - 1e-6)


def test_an_infeasible_step_is_an_error_naming_it():
    s = an.subject(1)
    weak = act.HillParameters(stress_Pa=1e3)          # 0.1 N/cm²: muscles cannot hold the trunk
    kin = motion.resample_cycle(synthetic_cycle(1)).isel(time=slice(20, 23))
    setup = fm.make_setup(s, myotorso_muscles(s), hill=weak)
    prob = sc.step_problem(setup, reserves=False)       # the muscles alone
    with pytest.raises(SolverError, match=r"step 1 \(t = 0\.700 s\).*Ipopt says"):
        sc.solve_per_step(prob, kin)


def test_bounds_are_checked():
    with pytest.raises(ValueError, match="for L4 the lower bound 30.0 is above the upper"):
        fm.Bounds(z_mm_lower=(5.0, 6.0, 7.0, 6.5, 30.0, 5.5))


def test_solved_cycle_pulls_and_its_moments_balance_the_lagrange_equations(tiny_muscle_results):
    """No tension is negative anywhere in a solved cycle (eq. 5.10 clamped), and the
    muscles' moment about L5–S1 at peak flexion (tension × moment arm, by virtual work)
    equals the one the Lagrange equations demand: Σ over the six θ rows of E(q, q̇, q̈)
    = −(muscle moment, extension positive), E without muscles (:class:`TrunkModel`)."""
    from trunkdyn.model.eom import TrunkModel
    from trunkdyn.optimize import assembly
    from trunkdyn.optimize.results import l5s1_balance

    r = tiny_muscle_results
    ds, config = r["ds"], r["config"]
    assert float(ds["tension_N"].min()) >= 0.0
    assert float(ds["activation"].min()) >= 0.0
    pm = l5s1_balance(ds)
    t = pm["step"]
    kin = assembly.cycle_kinematics(1, ds.sizes["time"])
    setup = assembly.setup_for(1, config.model, kin)
    q, qd, qdd = step_state(ds, kin, t)
    e = TrunkModel(setup.subject, setup.rest, setup.props, setup.gravity).residual(q, qd, qdd)
    muscles = sum(v for k, v in pm["moment_N_m"].items() if k != "discs")
    assert abs(muscles) > 5.0                                   # the muscles do carry load
    # with the reserve torque at L5–S1 (extension positive; those of the discs above act
    # on two bodies each, and cancel in the sum of the θ rows)
    reserve = float(ds["reserve_torque_N_m"].sel(disc="L5-S1").values[t])
    assert muscles + reserve == pytest.approx(-e[0::3].sum(), abs=1e-5)
    assert sum(pm["share"].values()) == pytest.approx(1.0)


def test_the_l5s1_balance_closes_with_the_disc_couple_at_every_step(tiny_muscle_results):
    """At every step the sources' moments about L5–S1 (muscles, the disc's spring and
    damper and the couple of its forces) sum to the moment of gravity and inertia of the
    bodies above it, computed by Newton–Euler from the chain's own accelerations
    (model.newton_euler.level_demand, independent of the Lagrange equations), to 5e-6
    N·m; without the couple the balance does not close."""
    from trunkdyn.model.newton_euler import level_demand
    from trunkdyn.optimize import assembly
    from trunkdyn.optimize.results import l5s1_balance

    r = tiny_muscle_results
    ds, config = r["ds"], r["config"]
    kin = assembly.cycle_kinematics(1, ds.sizes["time"])
    subject = assembly.setup_for(1, config.model, kin).subject
    worst_couple = 0.0
    for t in range(ds.sizes["time"]):
        bal = l5s1_balance(ds, t)
        demand = level_demand(subject, *step_state(ds, kin, t))
        # 5e-6 N·m: Ipopt lets an activation at its lower bound reach −1e-8, and the
        # reported tensions are those of activations clipped to [0, 1] (docs/decisions.md,
        # "Both loads at S1, and the disc's whole moment": 2.4e-6 N·m over subject 1's cycle)
        reserve = float(ds["reserve_torque_N_m"].sel(disc="L5-S1").values[t])
        assert sum(bal["moment_N_m"].values()) + reserve == pytest.approx(demand, abs=5e-6), t
        assert bal["demand_N_m"] + reserve == pytest.approx(demand, abs=5e-6)
        couple = bal["disc_parts_N_m"]["couple"]
        assert bal["moment_N_m"]["discs"] == pytest.approx(
            bal["disc_parts_N_m"]["spring_damper"] + couple, abs=1e-12)
        worst_couple = max(worst_couple, abs(couple))
    assert worst_couple > 1e-3          # the couple matters: the balance fails without it


def test_disc_couple_is_the_energy_s_derivative_in_the_disc_angle():
    """The couple of the disc's forces is ∂V/∂A at fixed translations minus the
    rotational spring's share (a central difference of the disc energy, eq. 5.6)."""
    from trunkdyn.model import discs as dk
    from trunkdyn.model import moments as mo

    props = dk.DISC_PROPERTIES
    rest = (0.4e-3, 10.2e-3, 0.05)
    rng = np.random.default_rng(5)
    for _ in range(5):
        a, y, z = rng.uniform(0.1, 0.4), rng.uniform(-2e-3, 2e-3), rng.uniform(6e-3, 11e-3)

        def energy(angle):
            return dk.disc_energy([dk.deformation(0.0, angle, y, z)], [rest], props)

        h = 1e-6
        dv = (energy(a + h) - energy(a - h)) / (2 * h)
        lx, ly, _ = dk.deformation(0.0, a, y, z)
        shear = props.k_shear_N_m * (lx - rest[0])
        compression = -props.k_axial_N_m * (ly - rest[1])
        couple = mo.disc_couple(shear, compression, lx, ly)
        assert couple + props.k_rot_N_m_rad * (a - rest[2]) == pytest.approx(dv, rel=1e-7)
        assert abs(couple) > 1e-4


@pytest.mark.skipif(shutil.which("tcc") is None, reason="tcc is not installed")
def test_compiled_chain_gives_the_same_derivatives(problem, monkeypatch, tmp_path):
    """The chain built on compiled step functions (optimize.compiled) evaluates the same
    objective, constraints, Jacobian and Hessian as the one on CasADi's own, bit for bit."""
    from trunkdyn.optimize.compiled import ENV_CACHE, ENV_COMPILE
    from trunkdyn.optimize.cycle_nlp import CycleNLP

    prob, kin = problem
    n = 3
    links = [(prob.pos[f"prev_{name}"], prob.pos[name]) for name in sc.STATE]
    chains = {}
    monkeypatch.setenv(ENV_CACHE, str(tmp_path))
    for flag in ("0", "1"):
        monkeypatch.setenv(ENV_COMPILE, flag)
        chains[flag] = CycleNLP(prob.nlp, links, n, options=dict(sc.CYCLE_OPTIONS)).solver
    assert list(tmp_path.glob("trunkdyn_*.so"))
    P, X, lam = _chain_point(prob, kin, n, seed=3)
    for name, args in (("nlp_jac_g", (X, P)), ("nlp_grad_f", (X, P)),
                       ("nlp_hess_l", (X, P, 0.7, lam))):
        a = chains["0"].get_function(name)(*args)
        b = chains["1"].get_function(name)(*args)
        for u, v in zip(a if isinstance(a, (list, tuple)) else [a],
                        b if isinstance(b, (list, tuple)) else [b]):
            np.testing.assert_array_equal(np.asarray(u), np.asarray(v))



@pytest.mark.skipif(shutil.which("tcc") is None, reason="tcc is not installed")
def test_compiled_step_solver_iterates_as_casadi_s_own(problem, monkeypatch, tmp_path):
    """A step's Ipopt solver on its compiled derivative functions takes the same iterations
    to the same bits as a plain CasADi solver of the same NLP (which derives them in its
    virtual machine), and a second NLP of the same graph loads the library, not rebuilds it."""
    import casadi as ca

    from trunkdyn.optimize.compiled import ENV_CACHE, ENV_COMPILE

    prob, kin = problem
    th, thd, thdd = starts.kinematics_arrays(kin)
    x_prev = starts.initial_guess(prob, kin)[0]
    t = 20
    p = starts.step_params(prob, th[t], thd[t], thdd[t], prev=x_prev)
    x0 = np.clip(starts.predicted_start(prob, x_prev, th[t], thd[t]), prob.nlp.lbx, prob.nlp.ubx)
    bounds = dict(lbx=prob.nlp.lbx, ubx=prob.nlp.ubx, lbg=prob.nlp.lbg, ubg=prob.nlp.ubg)
    plain = ca.nlpsol("plain", "ipopt", prob.nlp._nlp, prob.nlp.options)
    ref = plain(x0=x0, p=p, **bounds)
    ref_x, ref_iter = np.asarray(ref["x"]).ravel(), plain.stats()["iter_count"]
    assert plain.stats()["success"] and ref_iter > 3
    monkeypatch.setenv(ENV_CACHE, str(tmp_path))
    monkeypatch.setenv(ENV_COMPILE, "1")
    seen = []
    for _ in range(2):
        nlp = step_nlp.CasadiNLP.from_parts(prob.nlp.parts(), options=prob.nlp.options)
        fns = nlp.derivative_functions()
        assert sorted(fns) == ["grad_f", "hess_lag", "jac_g"]
        assert not any(f.is_a("SXFunction") for f in fns.values())      # the library's
        res = nlp.solve(x0, p=p)
        assert res.success and res.iterations == ref_iter
        np.testing.assert_array_equal(res.x, ref_x)
        libs = list(tmp_path.glob("trunkdyn_*.so"))
        assert len(libs) == 1
        seen.append((libs[0].stat().st_ino, libs[0].stat().st_mtime_ns))
    assert seen[0] == seen[1]                        # loaded the second time, not rebuilt


def test_compiled_derivatives_follow_the_options_that_shape_them(monkeypatch, tmp_path):
    """Under Ipopt's limited-memory approximation there is no Hessian to hand over, and the
    library of an exact-Hessian solver is not reused for it; the solver still solves."""
    import casadi as ca

    from trunkdyn.optimize.compiled import ENV_CACHE

    monkeypatch.setenv(ENV_CACHE, str(tmp_path))
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    nlp = {"x": x, "p": p, "f": (x[0] - 1) ** 2 + (x[1] - p) ** 4, "g": x[0] * x[1]}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    exact = step_nlp.compiled_derivatives(nlp, opts)
    lbfgs = {**opts, "ipopt.hessian_approximation": "limited-memory"}
    limited = step_nlp.compiled_derivatives(nlp, lbfgs)
    assert "hess_lag" in exact and "hess_lag" not in limited
    if shutil.which("tcc"):
        assert len(list(tmp_path.glob("trunkdyn_*.so"))) == 2
    solver = ca.nlpsol("s", "ipopt", nlp, {**lbfgs, **limited})
    sol = solver(x0=[0.5, 0.5], p=2.0, lbg=1.0, ubg=1.0)
    assert solver.stats()["success"]
    np.testing.assert_allclose(float(sol["x"][0] * sol["x"][1]), 1.0, atol=1e-7)

def _onset_problem(sid: int, force_length: str):
    """Subject ``sid``'s configured model with ``model.hill.force_length`` set, without
    reserves (whether the muscles alone can balance it), and the first 16 steps of its
    cycle (0-0.5 s: flexion onset)."""
    from trunkdyn.config import DEFAULTS
    from trunkdyn.optimize import assembly as mf

    model = DEFAULTS.model.updated({"hill": {"force_length": force_length}}, where="model")
    kin = mf.cycle_kinematics(sid)
    setup = mf.setup_for(sid, model, kin)
    return mf.problem_for(setup, kin, reserves=False), kin.isel(time=slice(0, 16))


def test_subject_5_solves_flexion_onset_with_the_active_force_length_floor():
    """Reduced variant of the test below: subject 5's first 10 steps (0-0.30 s), which
    with eq. 5.10's linear length term Ipopt does not solve (500 iterations, violation
    0.46; 9 steps solve), solve with the active force-length floor, with no negative
    tension."""
    prob, part = _onset_problem(5, "active_floor")
    part = part.isel(time=slice(0, 10))
    sol = sc.solve_simultaneous(prob, part)
    ev = sc.evaluate_solution(prob, sol, part)
    assert np.abs(ev["residual"]).max() < 1e-6
    assert ev["tension"].min() >= 0.0


@pytest.mark.slow
@pytest.mark.parametrize("sid", [3, 5])
def test_subjects_3_and_5_solve_flexion_onset_with_the_active_force_length_floor(sid):
    """Flexion onset (steps 1-16) of subjects 3 and 5, simultaneous scheme: with eq. 5.10's
    linear length term (a fascicle 10 % shorter than at rest has no force) Ipopt finds no
    solution, the L1 rotation equation short by 2-5 N·m at t = 0.23-0.53 s (elastic
    solve, notebook 6); with the active force-length floor (default) it solves, with no
    negative tension and the equations of motion closed."""
    prob, part = _onset_problem(sid, "active_floor")
    sol = sc.solve_simultaneous(prob, part)
    ev = sc.evaluate_solution(prob, sol, part)
    assert np.abs(ev["residual"]).max() < 1e-6
    assert ev["tension"].min() >= 0.0
    linear, part = _onset_problem(sid, "linear")
    with pytest.raises(SolverError, match=f"subject {sid}"):
        sc.solve_simultaneous(linear, part)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["simultaneous", "per-step"])
@pytest.mark.parametrize("sid", [3, 5])
def test_subjects_3_and_5_solve_the_whole_cycle(sid, scheme):
    """The whole cycle (60 steps) of subjects 3 and 5 by both schemes with the configured
    model: solved, no negative tension, the equations of motion closed, and the extensors
    carry most of the muscle moment about L5-S1 at peak flexion."""
    from trunkdyn.config import DEFAULTS
    from trunkdyn.stages.muscle_forces import muscle_forces

    config = DEFAULTS.updated({"muscle_forces": {"scheme": scheme}})
    ds, summ = muscle_forces(sid, config)
    assert summ["ipopt_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert summ["min_tension_N"] >= 0.0 and summ["max_eom_residual"] < 1e-6
    share = summ["moment_share_peak"]
    assert share["extensors"] > share["abdominals"] + share["other"]
