"""Shared fixtures: small synthetic trials, the Lorenz series, a CLI runner."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
DISSERTATION = ROOT.parent / "shared" / "dissertation.txt"


@pytest.fixture(scope="session")
def lorenz_x() -> np.ndarray:
    """x coordinate of the Lorenz system (σ=10, ρ=28, β=8/3), dt = 0.01, 10⁴ samples."""
    def f(_, u):
        x, y, z = u
        return [10 * (y - x), x * (28 - z) - y, x * y - 8 / 3 * z]

    dt, n, burn = 0.01, 10000, 2000
    sol = solve_ivp(f, (0, dt * (n + burn)), [1.0, 1.0, 1.0], t_eval=np.arange(n + burn) * dt,
                    rtol=1e-10, atol=1e-12, method="DOP853")
    return sol.y[0, burn:]


@pytest.fixture(scope="session")
def synth_trial(tmp_path_factory) -> Path:
    """One SYNTHETIC trial (subject 1, after fatigue, asymmetric, free pelvis)."""
    from trunkdyn.synth import SynthParams, write_cohort

    out = tmp_path_factory.mktemp("synth")
    rows = write_cohort(out, SynthParams(), subjects=[1],
                        trials=[("after", "asymmetric", "free", 1)])
    return out / rows[0]["path"]


def run_cli(*args, stdin: str | None = None, cwd=None):
    """Run ``python -m trunkdyn.cli`` (the installed entry point's module) and capture."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "lib") + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "trunkdyn.cli", *map(str, args)],
                          input=stdin, capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=300)


@pytest.fixture
def cli():
    return run_cli
