"""A cycle's iterations from other starts: a continuation in eq. 5.18, and slider moves.

Two measurements on one model subject's cycle (the simultaneous scheme's problem, Ipopt
options of ``optimize.schemes``), each beside the cold solve of the same problem from the
study's own start (``optimize.starts.initial_guess``):

- ``continuation``: the cycle solved first with a convex cost — eq. 5.18's sine
  coefficient set to ``--from-sine`` (0: convex in every activation), or with ``--from
  tangent`` its sine term replaced by the tangent at zero (``cost_probe.tangent_cost``) —
  then with eq. 5.18, started from that solution and its multipliers
  (``schemes.WARM_OPTIONS``): the iterations of each stage, and whether the end point is
  the cold solve's optimum;
- ``sliders``: notebook 06's slider settings (a disc stiffness, q, the extensors'
  strength), each solved cold and warm-started from the defaults' optimum and
  multipliers, as a kernel that keeps its last solution would.

Iterations and optima do not depend on the machine's load; the seconds only side by side.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/bench_cycle_starts.py continuation --subject 1 \\
        [--params params.yaml] [--angles FILE] [--from sine|tangent] [--from-sine 0]
    OMP_NUM_THREADS=1 python benchmarks/bench_cycle_starts.py sliders --subject 1
"""

from __future__ import annotations

import argparse
import json
import time



def _solve(problem, kin, start=None):
    """(CycleSolution, seconds) of ``problem``'s cycle, cold or from ``start`` (a solution
    whose x and multipliers it starts from: ``schemes.WARM_OPTIONS``)."""
    from trunkdyn.optimize import schemes as sc

    t0 = time.perf_counter()
    if start is None:
        sol = sc.solve_simultaneous(problem, kin)
    else:
        sol = sc.solve_simultaneous(problem, kin, x0=start.x,
                                    multipliers=(start.lam_g, start.lam_x))
    return sol, round(time.perf_counter() - t0, 2)


def _row(sol, seconds, reference=None) -> dict:
    row = {"iterations": int(sol.iterations[0]), "seconds": seconds,
           "objective_W": float(sol.objective), "status": sol.status[0]}
    if reference is not None:
        row["relative_to_cold"] = (sol.objective - reference.objective) / reference.objective
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("continuation", "sliders"))
    ap.add_argument("--subject", type=int, default=1)
    ap.add_argument("--params", default=None, help="params.yaml (default: the defaults)")
    ap.add_argument("--angles", default=None, help="angle file (default: the generated cycle)")
    ap.add_argument("--from", dest="start", choices=("sine", "tangent"), default="sine",
                    help="the continuation's first cost: another sine coefficient, or the "
                         "tangent probe")
    ap.add_argument("--from-sine", type=float, default=0.0,
                    help="W/kg, eq. 5.18's sine coefficient of the continuation's first stage")
    args = ap.parse_args(argv)

    from trunkdyn.config import DEFAULTS, load_config
    from trunkdyn.optimize import assembly, ipopt

    ipopt.tune_allocator()
    config = (load_config(args.params) if args.params else DEFAULTS).resolved()
    mf = config.muscle_forces
    kin = assembly.cycle_kinematics(args.subject, mf.n_steps, args.angles)
    setup = assembly.setup_for(args.subject, config.model, kin)
    problem = assembly.problem_for(setup, kin, mf)
    cold, cold_s = _solve(problem, kin)
    print(json.dumps({"cold": _row(cold, cold_s)}), flush=True)
    if args.mode == "continuation":
        if args.start == "tangent":
            from cost_probe import tangent_cost

            with tangent_cost():
                easy_problem = assembly.problem_for(setup, kin, mf)
        else:
            easy_problem = assembly.problem_for(setup, kin, mf.model_copy(update={
                "cost": mf.cost.model_copy(update={"sin_coefficient_W_kg": args.from_sine})}))
        easy, easy_s = _solve(easy_problem, kin)
        then, then_s = _solve(problem, kin, easy)
        print(json.dumps({"first_stage": _row(easy, easy_s), "second_stage":
                          _row(then, then_s, cold),
                          "iterations_total": int(easy.iterations[0] + then.iterations[0])}))
        return 0
    discs, hill = config.model.discs, config.model.hill
    settings = [("k_axial x2", {"discs": {"k_axial_N_m": 2 * discs.k_axial_N_m}}, 1.0),
                ("k_axial x0.5", {"discs": {"k_axial_N_m": 0.5 * discs.k_axial_N_m}}, 1.0),
                ("k_rot x1.5", {"discs": {"k_rot_N_m_rad": 1.5 * discs.k_rot_N_m_rad}}, 1.0),
                ("q x1.2", {"hill": {"stiffness_gain": 1.2 * hill.stiffness_gain}}, 1.0),
                ("extensors x0.9", {}, 0.9), ("extensors x0.6424", {}, 0.6424)]
    for name, model_update, strength in settings:
        model = config.updated({"model": model_update}).resolved().model
        moved = assembly.setup_for(args.subject, model, kin)
        if strength != 1.0:
            moved = assembly.strength_setup(moved, model.strength.model_copy(
                update={"factor": strength}))
        moved_problem = assembly.problem_for(moved, kin, mf)
        c, c_s = _solve(moved_problem, kin)
        w, w_s = _solve(moved_problem, kin, cold)
        print(json.dumps({"setting": name, "cold": _row(c, c_s), "warm": _row(w, w_s, c)}),
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
