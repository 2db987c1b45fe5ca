"""Notebook 06's widgets in one kernel-like process: the time of each slider release.

A sequence of slider settings for one subject, as a reader would move them, each re-solved
by the whole-cycle widget (``report.cycle_explore.resolve_cycle``) and, side by side, by
the one-step widget (``report.explore.resolve_step`` at the peak-flexion step from the
stored cycle, the widget before the whole-cycle one): the defaults, a stiffer axial disc,
the defaults again (now in the machine's cache), Ch. 3's fatigued extensors, the same
again. Printed per setting: the wall time of each, whether the cycle's setup and problem
came from the cache, and the cycle's power.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/bench_explore.py [--subject 1] [--fresh-cache]

``--fresh-cache`` starts from an empty machine cache (``TRUNKDYN_CACHE`` in a temporary
directory): every first setting then builds and compiles. Not a test: the figures are this
machine's.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subject", type=int, default=1)
    ap.add_argument("--fresh-cache", action="store_true")
    args = ap.parse_args(argv)
    tmp = tempfile.TemporaryDirectory() if args.fresh_cache else None
    if tmp is not None:
        os.environ["TRUNKDYN_CACHE"] = tmp.name
    t0 = time.perf_counter()
    from trunkdyn.config import DEFAULTS
    from trunkdyn.optimize import assembly
    from trunkdyn.report import cycle_explore as ce, explore
    from trunkdyn.stages.muscle_forces import muscle_forces
    print(f"imports {time.perf_counter() - t0:.2f} s")

    config = DEFAULTS.resolved()
    angles = ROOT / "data" / "synthetic_cycles" / f"sub{args.subject}_angles.csv"
    angles = angles if angles.exists() else None
    t0 = time.perf_counter()
    stored, _ = muscle_forces(args.subject, config, angles=angles)
    print(f"the stored cycle (muscle_forces) {time.perf_counter() - t0:.2f} s")
    kin = assembly.cycle_kinematics(args.subject, config.muscle_forces.n_steps, angles)
    peak = int(kin["theta"].values[:, 0].argmax())
    k = config.model.discs.k_axial_N_m
    settings = [("defaults", {}), ("k axial x2", {"k_axial_N_m": 2 * k}),
                ("defaults again", {}), ("extensors x0.6424", {"extensor_strength": 0.6424}),
                ("extensors x0.6424 again", {"extensor_strength": 0.6424})]
    print(f"{'setting':>24} {'cycle s':>8} {'step s':>7} {'ratio':>6}  cycle power W")
    for name, over in settings:
        t0 = time.perf_counter()
        view = ce.resolve_cycle(args.subject, config, angles=angles, **over)
        cycle_s = time.perf_counter() - t0
        # the step widget has no strength slider: its time at the other parameters
        step_over = {k_: v for k_, v in over.items() if k_ != "extensor_strength"}
        t0 = time.perf_counter()
        explore.resolve_step(args.subject, peak, config, stored=stored, angles=angles,
                             **step_over)
        step_s = time.perf_counter() - t0
        print(f"{name:>24} {cycle_s:8.2f} {step_s:7.2f} {cycle_s / step_s:6.2f}  "
              f"{view.objective_W:.4f} {view.status}")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
