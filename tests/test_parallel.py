"""Scale-out with Dask: same results as a serial run, library errors kept, progress on stderr.

A small SYNTHETIC cohort (2 subjects × 8 conditions × 2 replicates, every cell of the
ANOVA; 30-s trials analysed over 10 cycles) keeps this module to a few tens of seconds.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from functools import partial
from pathlib import Path

import dask
import pytest
import xarray as xr

from trunkdyn.runtime import parallel, progress
from trunkdyn.config import DEFAULTS, Compute, Config, Synth
from trunkdyn.errors import ComputeError, InputError
from trunkdyn.io import write_netcdf
from trunkdyn.stages import aggregate, cohort, stats, trials
from trunkdyn.stats import dataset_to_trials
from trunkdyn.synth import write_cohort

from .conftest import run_cli

CONDITIONS = DEFAULTS.cohort.conditions


def _short_config() -> Config:
    return DEFAULTS.updated({
        "cohort": {"subjects": ["S01", "S02"], "conditions": list(CONDITIONS)},
        "preprocess": {"drop_first": 2, "keep": 10, "drop_last": 1, "n_samples": 3000}})


@pytest.fixture(scope="module")
def raw(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("raw")
    trials = [(*c.split("_"), r) for c in CONDITIONS for r in (1, 2)]
    write_cohort(out, Synth(duration_s=30.0), subjects=[1, 2], trials=trials)
    return out


@pytest.fixture(scope="module")
def cluster():
    """An already running 2-worker Dask cluster, reached through its address; a worker
    that dies is not retried (so that test is quick)."""
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0",
                          silence_logs=logging.CRITICAL) as c:
            yield c


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _run_study(raw, out: Path, config: Config) -> dict:
    """trials stage for every subject × condition, then aggregate and the ANOVA JSON."""
    for s in config.cohort.subjects:
        for c in config.cohort.conditions:
            trials.trials(raw, s, c, out / "trials", config)
    ds = aggregate.aggregate(out / "trials", out / "stability.nc", config.cohort)
    report = stats.anova_report(dataset_to_trials(ds))
    (out / "stats.json").write_text(json.dumps(report, indent=2) + "\n")
    return {str(p.relative_to(out)): _sha(p) for p in sorted(out.rglob("*")) if p.is_file()}


def test_cluster_run_is_bit_identical_to_serial(raw, cluster, tmp_path):
    config = _short_config()
    serial = _run_study(raw, tmp_path / "serial", config)
    assert len([k for k in serial if k.endswith(".nc")]) == 32 + 1
    remote = config.updated({"compute": {"scheduler_address": cluster.scheduler_address,
                                         "workers": 2}})
    dist = _run_study(raw, tmp_path / "cluster", remote)
    assert dist == serial  # every netCDF and the JSON, byte for byte
    for name in serial:
        if name.endswith(".nc"):
            with xr.open_dataset(tmp_path / "serial" / name, engine="scipy") as a, \
                    xr.open_dataset(tmp_path / "cluster" / name, engine="scipy") as b:
                xr.testing.assert_identical(a.load(), b.load())


def _trial_and_store(path, config):
    """The per-trial Dataset, and the kind of store of the worker that computed it."""
    from distributed import get_worker

    ds = trials._labelled_trial(path, config.preprocess, config.stability, Path(path).parent.name)
    return ds, type(get_worker().data).__name__


def test_local_cluster_matches_in_process(raw, tmp_path):
    """Per-trial Datasets computed on a 2-worker LocalCluster (started by map_items):
    identical to in-process ones, in input order, written byte for byte the same; the
    workers keep data in a plain dict (nothing spilled to disk, so nothing pickled)."""
    config = _short_config()
    files = sorted(raw.glob("S0*/before_*.exp"))[::-1]           # 8 trials, reversed
    on_cluster = parallel.map_items(partial(_trial_and_store, config=config), files,
                                    workers=2)
    assert {store for _, store in on_cluster} == {"dict"}
    for k, (f, (ds, _)) in enumerate(zip(files, on_cluster)):
        assert ds.attrs["condition"] == f.stem                   # input order
        serial = trials._labelled_trial(f, config.preprocess, config.stability, f.parent.name)
        xr.testing.assert_identical(ds, serial)
        write_netcdf(ds, tmp_path / f"cluster{k}.nc")
        write_netcdf(serial, tmp_path / f"serial{k}.nc")
        assert _sha(tmp_path / f"cluster{k}.nc") == _sha(tmp_path / f"serial{k}.nc")


def test_map_items_in_process():
    assert parallel.map_items(abs, [-3, 2, -1], workers=0) == [3, 2, 1]
    assert parallel.map_items(abs, [-3, 2, -1], workers=1, progress=True) == [3, 2, 1]
    assert parallel.map_items(abs, [], workers=2) == []
    with pytest.raises(InputError, match="workers must be"):
        parallel.map_items(abs, [1], workers=-1)


def test_library_error_in_a_worker_is_reraised_unchanged(raw, cluster, tmp_path):
    config = _short_config()
    bad = tmp_path / "S09" / "before_symmetric_free_r1.exp"
    bad.parent.mkdir()
    bad.write_text((raw / "S01" / "before_symmetric_constrained_r1.exp").read_text()[:-300])
    fn = partial(cohort._analyze_one, preprocess=config.preprocess, stability=config.stability)
    with pytest.raises(InputError) as serial:
        fn(bad)
    good = sorted(raw.glob("S01/*.exp"))
    with pytest.raises(InputError) as remote:
        parallel.map_items(fn, [*good, bad], scheduler_address=cluster.scheduler_address)
    assert type(remote.value) is InputError
    assert str(remote.value) == str(serial.value)
    assert (remote.value.problem, remote.value.source, remote.value.where) == \
        (serial.value.problem, serial.value.source, serial.value.where)


def _die(item):
    if item == 1:
        os._exit(3)
    return item


def test_dead_worker_is_a_compute_error(cluster):
    with pytest.raises(ComputeError, match="worker died"):
        parallel.map_items(_die, [0, 1, 2], scheduler_address=cluster.scheduler_address)


def test_unreachable_scheduler_names_the_setting(monkeypatch):
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(InputError, match="compute.scheduler_address or TRUNKDYN_SCHEDULER"):
        parallel.map_items(abs, [1, 2], scheduler_address="tcp://127.0.0.1:9")


def _kernel_route(_):
    """Run λmax once in this process; the C library it used and whether numba was imported."""
    import sys

    import numpy as np

    from trunkdyn.stability import max_lyapunov, native

    t = np.arange(3000) / 150.0
    lam = max_lyapunov(np.sin(2 * np.pi * t / 2.0) + 0.01 * np.sin(7.1 * t), dt_s=1 / 150.0)
    lib = native.native_library()
    return (None if lib is None else lib._name), "numba" in sys.modules, lam.lambda_max


def test_workers_load_the_compiled_kernels_from_the_cache(cluster):
    from trunkdyn.stability import native

    if native.native_library() is None:
        pytest.skip("no C compiler: the workers compile numba's kernels instead")
    here = _kernel_route(None)       # compiles the library if this machine has none
    stats = parallel.map_items(_kernel_route, [0, 1], scheduler_address=cluster.scheduler_address)
    for path, numba_imported, lam in stats:
        assert path == here[0] and not numba_imported and lam == here[2]


def test_scheduler_address_environment_overrides_params():
    assert parallel.scheduler_address(Compute(), environ={}) is None
    given = Compute(scheduler_address="tcp://a:1")
    env = {parallel.ENV_SCHEDULER: "tcp://b:2"}
    assert parallel.scheduler_address(given, environ=env) == "tcp://b:2"
    assert parallel.scheduler_address(given, environ={}) == "tcp://a:1"
    assert parallel.scheduler_address(given, environ={parallel.ENV_SCHEDULER: ""}) == "tcp://a:1"
    with pytest.raises(InputError, match="'compute.workers' must be at least 0"):
        DEFAULTS.updated({"compute": {"workers": -1}})


def test_cli_cohort_on_a_cluster_via_environment(raw, cluster, tmp_path):
    """`trunkdyn cohort` with TRUNKDYN_SCHEDULER: the same JSON and CSV as in-process; the
    progress bar (--progress) goes to stderr, stdout stays JSON."""
    import yaml

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"preprocess": _short_config().preprocess.model_dump()}))
    serial = run_cli("cohort", raw, "--workers", "1", "--params", params,
                     "--out", tmp_path / "serial.csv", "--json")
    assert serial.returncode == 0, serial.stderr
    assert serial.stderr == ""  # not a terminal, no --progress: no bar
    os.environ[parallel.ENV_SCHEDULER] = cluster.scheduler_address
    try:
        remote = run_cli("cohort", raw, "--params", params, "--out", tmp_path / "cluster.csv",
                         "--json", "--progress")
    finally:
        del os.environ[parallel.ENV_SCHEDULER]
    assert remote.returncode == 0, remote.stderr
    assert json.loads(remote.stdout) == json.loads(serial.stdout)
    assert "trials:" in remote.stderr and "/32 " in remote.stderr
    assert _sha(tmp_path / "serial.csv") == _sha(tmp_path / "cluster.csv")


def test_progress_defaults_to_whether_stderr_is_a_terminal():
    class Stream:
        def __init__(self, tty):
            self.tty = tty

        def isatty(self):
            return self.tty

    assert progress.show_progress(None, Stream(True)) is True
    assert progress.show_progress(None, Stream(False)) is False
    assert progress.show_progress(True, Stream(False)) is True     # --progress
    assert progress.show_progress(False, Stream(True)) is False    # --no-progress
