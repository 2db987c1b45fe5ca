"""One model subject's cycle solved with Ipopt option variants: time, iterations, optimum.

The problem is built once (``muscle_forces`` of ``--params``, the anatomical profile's
values where it is chosen) and solved once per variant, each variant a JSON object of
CasADi/Ipopt options merged over the cycle's own (``optimize.schemes.CYCLE_OPTIONS``).
Iterations and optima do not depend on the machine's load; times only side by side.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/bench_ipopt_options.py --subject 1 \\
        [--params params.yaml] [--angles FILE] [--set SECTION.KEY=VALUE ...] \\
        '{}' '{"ipopt.mumps_pivot_order": 7}' '{"ipopt.mu_strategy": "monotone"}'

``'{"ipopt.print_timing_statistics": "yes", "ipopt.print_level": 3}'`` prints Ipopt's own
split of the time (functions, linear algebra).

Each row also counts the iterations whose search direction needed Ipopt's inertia
correction (``regularised_iterations``: a value in the ``lg(rg)`` column of its iteration
log, i.e. the KKT matrix — the Lagrangian's Hessian with the barrier terms — had the wrong
inertia and δ·I was added to the Hessian, one or more extra factorisations each). The log
goes to a temporary file unless a variant names its own ``ipopt.output_file`` (then at
``ipopt.file_print_level`` 5 or more, or the count reads 0).

``--cost-probe tangent`` solves the problem with eq. 5.18's sine term replaced by its
tangent at zero (``cost_probe.tangent_cost``: convex, the same marginal cost at α = 0), a
probe of what the cost's concave half costs in iterations, not the model's cost.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import tempfile
import time

#: An iteration line of Ipopt's log: iter objective inf_pr inf_du lg(mu) ||d|| lg(rg) …
_ITERATION = re.compile(r"^\s*\d+r?\s")


def regularised_iterations(log_text: str) -> int:
    """The iterations with an inertia correction in the text of an Ipopt log written at
    ``file_print_level`` 5 or more (its seventh column, ``lg(rg)``, is ``-`` where no
    correction was needed)."""
    rows = [line.split() for line in log_text.splitlines() if _ITERATION.match(line)]
    return sum(len(r) >= 10 and r[6] != "-" for r in rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subject", type=int, default=1)
    ap.add_argument("--params", default=None, help="params.yaml (default: the defaults)")
    ap.add_argument("--angles", default=None, help="angle file (default: the generated cycle)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a value of the parameters (YAML syntax), e.g. "
                         "muscle_forces.cost.sin_coefficient_W_kg=0; repeatable")
    ap.add_argument("--cost-probe", choices=("tangent",), default=None,
                    help="solve with a probe of eq. 5.18's shape instead (module docstring)")
    ap.add_argument("variants", nargs="+", help="JSON objects of Ipopt options")
    args = ap.parse_args(argv)
    variants = [json.loads(v) for v in args.variants]

    from trunkdyn.config import DEFAULTS, load_config
    from trunkdyn.optimize import assembly, ipopt, schemes as sc

    ipopt.tune_allocator()
    from bench_muscles import _overrides

    config = (load_config(args.params) if args.params else DEFAULTS).updated(
        _overrides(args.set)).resolved()
    kin = assembly.cycle_kinematics(args.subject, config.muscle_forces.n_steps, args.angles)
    setup = assembly.setup_for(args.subject, config.model, kin)
    if args.cost_probe == "tangent":
        from cost_probe import tangent_cost

        with tangent_cost():
            problem = assembly.problem_for(setup, kin, config.muscle_forces)
    else:
        problem = assembly.problem_for(setup, kin, config.muscle_forces)
    for options in variants:
        row = {"options": options}
        own_log = "ipopt.output_file" in options
        fd, log = (None, options["ipopt.output_file"]) if own_log else tempfile.mkstemp(
            suffix=".log")
        if fd is not None:
            os.close(fd)
        solve_options = options if own_log else {**options, "ipopt.output_file": log,
                                                 "ipopt.file_print_level": 5}
        t0 = time.perf_counter()
        try:
            sol = sc.solve_simultaneous(problem, kin, options=solve_options)
            row |= {"iterations": int(sol.iterations[0]), "objective_W": sol.objective}
        except Exception as exc:        # an unsolved variant is a result too
            row["error"] = str(exc)
        row["time_s"] = round(time.perf_counter() - t0, 2)
        with open(log, encoding="utf-8", errors="replace") as fh:
            row["regularised_iterations"] = regularised_iterations(fh.read())
        if not own_log:
            os.unlink(log)
        print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
