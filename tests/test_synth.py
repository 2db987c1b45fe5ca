"""SYNTHETIC cohort: determinism, labelling, design, ground truth."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from trunkdyn.io import read_sensor_export
from trunkdyn.config import Synth
from trunkdyn.design import cells as conditions
from trunkdyn.synth import true_lambda, write_cohort


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_same_seed_same_bytes_and_trial_independence(tmp_path):
    trial = [("before", "symmetric", "free", 2)]
    a = write_cohort(tmp_path / "a", Synth(), subjects=[4], trials=trial)
    write_cohort(tmp_path / "b", Synth(), subjects=[3, 4],
                     trials=conditions())  # more trials around it
    pa = tmp_path / "a" / a[0]["path"]
    pb = tmp_path / "b" / a[0]["path"]
    assert _digest(pa) == _digest(pb)
    c = write_cohort(tmp_path / "c", Synth(seed=1), subjects=[4], trials=trial)
    assert _digest(tmp_path / "c" / c[0]["path"]) != _digest(pa)


def test_files_are_labelled_synthetic(synth_trial):
    text = synth_trial.read_text().splitlines()[:9]
    assert any(line.startswith("synthetic\t1") for line in text)
    assert any("SYNTHETIC DATA" in line for line in text)
    ds = read_sensor_export(synth_trial)
    assert ds.attrs["synthetic"] == 1
    assert ds.sizes["time"] == 6000


def test_design_and_fatigue_ground_truth():
    p = Synth()
    assert len(conditions()) == 16
    for s in range(1, 11):
        for task in ("symmetric", "asymmetric"):
            for pelvis in ("constrained", "free"):
                before = true_lambda(p, s, "before", task, pelvis)
                after = true_lambda(p, s, "after", task, pelvis)
                assert after == np.float64(before) * (1 + p.fatigue_effect)


def test_cpu_independent_functions_are_accurate():
    """The generator's own exp, log, sin and cos (CPU-independent by construction) agree
    with numpy's to a few units in the last place; the rotations with scipy's."""
    from scipy.spatial.transform import Rotation

    from trunkdyn.synth.cohort import _euler_zyx, _exp, _log, _normal, _rotvec, _sincos

    rng = np.random.default_rng(0)
    x = rng.uniform(-300.0, 300.0, 100_000)
    sin, cos = _sincos(x)
    assert np.abs(sin - np.sin(x)).max() < 3e-16 and np.abs(cos - np.cos(x)).max() < 3e-16
    y = rng.uniform(-8.0, 3.0, 100_000)
    assert np.abs(_exp(y) / np.exp(y) - 1).max() < 5e-16
    u = rng.random(100_000) + 2.0 ** -60
    assert np.abs(_log(u) - np.log(u)).max() < 4e-15
    assert _exp(0.0) == 1.0 and _log(1.0) == 0.0
    z = _normal(np.random.default_rng(1), 200_001)
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01
    assert abs((np.abs(z) > 1.96).mean() - 0.05) < 0.003
    a = rng.uniform(-2, 2, (500, 3))
    assert np.abs(_euler_zyx(a) - Rotation.from_euler("ZYX", a).as_matrix()).max() < 2e-15
    v = rng.normal(0, 0.01, (500, 3))
    assert np.abs(_rotvec(v) - Rotation.from_rotvec(v).as_matrix()).max() < 2e-15


_CHILD = """
import hashlib, math, sys, tempfile
from pathlib import Path
import numpy as np
import pytest
from trunkdyn.config import Synth
from trunkdyn.synth import simulate_trial, trial_rotations, write_cohort
p, trial = Synth(duration_s=31.0), ("after", "asymmetric", "free", 1)
with tempfile.TemporaryDirectory() as d:
    rows = write_cohort(d, p, subjects=[2], trials=[trial])
    data = (Path(d) / rows[0]["path"]).read_bytes()
raw = np.concatenate([m.ravel() for m in trial_rotations(p, simulate_trial(p, 2, *trial))])
x = np.linspace(-40.0, 40.0, 20001)
probe = np.concatenate([np.sin(x), np.exp(x / 8), [math.cos(v) for v in x]])
print(*(hashlib.sha256(b).hexdigest() for b in (data, raw.tobytes(), probe.tobytes())))
"""

#: CPU dispatch settings on one machine: numpy's SIMD loops off above the baseline, glibc's
#: libm without its AVX2/FMA variants (which Python's math and numpy's float64 sin, cos, exp
#: call on CPUs without AVX-512), OpenBLAS's Sandy Bridge kernels.
DISPATCH = {"numpy baseline": {"NPY_DISABLE_CPU_FEATURES": "X86_V3"},
            "libm without FMA": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA"},
            "OpenBLAS Sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"}}


def _child(env_extra: dict) -> tuple[str, str, str]:
    import os
    import subprocess
    import sys

    env = dict(os.environ, **env_extra)
    res = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True,
                         text=True, timeout=300)
    if res.returncode != 0 and env_extra.get("NPY_DISABLE_CPU_FEATURES"):
        pytest.skip(f"this CPU has no {env_extra['NPY_DISABLE_CPU_FEATURES']} to disable")
    assert res.returncode == 0, res.stderr
    return tuple(res.stdout.split())


def test_files_are_byte_identical_across_cpu_dispatch_settings():
    """The written sensor export, and the unrounded matrices behind it, have the same bytes
    whatever SIMD, FMA or BLAS code the process may use; the probe of numpy's and libm's
    own functions shows that a setting bites (libm without FMA does on an FMA machine,
    where numpy.sin/exp and scipy's rotations also moved the unrounded matrices)."""
    import platform

    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("the dispatch settings are those of x86-64")
    data, raw, probe = _child({})
    changed = []
    for name, env in DISPATCH.items():
        d, r, p = _child(env)
        assert d == data, f"{name}: the SYNTHETIC file differs"
        assert r == raw, f"{name}: the unrounded matrices differ"
        if p != probe:
            changed.append(name)
    cpu = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    if " fma " in cpu and " avx2 " in cpu:
        assert "libm without FMA" in changed    # the setting bites: libm's last bits moved
