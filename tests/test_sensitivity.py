"""trunkdyn.sensitivity: λmax and the fatigue ANOVA for other n, Td and fit windows."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
import yaml

from trunkdyn import sensitivity as sens
from trunkdyn import stability as st
from trunkdyn.config import DEFAULTS, Synth, load_config
from trunkdyn.design import cells as conditions
from trunkdyn.errors import InputError
from trunkdyn.stages.sensitivity import sensitivity as sensitivity_stage
from trunkdyn.stages.trials import trials as trials_stage
from trunkdyn.synth import write_cohort

# A small grid: 4 settings, 3 (n, Td) pairs.
GRID = {"dims": [4, 6], "delays_samples": [20, 30], "fit_start_ms": [0],
        "fit_end_ms": [1000, 1500], "horizons_s": [4.0], "neighbour_pools": ["all"],
        "grid": False}
GRID_CONFIG = DEFAULTS.updated({"sensitivity": GRID}).sensitivity


def _cohort(root, fatigue_effect: float, n_subjects: int, replicates=(1,)):
    """A SYNTHETIC cohort through the pipeline's `trials` stage; returns the trial dir."""
    trials = [c for c in conditions() if c[3] in replicates]
    sp = Synth(fatigue_effect=fatigue_effect)
    write_cohort(root / "raw", sp, subjects=range(1, n_subjects + 1), trials=trials)
    for s in range(1, n_subjects + 1):
        for f, t, p in sorted({c[:3] for c in trials}):
            trials_stage(root / "raw", f"S{s:02d}", f"{f}_{t}_{p}", root / "trials", DEFAULTS)
    return root / "trials"


@pytest.fixture(scope="module")
def cohorts(tmp_path_factory):
    """Four SYNTHETIC subjects, one replicate, fatigue effect 0.6 and 0 (same seed)."""
    out = {}
    for eff in (0.6, 0.0):
        out[eff] = _cohort(tmp_path_factory.mktemp(f"fatigue{eff}"), eff, 4)
    return out


@pytest.fixture(scope="module")
def results(cohorts):
    stab = DEFAULTS.stability
    return {eff: sens.sensitivity(sens.read_trials(d), GRID_CONFIG, stab)
            for eff, d in cohorts.items()}


def test_settings_default_first_and_unique():
    s = sens.settings(GRID_CONFIG, DEFAULTS.stability)
    assert s[0] == sens.Setting(6, 30, 0.0, 1.5, 4.0, "all")
    assert len(s) == len(set(s)) == 4
    full = sens.settings(DEFAULTS.sensitivity, DEFAULTS.stability)
    assert full[0] == s[0]
    # one-at-a-time (6 + 6 + 3 + 5, 4 horizons x 2 pools; the default counted once) and
    # the 6 x 6 grid
    assert len(full) == 1 + 5 + 5 + 2 + 4 + (8 - 1) + (36 - 11)
    horizons = [x for x in full if (x.dim, x.delay, x.fit_start_s, x.fit_end_s) == (6, 30, 0, 1.5)]
    assert sorted((x.neighbours, x.horizon_s) for x in horizons) == [
        (nb, h) for nb in ("all", "followable") for h in (1.5, 2.0, 4.0, 6.0)]


def test_default_setting_reproduces_the_pipeline(results, cohorts):
    ds = results[0.6]
    assert ds.attrs["default_matches_pipeline"] == 1
    stored = ds["stored_lambda_max"].values
    assert np.isfinite(stored).sum() == 4 * 8
    assert np.array_equal(ds["lambda_max"].sel(setting=0).values, stored)  # exactly
    # the other settings equal max_lyapunov run on the stored series with those values
    one = sens.read_trials(cohorts[0.6])[5]
    sel = dict(subject=one["subject"], fatigue=one["fatigue"], task=one["task"],
               pelvis=one["pelvis"], replicate=one["replicate"])
    for k in ds["setting"].values:
        s = ds.sel(setting=k)
        ref = st.max_lyapunov(one["x"], dt_s=one["dt"], dim=int(s["dim"]),
                              delay_samples=int(s["delay_samples"]), theiler_samples=one["theiler"],
                              fit_s=(float(s["fit_start_s"]), float(s["fit_end_s"])),
                              horizon_s=float(s["horizon_s"]),
                              neighbours=str(s["neighbours"].values))
        assert float(ds["lambda_max"].sel(setting=k, **sel)) == ref.lambda_max


def test_fatigue_effect_moves_the_conclusion_the_right_way(results):
    """Same seed, only the generating fatigue effect differs: with 0.6 λmax rises after
    fatigue at every setting and F is larger than with 0; with 0 nothing is significant."""
    on, off = (sens.summarize(results[e])["per_setting"] for e in (0.6, 0.0))
    for a, b in zip(on, off):
        assert a["label"] == b["label"]
        assert a["mean_after"] > a["mean_before"], a
        assert a["fatigue_F"] > b["fatigue_F"], (a, b)
        assert (a["mean_after"] - a["mean_before"]) > (b["mean_after"] - b["mean_before"])
        assert b["fatigue_p"] > 0.05 and not b["survives"], b
    assert sens.summarize(results[0.0])["fatigue_survives"] == 0


@pytest.mark.slow
def test_fatigue_effect_full_cohort(tmp_path):
    """Ten subjects: the effect is significant at every setting with 0.6, at none with 0."""
    for eff, expect in ((0.6, True), (0.0, False)):
        d = _cohort(tmp_path / str(eff), eff, 10)
        summ = sens.summarize(sens.sensitivity(sens.read_trials(d), GRID_CONFIG,
                                               DEFAULTS.stability))
        assert all(r["survives"] is expect for r in summ["per_setting"]), summ


@pytest.mark.parametrize("key, value, match", [
    ("dims", [1, 6], "sensitivity.dims"),
    ("delays_samples", [-5, 30], "sensitivity.delays_samples"),
    ("delays_samples", [0], "sensitivity.delays_samples"),
    ("fit_end_ms", [1500, 5000], "sensitivity.fit_end_ms"),
    ("fit_end_ms", [0], "sensitivity.fit_end_ms"),
    ("fit_start_ms", [-100], "sensitivity.fit_start_ms"),
    ("fit_start_ms", [2000], "sensitivity.fit_start_ms"),
])
def test_bad_grid_names_the_key(key, value, match):
    with pytest.raises(InputError, match=match.replace(".", r"\.")):
        DEFAULTS.updated({"sensitivity": {**GRID, key: value}})


def test_bad_grid_from_params_yaml(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({"sensitivity": {"dims": [6, 2.5]}}))
    with pytest.raises(InputError, match=r"sensitivity\.dims"):
        load_config(path)
    path.write_text(yaml.safe_dump({"sensitivity": {"fit_end_ms": [4500]}}))
    with pytest.raises(InputError, match=r"sensitivity\.fit_end_ms"):
        sensitivity_stage(tmp_path / "none", tmp_path / "o.nc", None, load_config(path))
    assert not (tmp_path / "o.nc").exists()


def test_horizon_moves_lambda_only_with_the_followable_pool(cohorts):
    """Horizons 1.5-6 s at the default fit window (the settings the stage adds): with every
    vector as a neighbour λmax of a trial is the same at every horizon (≤ 1e-9 relative);
    with the followable vectors only (the former default, nolds' pool) it moves."""
    grid = DEFAULTS.updated({"sensitivity": {**GRID, "dims": [6], "delays_samples": [30],
                                             "fit_end_ms": [1500],
                                             "horizons_s": [1.5, 2.0, 4.0, 6.0],
                                             "neighbour_pools": ["all", "followable"]}})
    settings = sens.settings(grid.sensitivity, grid.stability)
    assert [(s.neighbours, s.horizon_s) for s in settings] == [
        ("all", 4.0), ("all", 1.5), ("all", 2.0), ("all", 6.0),
        ("followable", 1.5), ("followable", 2.0), ("followable", 4.0), ("followable", 6.0)]
    for trial in sens.read_trials(cohorts[0.6])[:3]:
        lam = sens.trial_lambdas(trial["x"], settings, theiler_samples=trial["theiler"],
                                 dt_s=trial["dt"])
        every, followable = lam[:4], lam[4:]
        assert np.abs(every - every[0]).max() <= 1e-9 * abs(every[0]), every
        assert np.abs(followable - followable[2]).max() > 1e-3 * abs(followable[2]), followable
        assert lam[0] == trial["stored_lambda_max"]          # the pipeline's default


def test_one_at_a_time_and_tables(results):
    ds = results[0.6]
    fam = sens.one_at_a_time(ds, "fit_end_s")
    assert list(fam["fit_end_s"].values) == [1.0, 1.5]
    assert set(fam["dim"].values) == {6} and set(fam["delay_samples"].values) == {30}
    grid = sens.grid_table(ds, "F")
    assert grid.loc[6, 30] == pytest.approx(float(ds["F"].sel(setting=0, effect="fatigue")))
    assert np.isnan(grid.loc[4, 20])                     # not in the one-at-a-time grid
    table = sens.fatigue_table(ds)
    assert len(table) == 4 and table["default"].sum() == 1


def test_cli_writes_dataset_and_summary(cli, cohorts, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({
        "cohort": {"subjects": ["S01", "S02", "S03", "S04"]}, "sensitivity": GRID}))
    out, summ = tmp_path / "s.nc", tmp_path / "s.json"
    r = cli("sensitivity", "--trials", cohorts[0.6], "--out", out, "--summary", summ,
            "--params", params, "--json")
    assert r.returncode == 0, r.stderr
    printed = json.loads(r.stdout)
    assert printed == json.loads(summ.read_text())
    assert printed["synthetic"] is True and printed["settings"] == 4
    assert printed["default_matches_pipeline"] is True
    with xr.open_dataset(out, engine="scipy") as ds:
        assert "SYNTHETIC" in ds.attrs["note"]
        assert ds["lambda_max"].dims == ("setting", "subject", "fatigue", "task", "pelvis",
                                         "replicate")
    first = out.read_bytes()
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"cohort": {"subjects": ["S01", "S02", "S03", "S04"]},
                                   "sensitivity": {**GRID, "dims": [1]}}))
    r = cli("sensitivity", "--trials", cohorts[0.6], "--out", tmp_path / "b.nc", "--params",
            bad)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "sensitivity.dims" in r.stderr
    assert not (tmp_path / "b.nc").exists()
    again = tmp_path / "again.nc"                                  # identical rerun
    sensitivity_stage(cohorts[0.6], again, None, load_config(params))
    assert again.read_bytes() == first
