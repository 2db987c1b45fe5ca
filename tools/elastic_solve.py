"""Where a muscle-force cycle is infeasible: an elastic-mode solve of the simultaneous scheme.

Every equation of motion (eq. 5.12) of every step gets two slacks s⁺, s⁻ ≥ 0,
``M q̈ + b − Q_muscles + s⁺ − s⁻ = 0``, and the objective becomes the metabolic power
(eq. 5.18) plus ``--weight`` × Σ (s⁺ + s⁻) (an exact L1 penalty: for a weight larger than
the multipliers, a feasible problem has zero slack). The slack left at the optimum names
the equations, steps and bodies that no admissible activation can satisfy, and the
variables on their bounds say which bounds press. Notebook 6 ("Which subjects solve")
quotes its output for subjects 3 and 5 under eq. 5.10's linear length term.

    python tools/elastic_solve.py --subject 5 --steps 20 --force-length linear
    python tools/elastic_solve.py --subject 3 --steps 20 --force-length linear --wide

Run with ``PYTHONPATH=lib``, ``OMP_NUM_THREADS=1``. Options change one thing each: the
bound set, every translational bound widened 100-fold about its centre (``--wide``), the
rest posture, the activation's upper bound (``--max-activation``: 2 = doubled maximal
forces), eq. 5.10's stiffness gain q and clamp width, the length term.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _model(args):
    from trunkdyn.config import DEFAULTS

    model = DEFAULTS.model
    hill = {"force_length": args.force_length}
    if args.stiffness_gain is not None:
        hill["stiffness_gain"] = args.stiffness_gain
    if args.slack_width is not None:
        hill["slack_width"] = args.slack_width
    change = {"hill": hill}
    if args.posture:
        change["rest_posture"] = args.posture          # one rule for every subject
    return model.updated(change, where="model")


def _bounds(args):
    from trunkdyn.config import DEFAULTS, RELAXED_BOUNDS, Bounds
    from trunkdyn.optimize.formulation import STATE

    bounds = Bounds(**RELAXED_BOUNDS) if args.bounds == "relaxed" else DEFAULTS.muscle_forces.bounds
    if not args.wide:
        return bounds
    wide = {}
    for name in STATE:
        lo, hi = (np.array(v) for v in bounds.pair(name))
        mid, half = (lo + hi) / 2, 100 * (hi - lo) / 2
        wide[f"{name}_lower"], wide[f"{name}_upper"] = tuple(mid - half), tuple(mid + half)
    return Bounds(**wide)


def elastic_problem(setup, bounds, dt: float, weight: float, max_activation: float):
    """The per-step model with slacks on its equations of motion, translated (StepProblem)."""
    import pyomo.environ as pyo

    from trunkdyn.optimize import schemes as sc, step_nlp
    from trunkdyn.optimize import formulation as fo

    m = fo.build_step_model(setup, bounds=bounds, dt=dt)
    for k in m.K:
        m.alpha[k].setub(max_activation)
    rows = list(m.eom.keys())
    m.sp = pyo.Var(rows, bounds=(0, None), initialize=0.0)
    m.sm = pyo.Var(rows, bounds=(0, None), initialize=0.0)
    m.eom.deactivate()
    m.eom_elastic = pyo.Constraint(rows, rule=lambda b, i: b.eom[i].body + b.sp[i] - b.sm[i] == 0)
    m.cost.deactivate()
    m.elastic_cost = pyo.Objective(expr=m.power + weight * sum(m.sp[i] + m.sm[i] for i in rows))
    nlp = step_nlp.CasadiNLP(m, options={"ipopt.tol": 1e-8, "ipopt.max_iter": 3000})
    pos = {"alpha": nlp.var_positions(m.alpha), "sp": nlp.var_positions(m.sp),
           "sm": nlp.var_positions(m.sm), "origin": nlp.var_positions(m.origin),
           "origin_dot": nlp.var_positions(m.origin_dot),
           "muscle_wrench": nlp.var_positions(m.muscle_wrench),
           "eom": nlp.constraint_positions(m.eom_elastic),
           "wrench_def": nlp.constraint_positions(m.wrench_def),
           "newmark": np.concatenate([nlp.constraint_positions(m.newmark_v),
                                      nlp.constraint_positions(m.newmark_x)])}
    for name in fo.STATE:
        pos[name] = nlp.var_positions(getattr(m, name))
        pos[f"prev_{name}"] = nlp.param_positions(getattr(m, f"prev_{name}"))
    for name in ("theta", "theta_dot", "theta_ddot"):
        pos[name] = nlp.param_positions(getattr(m, name))
    return sc.StepProblem(setup=setup, model=m, nlp=nlp, bounds=bounds, cost=fo.COST, dt=dt,
                          pos=pos)


def _report(prob, res, kin, max_activation: float) -> None:
    from trunkdyn.model import geometry as geo
    from trunkdyn.model.anthropometry import BODIES
    from trunkdyn.optimize.formulation import STATE

    x, pos = res.x, prob.pos
    slack = x[:, pos["sp"]] - x[:, pos["sm"]]
    worst = np.abs(slack).max(1)
    print(f"  total |slack| {np.abs(slack).sum():.4g} (N, N m); steps with slack > 1e-4: "
          f"{[int(t) + 1 for t in np.where(worst > 1e-4)[0]]}")
    dofs = geo.dof_names()
    for t in np.argsort(-worst)[:6]:
        if worst[t] < 1e-4:
            break
        big = np.argsort(-np.abs(slack[t]))[:3]
        print(f"   step {t + 1} (t = {float(kin.time[t]):.3f} s): "
              + ", ".join(f"{dofs[i]} {slack[t, i]:+.3g}" for i in big))
    names = list(prob.setup.muscles.names)
    alpha = x[:, pos["alpha"]]
    print("  fascicles at full activation:",
          sorted({names[k] for k in np.where(alpha > max_activation - 1e-3)[1]}))
    for name in STATE:
        v, lo, hi = x[:, pos[name]], prob.nlp.lbx[pos[name]], prob.nlp.ubx[pos[name]]
        at = np.argwhere((v - lo < 1e-3 * (hi - lo)) | (hi - v < 1e-3 * (hi - lo)))
        if len(at):
            print(f"  {name} on a bound at {len(at)} (step, body) pairs, first: "
                  + ", ".join(f"{t + 1}:{BODIES[b]}" for t, b in at[:8]))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subject", type=int, default=5)
    p.add_argument("--steps", type=int, default=60, help="the first N steps of the cycle")
    p.add_argument("--bounds", choices=("relaxed", "appendix_b"), default="relaxed")
    p.add_argument("--wide", action="store_true", help="translational bounds x100")
    p.add_argument("--posture", choices=("standing", "cycle_start", "upright", "mean"),
                   default=None)
    p.add_argument("--max-activation", type=float, default=1.0)
    p.add_argument("--weight", type=float, default=1e3, help="W per N (or N m) of slack")
    p.add_argument("--stiffness-gain", type=float, default=None, help="eq. 5.10 q")
    p.add_argument("--slack-width", type=float, default=None)
    p.add_argument("--force-length", choices=("linear", "active_floor"), default="linear")
    args = p.parse_args()

    from trunkdyn.optimize import schemes as sc, starts
    from trunkdyn.optimize import assembly as mf

    model = _model(args)
    full = mf.cycle_kinematics(args.subject)
    kin = full.isel(time=slice(0, args.steps))
    setup = mf.setup_for(args.subject, model, full)
    prob = elastic_problem(setup, _bounds(args), float(full.attrs["step_s"]), args.weight,
                           args.max_activation)
    th, thd, thdd = starts.kinematics_arrays(kin)
    n = th.shape[0]
    params = np.array([starts.step_params(prob, th[t], thd[t], thdd[t]) for t in range(n)])
    t0 = time.perf_counter()
    res = sc._chain(prob, n, {"ipopt.mu_strategy": "adaptive"}).solve(
        starts.initial_guess(prob, kin), params, *sc._chain_bounds(prob, n, first=True))
    print(f"subject {args.subject}, {n} steps, bounds {args.bounds}{' x100' if args.wide else ''}, "
          f"rest posture {model.rest_posture}, length term "
          f"{model.hill.force_length}, q {model.hill.stiffness_gain}, max activation "
          f"{args.max_activation}: {res.status} after {res.iterations} iterations, "
          f"{time.perf_counter() - t0:.1f} s")
    _report(prob, res, kin, args.max_activation)


if __name__ == "__main__":
    main()
