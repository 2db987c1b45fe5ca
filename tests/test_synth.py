"""SYNTHETIC cohort: determinism, labelling, design, ground truth."""

from __future__ import annotations

import hashlib

import numpy as np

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
