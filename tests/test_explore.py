"""trunkdyn.report.explore: the callbacks of the notebooks' widgets."""

from __future__ import annotations

import numpy as np
import pytest

from trunkdyn.report import explore
from trunkdyn import stability as st
from trunkdyn.errors import InputError


@pytest.fixture(scope="module")
def trial_nc(synth_trial, tmp_path_factory):
    """The pipeline's per-trial result of the shared SYNTHETIC trial."""
    from trunkdyn.io import write_netcdf
    from trunkdyn.trial import analyze_trial

    res = analyze_trial(synth_trial)
    path = tmp_path_factory.mktemp("trial") / "S01" / "after_asymmetric_free_r1.nc"
    write_netcdf(res, path)
    return path


def test_default_divergence_view_is_the_pipelines_lambda(trial_nc):
    tr = explore.trial_series(trial_nc)
    assert "SYNTHETIC" in tr["label"]
    t, curve, lam, line = explore.divergence_view(
        tr["x"], dim=tr["dim"], delay_samples=tr["delay"], fit_s=tr["fit"],
        theiler_samples=tr["theiler"], dt_s=tr["dt"], horizon_s=tr["horizon"])
    assert lam == tr["lambda_max"]                               # the stored λmax, exactly
    ref = st.max_lyapunov(tr["x"], theiler_samples=tr["theiler"])
    assert lam == ref.lambda_max
    np.testing.assert_array_equal(curve, ref.divergence)
    np.testing.assert_array_equal(t, ref.time)
    # the fitted line is the least-squares line of the curve over the window
    sel = (t >= line[0][0] - 1e-12) & (t <= line[0][1] + 1e-12)
    slope, icpt = np.polyfit(t[sel], curve[sel], 1)
    assert line[1][0] == pytest.approx(icpt + slope * line[0][0], abs=1e-10)
    assert line[1][1] == pytest.approx(icpt + slope * line[0][1], abs=1e-10)


def test_divergence_view_follows_the_sliders(trial_nc):
    tr = explore.trial_series(trial_nc)
    base = explore.divergence_view(tr["x"], theiler_samples=tr["theiler"])
    other = explore.divergence_view(tr["x"], dim=4, delay_samples=20, fit_s=(0.0, 1.0),
                                    theiler_samples=100)
    assert other.lambda_max == st.max_lyapunov(tr["x"], dim=4, delay_samples=20, fit_s=(0.0, 1.0),
                                               theiler_samples=100).lambda_max
    assert other.lambda_max != base.lambda_max
    with pytest.raises(InputError, match="fit window"):
        explore.divergence_view(tr["x"], fit_s=(0.0, 5.0))
    with pytest.raises(InputError, match="no such file"):
        explore.trial_series(trial_nc.parent / "absent.nc")


def test_resolve_step_with_defaults_is_the_stored_step(tiny_muscle_results):
    """Without a stored cycle the per-step scheme solves the cycle: step 3 is the step
    stored by `trunkdyn muscle-forces --scheme per-step`."""
    r = tiny_muscle_results
    ds = r["ds"]
    step = 3
    view = explore.resolve_step(1, step, r["config"])
    assert view.solved and view.status == "Solve_Succeeded"
    ref = ds.isel(time=step)
    for g, a in view.group_activation.items():
        assert a == pytest.approx(float(ref["group_activation"].sel(group=g)), abs=1e-9), g
    assert view.s1_compression_N == pytest.approx(float(ref["s1_compression_N"]), rel=1e-9)
    assert view.s1_shear_N == pytest.approx(float(ref["s1_shear_N"]), rel=1e-9)
    assert view.time_s == pytest.approx(float(ref["time"]))
    assert view.max_eom_residual < 1e-6


@pytest.fixture(scope="module")
def step_3(tiny_muscle_results):
    """Step 3 (t = 1 s, full flexion) of subject 1's tiny cycle re-solved alone from the
    stored step 2, with the parameters it was solved with."""
    r = tiny_muscle_results
    return explore.resolve_step(1, 3, r["config"], stored=r["nc"])


def test_resolve_step_alone_from_the_stored_state(tiny_muscle_results, step_3):
    """Step 3 solved alone from the stored step 2: the stored step 3 is a feasible point
    of that NLP, so the optimum's power (eq. 5.18) is at most the stored step's."""
    from trunkdyn.optimize.formulation import COST, metabolic_power

    r = tiny_muscle_results
    ds = r["ds"]
    view = step_3
    assert view.solved and view.max_eom_residual < 1e-6
    stored_power = metabolic_power(ds["activation"].values[3], ds["muscle_mass_kg"].values,
                                   COST)
    assert explore.stored_step(ds, 3, COST).power_W == stored_power
    assert 0 < view.power_W <= stored_power * (1 + 1e-6)
    # step 0 alone, as the cycle's first step (translations at rest)
    first = explore.resolve_step(1, 0, r["config"], stored=ds)
    assert first.solved and first.max_eom_residual < 1e-6
    assert first.power_W <= metabolic_power(ds["activation"].values[0],
                                            ds["muscle_mass_kg"].values, COST) * (1 + 1e-6)


def _largest_change(view, reference) -> float:
    """Largest change of a group's activation between two StepViews."""
    return max(abs(view.group_activation[g] - a) for g, a in reference.group_activation.items())


@pytest.mark.parametrize("name", ["sin_coefficient_W_kg", "cos_coefficient_W_kg"])
def test_a_dearer_activation_raises_the_optimal_power_at_most_in_proportion(
        tiny_muscle_results, step_3, name):
    """One coefficient of eq. 5.18 raised by λ = 1.5: V < V_λ ≤ λV for the optimal power.

    The coefficients enter the objective only; the equations of motion, Newmark's rule
    and the bounds, hence the feasible set, stay the same. On 0 ≤ α ≤ 1 both terms of
    P(α) = Σ m [a sin(απ/2) + b (1 − cos(απ/2))] are ≥ 0 and > 0 where α > 0, so
    P_λ(α) > P(α) for any α ≠ 0 (and the equations of motion need some activation):
    V_λ = P_λ(α_λ) > P(α_λ) ≥ V. And P_λ(α) ≤ λ P(α), one of the two non-negative terms
    scaled by λ, so the old optimum α* bounds the new one: V_λ ≤ P_λ(α*) ≤ λV. Both hold
    for the global optimum; Ipopt, started from the same point, finds the local one, for
    which they hold while it stays on the same branch (as for this moderate change).
    The power is reported with the new coefficients, so the bounds would also hold if the
    solver kept α*; that it does not is seen in the activations, which move: the new
    objective's gradient at α* differs by (λ − 1) times one term's, which the constraints
    do not balance but in a degenerate case.
    """
    r = tiny_muscle_results
    coefficient = getattr(r["config"].muscle_forces.cost, name)
    dear = explore.resolve_step(1, 3, r["config"], stored=r["nc"], **{name: 1.5 * coefficient})
    assert dear.solved and dear.max_eom_residual < 1e-6
    assert dear.parameters[name] == 1.5 * coefficient
    assert step_3.power_W * (1 + 1e-6) < dear.power_W <= 1.5 * step_3.power_W * (1 + 1e-6)
    assert _largest_change(dear, step_3) > 1e-4


def test_scaling_both_cost_coefficients_scales_the_power_and_keeps_the_optimum(
        tiny_muscle_results, step_3):
    """Both coefficients of eq. 5.18 doubled, and the translational jerk term's weight with
    them: the objective P + J becomes 2(P + J) for every point, the constraints stay, and
    the minimisers of 2(P + J) are those of P + J (the same KKT points, the multipliers
    doubled). So the same activations and loads, and twice the power."""
    r = tiny_muscle_results
    cost = r["config"].muscle_forces.cost
    doubled = r["config"].updated({"muscle_forces": {
        "jerk_weight": 2 * r["config"].muscle_forces.jerk_weight}})
    both = explore.resolve_step(1, 3, doubled, stored=r["nc"],
                                sin_coefficient_W_kg=2 * cost.sin_coefficient_W_kg,
                                cos_coefficient_W_kg=2 * cost.cos_coefficient_W_kg)
    assert both.solved and both.max_eom_residual < 1e-6
    assert both.power_W == pytest.approx(2 * step_3.power_W, rel=1e-5)
    for g, a in step_3.group_activation.items():
        assert both.group_activation[g] == pytest.approx(a, abs=1e-5), g
    assert both.s1_compression_N == pytest.approx(step_3.s1_compression_N, rel=1e-5)


def test_stronger_muscles_lower_the_optimal_power(tiny_muscle_results, step_3):
    """Every muscle 25 % stronger (model.hill.stress_Pa × 1.25, passed to resolve_step in
    its config): the optimal power falls.

    f_o = σ·PCSA scales with σ, while the factor g of eq. 5.10 (lengths and rates) and the
    muscle masses m = ρ·PCSA·L_o do not (no passive muscle force here, which would scale
    with f_o too). So the old optimum's activations divided by 1.25, with the same
    translations, give the same tensions: a feasible point of the new problem whose power
    is lower, each term of eq. 5.18 rising with α on [0, 1]. Hence V_strong < V (for the
    global optimum; for Ipopt's local one while it stays on the same branch)."""
    r = tiny_muscle_results
    config = r["config"]
    assert not config.model.passive_tissues
    stress = config.model.hill.stress_Pa
    strong = explore.resolve_step(
        1, 3, config.updated({"model": {"hill": {"stress_Pa": 1.25 * stress}}}), stored=r["nc"])
    assert strong.solved and strong.max_eom_residual < 1e-6
    assert strong.power_W < step_3.power_W * (1 - 1e-3)


def _disc_loads_at(config, kin, q, q_rest):
    """Spring loads of the six discs (no rates) at postures ``q`` and ``q_rest``, with the
    rest lengths resolve_step's set-up derives for ``config``'s stiffnesses."""
    from trunkdyn.model.statics import disc_loads
    from trunkdyn.optimize.assembly import setup_for

    setup = setup_for(1, config.model, kin)
    zero = np.zeros_like(q)
    return (disc_loads(q, zero, setup.rest, setup.props),
            disc_loads(q_rest, zero, setup.rest, setup.props))


def test_stiffer_discs_resist_a_given_deformation_more(tiny_muscle_results, step_3):
    """Disc stiffnesses × 1.2: the re-solved step satisfies the stiffer model's equations
    of motion (its optimum moves: with the old activations and translations the stiffer
    discs' extra loads would be unbalanced), and at a given deformation the discs resist
    it more, in proportion.

    The rest lengths come from equilibrium in the rest posture q_0 (the cycle's start for
    every subject by model.rest_posture): the six discs carry the weight above them there, loads
    that statics fixes whatever the stiffness. A spring's load at posture q is then its
    load at q_0 plus k (l(q) − l(q_0)) (eq. 5.6), so at the flexed posture of step 3 a
    stiffer disc departs further from its rest-posture load, by exactly 1.2 times, in the
    direction opposing the deformation: the extra moment has the sign of the rotation
    from q_0 (flexion, at every level), the extra compression that of the shortening."""
    from trunkdyn.model import discs as dk
    from trunkdyn.model import geometry as geo
    from trunkdyn.model.anthropometry import subject
    from trunkdyn.optimize import assembly
    from trunkdyn.optimize.assembly import cycle_kinematics as kinematics

    r = tiny_muscle_results
    config, ds = r["config"], r["ds"]
    m = config.model.discs
    stiff = {k: 1.2 * getattr(m, k) for k in ("k_axial_N_m", "k_shear_N_m", "k_rot_N_m_rad")}
    view = explore.resolve_step(1, 3, config, stored=r["nc"], **stiff)
    assert view.solved and view.max_eom_residual < 1e-6
    assert {k: view.parameters[k] for k in stiff} == stiff
    assert _largest_change(view, step_3) > 1e-4
    assert assembly.rest_posture(1, config.model) == "cycle_start"
    kin = kinematics(1, config.muscle_forces.n_steps)
    q_rest = geo.standing_q(subject(1).disc_height)
    q_rest[0::3] = kin["theta"].values[-1]
    q = np.zeros(geo.N_DOF)                      # step 3's posture: (θ, y, z) per body
    q[0::3], q[1::3], q[2::3] = (ds[v].values[3] for v in ("theta_rad", "y_m", "z_m"))
    at_q, at_rest = _disc_loads_at(config, kin, q, q_rest)
    at_q_stiff, at_rest_stiff = _disc_loads_at(config.updated({"model": {"discs": stiff}}),
                                               kin, q, q_rest)
    np.testing.assert_allclose(at_rest_stiff, at_rest, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(at_q_stiff - at_rest, 1.2 * (at_q - at_rest), rtol=1e-9)
    change = np.array(dk.deformations(q)) - np.array(dk.deformations(q_rest))
    k = np.array([m.k_shear_N_m, -m.k_axial_N_m, m.k_rot_N_m_rad])   # compression > 0
    np.testing.assert_allclose(at_q_stiff - at_q, 0.2 * k * change, rtol=1e-9, atol=1e-9)
    assert (change[:, 2] > 0).all() and (at_q_stiff[:, 2] > at_q[:, 2]).all()


def test_resolve_step_checks_its_input(tiny_muscle_results):
    r = tiny_muscle_results
    with pytest.raises(InputError, match="unknown parameter"):
        explore.resolve_step(1, 1, r["config"], stored=r["nc"], k_axil_N_m=1.0)
    with pytest.raises(InputError, match="step must be"):
        explore.resolve_step(1, 8, r["config"], stored=r["nc"])
    with pytest.raises(InputError, match="k_axial_N_m"):
        explore.resolve_step(1, 1, r["config"], stored=r["nc"], k_axial_N_m=-1.0)
    with pytest.raises(InputError, match="8 steps"):
        explore.resolve_step(1, 1, stored=r["nc"])              # default params: 60 steps


def test_divergence_controls_call_back_with_their_values(trial_nc):
    """Notebook 03's controls start at the pipeline's settings and, when a control
    changes, call the callback with every control's value (widgets work without a
    frontend, so this runs as in JupyterLab)."""
    tr = explore.trial_series(trial_nc)
    calls = []
    controls, box = explore.divergence_controls([trial_nc], trial_nc, tr,
                                                lambda **kw: calls.append(kw))
    assert {k: controls[k].value for k in ("dim", "delay_samples", "theiler_samples")} == \
        {"dim": tr["dim"], "delay_samples": tr["delay"], "theiler_samples": tr["theiler"]}
    assert calls and calls[-1]["path"] == trial_nc          # drawn once on display
    controls["dim"].value = tr["dim"] + 1
    assert calls[-1]["dim"] == tr["dim"] + 1 and calls[-1]["delay_samples"] == tr["delay"]
    assert tuple(calls[-1]["fit_s"]) == pytest.approx(tuple(tr["fit"]))
    assert box.children[:5] == tuple(controls.values())


def test_step_controls_start_at_the_parameters(tiny_muscle_results):
    """Notebook 06's controls start at params.yaml's values, move stiffnesses within ×4,
    call back with the overrides by name, and refuse a step outside the cycle."""
    config = tiny_muscle_results["config"]
    calls = []
    controls, _ = explore.step_controls(8, 3, config, lambda **kw: calls.append(kw))
    k = config.model.discs.k_axial_N_m
    assert controls["k_axial_N_m"].value == pytest.approx(k)
    assert 10 ** controls["k_axial_N_m"].max == pytest.approx(4 * k)
    controls["stiffness_gain"].value = 3.0
    assert calls[-1]["stiffness_gain"] == 3.0 and calls[-1]["step"] == 3
    assert set(calls[-1]) == {"step", *explore.STEP_OVERRIDES}
    with pytest.raises(InputError, match="outside the cycle"):
        explore.step_controls(8, 8, config, lambda **kw: None)


# ------------------------------------------------------------------ the whole cycle


@pytest.fixture(scope="module")
def tiny_cycle():
    """Subject 1's SYNTHETIC cycle in 8 steps by the simultaneous scheme (the study's),
    as the muscle_forces stage solves it."""
    from trunkdyn.config import DEFAULTS
    from trunkdyn.stages.muscle_forces import muscle_forces

    config = DEFAULTS.updated({"model": {"subjects": [1]},
                               "muscle_forces": {"n_steps": 8, "scheme": "simultaneous"}})
    ds, _ = muscle_forces(1, config)
    return config, ds


def test_resolve_cycle_at_the_defaults_is_the_stage_s_cycle(tiny_cycle):
    from trunkdyn.report import cycle_explore as ce

    config, ds = tiny_cycle
    view = ce.resolve_cycle(1, config)
    stored = ce.stored_cycle(ds)
    assert view.solved and view.status == "Solve_Succeeded"
    assert view.objective_W == stored.objective_W           # the same problem, the same bits
    np.testing.assert_array_equal(view.s1_compression_N, stored.s1_compression_N)
    for g, a in stored.group_activation.items():
        np.testing.assert_array_equal(view.group_activation[g], a)
    assert view.parameters["extensor_strength"] == 1.0 and view.max_eom_residual < 1e-6
    assert view.time_s.size == 8 and view.elapsed_s > 0


def test_weaker_extensors_need_more_of_their_activation_over_the_cycle(tiny_cycle):
    """Extensors at 64 % of their maximal force (Ch. 3's fatigued trunk): the extension
    moment the cycle needs is the same, so the erector spinae's activation must rise
    where they carry it, and the optimal power rises (the fresh optimum's activations
    no longer suffice, and every feasible point of the weaker problem is one of the fresh
    problem with activations scaled down on the weakened groups)."""
    from trunkdyn.report import cycle_explore as ce

    config, ds = tiny_cycle
    fresh = ce.stored_cycle(ds)
    weak = ce.resolve_cycle(1, config, extensor_strength=0.6424)
    assert weak.solved and weak.max_eom_residual < 1e-6
    assert weak.parameters["extensor_strength"] == 0.6424
    assert weak.group_activation["ES"].max() > fresh.group_activation["ES"].max()
    assert weak.objective_W > fresh.objective_W


def test_resolve_cycle_checks_its_input(tiny_cycle):
    from trunkdyn.report import cycle_explore as ce

    config, _ = tiny_cycle
    with pytest.raises(InputError, match="extensor_strength"):
        ce.resolve_cycle(1, config, extensor_strength=1.5)
    with pytest.raises(InputError, match="unknown parameter"):
        ce.resolve_cycle(1, config, k_spine=3.0)


def test_cycle_controls_call_back_with_every_parameter(tiny_cycle):
    from trunkdyn.report import cycle_explore as ce

    config, _ = tiny_cycle
    calls = []
    controls, box = ce.cycle_controls(config, lambda **kw: calls.append(kw))
    assert set(controls) == {*explore.STEP_OVERRIDES, "extensor_strength"}
    controls["extensor_strength"].value = 0.7
    assert calls[-1]["extensor_strength"] == 0.7
    assert calls[-1]["k_axial_N_m"] == pytest.approx(config.model.discs.k_axial_N_m)
