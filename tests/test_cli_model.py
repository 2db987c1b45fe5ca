"""The model commands: rest-lengths, muscle-forces, synth-cycles (JSON contract, bad input)."""

from __future__ import annotations

import json

import pytest
import yaml

from .conftest import ROOT
from .test_cli import _one_line_error

DISCS = ["T12-L1", "L1-L2", "L2-L3", "L3-L4", "L4-L5", "L5-S1"]


def test_rest_lengths_json(cli, tmp_path):
    res = cli("rest-lengths", "--subject", "3", "--json", "--out", tmp_path / "r.json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert list(out["rest_lengths_mm"]) == DISCS
    assert out["standing_compression_N"] == pytest.approx(232.50, rel=1e-3)   # Appendix C
    assert abs(out["standing_shear_N"]) < 0.2
    for disc in DISCS:
        assert abs(out["rest_lengths_mm"][disc] - out["appendix_c"]["rest_lengths_mm"][disc]) < 0.15
    assert json.loads((tmp_path / "r.json").read_text()) == out


@pytest.mark.parametrize("args, text", [
    (["rest-lengths", "--subject", "7"], "unknown subject 7"),
    (["muscle-forces", "--subject", "0"], "unknown subject 0"),
    (["moment-arms", "--subject", "6"], "unknown subject 6"),
    (["muscle-forces", "--subject", "1", "--steps", "1"],
     "parameter 'muscle_forces.n_steps' must be at least 2, got 1 (option --steps)"),
])
def test_model_commands_reject_bad_arguments(cli, args, text):
    _one_line_error(cli(*args), text)


def test_muscle_forces_rejects_bad_angle_files_without_output(cli, tmp_path):
    cases = {
        "missing.csv": ("time_s,trunk_deg\n0,1\n0.1,2\n", "lumbar"),
        "nounits.csv": ("time,trunk,lumbar\n0,1,2\n", "unit"),
        "range.csv": ("time_s,trunk_deg,lumbar_deg\n" + "".join(
            f"{k / 150:.6f},{10 + k * 0.5:.3f},{5 + k * 0.4:.3f}\n" for k in range(300)),
            "outside"),
    }
    for name, (text, message) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        out = tmp_path / f"{name}.nc"
        res = cli("muscle-forces", "--subject", "1", "--angles", path, "--out", out)
        _one_line_error(res, message)
        assert not out.exists()


def test_inconsistent_bounds_name_the_parameter(cli, tmp_path):
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["muscle_forces"]["bounds"]["z_mm_lower"][2] = 25.0
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    out = tmp_path / "x.nc"
    res = cli("muscle-forces", "--subject", "1", "--params", path, "--out", out)
    _one_line_error(res, "'muscle_forces.bounds.z_mm_lower': for L2 the lower bound 25.0 is "
                         "above the upper bound 20.0")
    assert not out.exists()


def test_muscle_forces_json_contract_on_a_short_cycle(cli, tmp_path):
    res = cli("synth-cycles", "--out", tmp_path / "cycles", "--json")
    assert res.returncode == 0, res.stderr
    angles = tmp_path / "cycles" / "sub1_angles.csv"
    assert "SYNTHETIC" in angles.read_text().splitlines()[0] or "synthetic" in angles.read_text()
    runs = []
    for k in (1, 2):                    # the files are the same for the same inputs
        res = cli("muscle-forces", "--subject", "1", "--angles", angles, "--steps", "8",
                  "--scheme", "per-step",
                  "--out", tmp_path / f"s{k}.nc", "--summary", tmp_path / f"s{k}.json",
                  "--json")
        assert res.returncode == 0, res.stderr
        runs.append(json.loads(res.stdout))
    assert (tmp_path / "s1.nc").read_bytes() == (tmp_path / "s2.nc").read_bytes()
    assert (tmp_path / "s1.json").read_bytes() == (tmp_path / "s2.json").read_bytes()
    assert "solve_time_s" not in json.loads((tmp_path / "s1.json").read_text())
    out = runs[0]
    for key in ("max_compression_N", "max_shear_N", "max_activation", "steps", "failed_steps",
                "max_eom_residual", "solve_time_s"):
        assert key in out
    assert out["steps"] == 8 and out["failed_steps"] == []
    assert out["max_eom_residual"] < 1e-6
    assert set(out["max_activation"]) >= {"RA", "ES", "MF", "PS", "QL"}
    assert all(-1e-8 <= v <= 1 + 1e-8 for v in out["max_activation"].values())
    assert out["synthetic"] is True
    assert (tmp_path / "s1.nc").exists()
    assert out["min_tension_N"] >= 0                                 # no muscle pushes
    assert set(out["max_fascicle_activation"]) == set(out["max_activation"])
    for g, a in out["max_activation"].items():                       # a mean ≤ its maximum
        assert a <= out["max_fascicle_activation"][g] + 1e-9
    shares = out["moment_share_peak"]
    assert list(shares) == ["discs", "extensors", "abdominals", "other"]
    assert sum(shares.values()) == pytest.approx(1.0)


def test_moment_arms_json(cli):
    """Per group and level, upright and at peak flexion: the back muscles extend and the
    anterior abdominal wall flexes every level in both postures; peak flexion is > 60°."""
    res = cli("moment-arms", "--subject", "2", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["levels"] == DISCS and out["abdominal_wall"] == "straight"
    assert out["peak_flexion_deg"]["thorax"] > 60
    for posture in ("upright", "peak_flexion"):
        arms = out[posture]
        for g in ("RA", "EO1", "IO1"):
            assert all(v < -0.01 for v in arms[g]["mean_m"].values()), (posture, g)
        for g in ("ES", "MF"):
            assert 0.025 < arms[g]["mean_m"]["L5-S1"] < 0.08, (posture, g)
        assert arms["MF"]["mean_m"]["T12-L1"] is None              # no multifidus crosses
        for g, a in arms.items():
            for d in DISCS:
                if a["mean_m"][d] is not None:
                    assert a["min_m"][d] - 1e-12 <= a["mean_m"][d] <= a["max_m"][d] + 1e-12
