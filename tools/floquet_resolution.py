"""How the largest Floquet exponent of a cycle converges with the cycle's time step.

The reflex-stability stage interpolates each cycle's linearised coefficients between its
solved steps (60 over 2 s). This script solves one subject's fresh cycle with more steps
(``--steps``, default 120), linearises it with the reflex loop (trunkdyn.model.reflex)
and prints the largest exponent at the reflex latency and without delay from all its
samples, every other one and every fourth one, so that the order of convergence and
the error of the 60-step figure can be read off (notebook 06b uses the difference
between 60 and 30 samples, divided by 3, as the 60-step figure's error: second order).

Usage: python tools/floquet_resolution.py [--subject 1] [--steps 120] [--params params.yaml]

Measured (12-22, subject 1, fresh): at the 60-ms latency 1.556, 1.453 and 0.846 1/s from
120, 60 and 30 samples of the 120-step cycle; 1.478 and 1.113 1/s from 60 and 30 samples
of the study's 60-step cycle. The differences 0.365 (30 → 60) and 0.077 (60 → 120) of the
60-step cycle's sequence shrink by 4.7: second order, so the 60-step figure is within
about (1.478 − 1.113)/3 = 0.12 1/s of the converged one.
"""

from __future__ import annotations

import argparse


def main(argv=None) -> None:
    from trunkdyn.config import DEFAULTS, load_config
    from trunkdyn.model import reflex as rf
    from trunkdyn.stability.floquet import PeriodicSystem
    from trunkdyn.stages import spine_stability as ss
    from trunkdyn.optimize.assembly import cycle_kinematics as kinematics, setup_for
    from trunkdyn.stages.reflex_stability import cycle_states

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subject", type=int, default=1)
    ap.add_argument("--steps", type=int, default=120)
    ap.add_argument("--params", default=None)
    args = ap.parse_args(argv)
    config = load_config(args.params).updated({"muscle_forces": {"n_steps": args.steps}})
    ds, _ = ss.spine_stability(args.subject, config)
    kin = kinematics(args.subject, args.steps)
    setup = setup_for(args.subject, config.model, kin)
    q, qd, qdd = cycle_states(ds, kin)
    rc = config.reflex
    a, b = rc.feed(rf.cycle_matrices, setup, q, qd, qdd, ds["activation"].values)
    t = ds["time"].values
    period = float(len(t) * (t[1] - t[0]))
    # the study's step h: its cycle's steps times reflex.sub_steps over the period
    fine = DEFAULTS.muscle_forces.n_steps * rc.sub_steps
    for stride in (1, 2, 4):
        n = args.steps // stride
        if args.steps % stride or fine % n:
            continue
        sys_ = PeriodicSystem(a[::stride], b[::stride], period, fine // n)
        print(f"subject {args.subject}, {args.steps}-step cycle, {n} samples: exponent "
              f"{sys_.floquet(rc.latency_s).exponent_per_s:.3f} 1/s at "
              f"{1e3 * rc.latency_s:.0f} ms, {sys_.floquet(0.0).exponent_per_s:.3f} 1/s "
              "without delay", flush=True)


if __name__ == "__main__":
    main()
