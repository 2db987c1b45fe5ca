"""Stage ``penalty``: Appendix B's own formulation, step by step, against Table 6.5
(``trunkdyn penalty-experiment``): a test of the hypothesis that Table 6.5's loads come
from the penalty method with disc springs pre-strained by upright rest lengths.

Appendix B minimises, at each time step alone, P = p + 10⁶ Σ residual² (eq. 5.18's power
plus a penalty on the 18 equations of motion) under its bounds, with Newmark's rule as
the *initial guess* of the next step only. Here exactly that: each step of the
translated per-step problem (:func:`trunkdyn.optimize.assembly.problem_for`) with

- the equations of motion moved into the objective with the weight
  :data:`trunkdyn.optimize.baseline.PENALTY` (10⁶, N⁻² W), every other constraint
  (the chain, the muscle wrenches) kept;
- no Newmark link between steps (the translations, velocities and accelerations of a
  step free within Appendix B's bounds, ``muscle_forces.bounds``), the previous step's
  solution advanced by Newmark's rule as its start
  (:func:`trunkdyn.optimize.starts.predicted_start`);
- the disc rest lengths at the upright posture for every subject (Appendix C);
- Ipopt in place of ``fmincon`` (SLSQP, :func:`~trunkdyn.optimize.baseline.
  solve_step_penalty`, is hundreds of times slower a step: benchmarks/README.md, "Muscle
  forces").

The loads are then computed as for every result (:func:`~trunkdyn.optimize.schemes.
to_dataset`), with the equations' residual left by the penalty reported beside them, and
the cap Appendix B's z bound puts on the L5–S1 disc's axial spring at upright rest
lengths (:func:`~trunkdyn.optimize.assembly.bound_caps`).
"""

from __future__ import annotations

import time

import numpy as np

from ..config import DEFAULTS, Config

__all__ = ["penalty_config", "penalty_cycle", "penalty_experiment", "COLUMNS"]

#: Columns of the stage's CSV.
COLUMNS = ("subject", "steps", "solved_steps", "max_compression_N", "time_of_max_s",
           "compression_first_step_N", "compression_at_peak_flexion_N", "power_first_step_W", "max_shear_N", "max_eom_residual_N",
           "median_eom_residual_N", "time_of_max_residual_s", "compression_cap_N",
           "mean_power_W", "table_6_5_compression_N",
           "table_6_5_shear_N", "seconds")


#: Ipopt's options of the penalty step (Ipopt's default tolerance; the penalty makes the
#: objective ill-conditioned, so a step may take thousands of iterations).
PENALTY_OPTIONS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                   "ipopt.tol": 1e-8, "ipopt.max_iter": 3000, "ipopt.mu_strategy": "adaptive"}


def penalty_config(config: Config = DEFAULTS, n_steps: int | None = None) -> Config:
    """``config`` with Appendix B's bounds, upright rest lengths for every subject, no
    translational jerk term and no reserves (Appendix B's objective)."""
    changes = {"model": {"rest_posture": "upright"},
               "muscle_forces": {"bound_set": "appendix_b", "jerk_weight": 0.0,
                                 "reserves": False}}
    if n_steps is not None:
        changes["muscle_forces"]["n_steps"] = int(n_steps)
    return config.updated(changes)


def _penalty_nlp(problem):
    """The step's NLP with its equations of motion moved into the objective (weight
    :data:`~trunkdyn.optimize.baseline.PENALTY`), and the rows of the constraints kept."""
    import casadi as ca

    from ..optimize.baseline import PENALTY

    nlp = problem.nlp._nlp
    eom = problem.pos["eom"]
    keep = np.setdiff1d(np.arange(nlp["g"].shape[0]), eom)
    f = nlp["f"] + PENALTY * ca.sumsqr(nlp["g"][eom.tolist()])
    return {"x": nlp["x"], "p": nlp["p"], "f": f, "g": nlp["g"][keep.tolist()]}, keep


def _penalty_solver(problem):
    import casadi as ca

    from ..optimize.step_nlp import compiled_derivatives

    penalised, keep = _penalty_nlp(problem)
    opts = dict(PENALTY_OPTIONS)
    # its derivatives compiled, as every step's (the same iterates)
    opts.update(compiled_derivatives(penalised, opts))
    solver = ca.nlpsol("penalty", "ipopt", penalised, opts)
    return solver, keep


def penalty_cycle(subject: int, config: Config = DEFAULTS):
    """Solve one subject's cycle by Appendix B's penalty formulation (module docstring);
    returns (Dataset, statuses per step, seconds). ``config`` is used as given (see
    :func:`penalty_config`)."""
    from ..optimize import schemes as sc, starts
    from ..optimize.assembly import cycle_kinematics, problem_for, setup_for

    config = config.resolved()
    mf = config.muscle_forces
    kin = cycle_kinematics(subject, mf.n_steps)
    problem = problem_for(setup_for(subject, config.model, kin), kin, mf)
    solver, keep = _penalty_solver(problem)
    lbx, ubx, lbg, ubg = sc.first_step_bounds(problem, "free")
    th, thd, thdd = starts.kinematics_arrays(kin)
    xs, status, iters, secs = [], [], [], []
    x0 = starts.initial_guess(problem, kin.isel(time=[0]))[0]
    total = 0.0
    for t in range(th.shape[0]):
        if xs:
            x0 = starts.predicted_start(problem, xs[-1], th[t], thd[t])
        p = starts.step_params(problem, th[t], thd[t], thdd[t])
        start = time.perf_counter()
        sol = solver(x0=np.clip(x0, lbx, ubx), p=p, lbx=lbx, ubx=ubx, lbg=lbg[keep],
                     ubg=ubg[keep])
        secs.append(time.perf_counter() - start)
        x = np.asarray(sol["x"]).ravel()
        xs.append(x)
        status.append(solver.stats().get("return_status", "unknown"))
        iters.append(int(solver.stats().get("iter_count", -1)))
        total += float(problem.nlp.function(x, p)[0])
    solution = sc.CycleSolution("penalty", np.array(xs), status, np.array(iters),
                                np.array(secs), total, look_ahead=np.ones(len(xs), int))
    ds = sc.to_dataset(problem, solution, kin, synthetic=bool(kin.attrs.get("synthetic", 0)))
    ds.attrs["power_first_step_W"] = float(problem.nlp.function(
        xs[0], starts.step_params(problem, th[0], thd[0], thdd[0]))[0])
    return ds, status, float(np.sum(secs))


def penalty_experiment(subjects=(1, 2, 3, 4, 5), config: Config = DEFAULTS,
                       n_steps: int | None = None, *, out=None) -> list:
    """Rows (:data:`COLUMNS`) of the penalty formulation per subject beside Table 6.5;
    with ``out``, written there as CSV (:func:`trunkdyn.io.tables.write_rows_csv`)."""
    from ..io.published import published_rows
    from ..model import moments as mo
    from ..optimize.assembly import bound_caps

    table = {int(r["subject"]): r for r in published_rows("table_6_5.csv")}
    cfg = penalty_config(config, n_steps)
    rows = []
    for k in subjects:
        ds, status, seconds = penalty_cycle(k, cfg)
        comp = np.asarray(ds["s1_compression_N"].values, float)
        res = np.abs(ds["eom_residual"].values).max(axis=1)
        peak = mo.peak_flexion_step(ds["theta_rad"].values)
        ok = [s in ("Solve_Succeeded", "Solved_To_Acceptable_Level") for s in status]
        rows.append({
            "subject": k, "steps": len(status), "solved_steps": int(sum(ok)),
            "max_compression_N": float(comp.max()),
            "time_of_max_s": float(ds["time"].values[int(np.argmax(comp))]),
            "compression_first_step_N": float(comp[0]),
            "compression_at_peak_flexion_N": float(comp[peak]),
            "power_first_step_W": float(ds.attrs["power_first_step_W"]),
            "max_shear_N": float(np.abs(ds["s1_shear_N"].values).max()),
            "max_eom_residual_N": float(res.max()),
            "median_eom_residual_N": float(np.median(res)),
            "time_of_max_residual_s": float(ds["time"].values[int(np.argmax(res))]),
            "compression_cap_N": float(bound_caps(k, cfg, "appendix_b")["compression_cap_N"]),
            "mean_power_W": float(ds.attrs["objective_W"]) / len(status),
            "table_6_5_compression_N": float(table[k]["max_compression_N"]),
            "table_6_5_shear_N": float(table[k]["max_shear_N"]),
            "seconds": seconds})
    if out:
        from ..io.tables import write_rows_csv

        write_rows_csv(rows, COLUMNS, out)
    return rows
