"""Each model subject's cycle from the command line, this checkout beside another, side by side.

For every subject of ``--subjects`` (default the five), ``trunkdyn muscle-forces --subject N
--json`` runs in a fresh process of this checkout and of ``--before`` (a checkout of the
code to compare with, set up with ``tools/setup.sh``), alternately, ``--repeat`` times
each, one BLAS/OpenMP thread and one evaluation thread (``OMP_NUM_THREADS=1
TRUNKDYN_THREADS=1``), the warm runner off. Per subject and checkout it prints the median
of the command's wall time, ``solve_time_s`` and ``build_time_s`` and, marked ¹, the first
run's (the one that fills the machine's cache, which starts empty), the ratios of the
medians of this checkout to the other's, and whether the two give the same objective and
Ipopt status.

Usage::

    python benchmarks/bench_cycles.py --before /path/to/other/checkout [--subjects 1 2 3]
        [--repeat 3] [--profile dissertation] [--json out.json]

Not a test: the figures are this machine's, and a loaded machine inflates both sides.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(checkout: Path, subject: int, profile: str, env: dict) -> dict:
    exe = checkout / ".venv" / "bin" / "trunkdyn"
    angles = checkout / "data" / "synthetic_cycles" / f"sub{subject}_angles.csv"
    cmd = [str(exe), "muscle-forces", "--subject", str(subject), "--json"]
    if angles.exists():
        cmd += ["--angles", str(angles)]
    if profile != "dissertation":
        cmd += ["--profile", profile]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=checkout, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{checkout}: subject {subject} failed: {proc.stderr.strip()}")
    out = json.loads(proc.stdout)
    return {"wall_s": wall, "solve_s": out["solve_time_s"], "build_s": out["build_time_s"],
            "objective_W": out["objective_W"], "status": out["ipopt_status"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, type=Path, help="checkout to compare with")
    ap.add_argument("--subjects", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", default="dissertation", choices=("dissertation", "anatomical"))
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", TRUNKDYN_THREADS="1",
               TRUNKDYN_WARM="0")
    env.pop("PYTHONPATH", None)
    runs = {}
    with tempfile.TemporaryDirectory() as cache:
        env["TRUNKDYN_CACHE"] = cache          # the first run of each subject compiles
        for k in args.subjects:
            for r in range(args.repeat):
                for name, checkout in (("this", ROOT), ("before", args.before)):
                    runs.setdefault((k, name), []).append(_run(checkout, k, args.profile, env))
    rows = []
    print(f"{'subject':>7} {'checkout':>8} {'wall s':>8} {'solve s':>8} {'build s':>8}  objective W")
    for k in args.subjects:
        med = {}
        for name in ("this", "before"):
            rs = runs[(k, name)]
            med[name] = {key: statistics.median(r[key] for r in rs)
                         for key in ("wall_s", "solve_s", "build_s")}
            print(f"{k:>7} {name:>8} {med[name]['wall_s']:8.2f} {med[name]['solve_s']:8.2f} "
                  f"{med[name]['build_s']:8.2f}  {rs[0]['objective_W']:.10g} {rs[0]['status']}")
            first = rs[0]                   # the run that filled the cache
            print(f"{k:>7} {name + '¹':>8} {first['wall_s']:8.2f} {first['solve_s']:8.2f} "
                  f"{first['build_s']:8.2f}  (first run, empty cache)")
        same = (runs[(k, "this")][0]["objective_W"] == runs[(k, "before")][0]["objective_W"])
        ratio = {key: med["this"][key] / med["before"][key] for key in med["this"]}
        print(f"{k:>7} {'ratio':>8} {ratio['wall_s']:8.2f} {ratio['solve_s']:8.2f} "
              f"{ratio['build_s']:8.2f}  same objective: {same}")
        rows.append({"subject": k, "this": med["this"], "before": med["before"], "ratio": ratio,
                     "same_objective": same, "runs": {n: runs[(k, n)] for n in ("this", "before")}})
    print(f"load average {os.getloadavg()}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
