"""Cold start of the stability side, this checkout beside another, side by side.

Each run is a fresh interpreter of a checkout's ``.venv`` that imports numpy, then
``trunkdyn.stability``, and calls ``max_lyapunov`` on 6000 samples (a SYNTHETIC
two-frequency series with noise, the dissertation's settings) twice; it reports the
import, the first call and the second. Runs of this checkout and of ``--before`` (a
checkout of the code to compare with, set up with ``tools/setup.sh``) alternate,
``--repeat`` times each; per checkout the medians and the ratios of this one to the
other, and whether both give the same λmax to the bit.

Both checkouts' compiled kernels are in their caches before the first timed run (one
untimed run each): what is measured is a process on a machine that has run the study
once, not the one-time compilation (printed separately, with an empty cache).

Usage::

    python benchmarks/bench_cold_start.py --before /path/to/other/checkout [--repeat 7]

Not a test: the figures are this machine's, and a loaded machine inflates both sides.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
t1 = time.perf_counter()
import trunkdyn.stability as st
t2 = time.perf_counter()
rng = np.random.default_rng(1)
t = np.arange(6000) / 150.0
x = np.sin(2 * np.pi * t / 2.0) + 0.3 * np.sin(2 * np.pi * t / 0.7) + 0.05 * rng.standard_normal(6000)
t3 = time.perf_counter()
lam = st.max_lyapunov(x).lambda_max
t4 = time.perf_counter()
st.max_lyapunov(x)
t5 = time.perf_counter()
print(json.dumps({"numpy_s": t1 - t0, "import_s": t2 - t1, "first_s": t4 - t3,
                  "second_s": t5 - t4, "lambda": lam.hex()}))
"""


def _run(checkout: Path, env: dict) -> dict:
    proc = subprocess.run([str(checkout / ".venv" / "bin" / "python"), "-c", CHILD],
                          cwd=checkout, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{checkout}: {proc.stderr.strip()[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, type=Path, help="checkout to compare with")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", TRUNKDYN_WARM="0")
    sides = {"this": ROOT, "before": args.before.resolve()}
    with tempfile.TemporaryDirectory() as empty:
        for name, checkout in sides.items():      # the one-time compilation, empty caches
            cold = _run(checkout, dict(env, TRUNKDYN_CACHE=empty + "/" + name,
                                       NUMBA_CACHE_DIR=empty + "/numba-" + name))
            print(f"{name}: first call with empty caches {cold['first_s']:.2f} s")
    for checkout in sides.values():
        _run(checkout, env)                        # fill the real caches
    rows = {name: [] for name in sides}
    for _ in range(args.repeat):
        for name, checkout in sides.items():
            rows[name].append(_run(checkout, env))
    med = {name: {k: statistics.median(r[k] for r in runs)
                  for k in ("numpy_s", "import_s", "first_s", "second_s")}
           for name, runs in rows.items()}
    for name, m in med.items():
        total = m["import_s"] + m["first_s"]
        print(f"{name:>6}: import {m['import_s']:.3f} s, first call {m['first_s']:.3f} s, "
              f"second {m['second_s']:.3f} s; import + first {total:.3f} s "
              f"(numpy alone {m['numpy_s']:.3f} s)")
    a, b = med["this"], med["before"]
    ratio = (a["import_s"] + a["first_s"]) / (b["import_s"] + b["first_s"])
    print(f"ratio this/before: import + first call {ratio:.2f}, first call "
          f"{a['first_s'] / b['first_s']:.2f}, second call {a['second_s'] / b['second_s']:.2f}")
    same = {r["lambda"] for runs in rows.values() for r in runs}
    print("same λmax to the bit:", len(same) == 1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
