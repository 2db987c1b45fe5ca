"""`trunkdyn angles` and `trunkdyn trial` on recordings from other labs: the agreement with
Vicon's LSpineAngles through the command line, a marker C3D through the whole pipeline, a
walking trial's λmax, and every bad input as one line on stderr, exit 2, no output."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
import yaml

from trunkdyn.cli import main as cli_main
from trunkdyn.config import DEFAULTS, Synth
from trunkdyn.errors import InputError
from trunkdyn.io import write_sensor_export
from trunkdyn.io.c3d import read_c3d
from trunkdyn.trial import analyze_trial, trial_payload

from .conftest import ROOT
from .test_cli import _one_line_error
from .test_segments import _frames_of, _pig_markers, _write_markers, _zero_rate

DATA = ROOT / "tests" / "data"

#: A short-trial setting for the 3.4-s walking trial of tests/data (5 steps): every step
#: kept, 100 samples a step, n = 5, Td = 25 samples (the AMI delay is 24), the curve to
#: 0.5 s and the fit over its first 0.25 s (half a step). Not the dissertation's task.
WALKING = {
    "preprocess": {"keep": 5, "n_samples": 500},
    "stability": {"dt_s": 0.00528, "dim": 5, "delay_samples": 25, "horizon_s": 0.5,
                  "fit_s": [0.0, 0.25], "cycle_period_s": 0.528},
    "sensitivity": {"fit_start_ms": [0], "fit_end_ms": [250], "horizons_s": [0.5]},
}


def _read_csv(path):
    """(the ``#`` comment lines, the table) of an angles CSV."""
    import pandas as pd

    comments = [ln for ln in path.read_text().splitlines() if ln.startswith("#")]
    return comments, pd.read_csv(path, comment="#")


@pytest.mark.parametrize("name", ["gait_small.c3d", "movement_trial.c3d"])
def test_angles_csv_agrees_with_vicon(cli, tmp_path, name):
    out = tmp_path / "angles.csv"
    res = cli("angles", DATA / name, "--out", out, "--json")
    assert res.returncode == 0, res.stderr
    summ = json.loads(res.stdout)
    comments, table = _read_csv(out)
    assert tuple(table.columns) == ("time_s", "flexion_deg", "lateral_bend_deg",
                                    "axial_rotation_deg")
    assert comments and "thorax relative to pelvis" in comments[1]
    c = read_c3d(DATA / name)
    vicon = c.points[:, list(c.point_labels).index("LSpineAngles"), 0]
    assert summ["frames"] == len(table) == vicon.size
    assert summ["labels"]["C7"] == "C7" and summ["frames_trimmed"] == {"start": 0, "end": 0}
    assert summ["rigid_outlier_frames"] == []          # the real walks' markers are rigid
    np.testing.assert_allclose(table["time_s"], (c.first_frame + np.arange(c.points.shape[0]))
                               / c.rate, atol=1e-6)
    flexion = table["flexion_deg"].to_numpy()
    d = flexion - vicon
    r = np.corrcoef(flexion, vicon)[0, 1]
    rms = np.sqrt(np.mean((d - d.mean()) ** 2))
    assert r >= 0.97 and rms <= 0.5 and abs(d.mean()) <= 1.0, (r, rms, d.mean())


def test_trial_on_a_marker_c3d_equals_the_sensor_export(cli, tmp_path):
    """A SYNTHETIC trial written as Plug-in Gait markers on its T10 (thorax) and S1
    (pelvis) frames: `trunkdyn trial` reads the markers, builds the frames and gives the
    λmax of the same trial as a sensor export."""
    from trunkdyn.synth import simulate_trial, trial_rotations

    p = Synth()
    sim = simulate_trial(p, 2, "after", "asymmetric", "free", 1)
    t10, s1 = trial_rotations(p, sim)
    _write_markers(tmp_path / "m.c3d", _pig_markers(t10, s1))
    write_sensor_export(tmp_path / "t.exp", sim["time"], t10, s1)
    a = cli("trial", tmp_path / "m.c3d", "--json")
    assert a.returncode == 0, a.stderr
    ja = json.loads(a.stdout)
    jb = trial_payload(analyze_trial(tmp_path / "t.exp"), DEFAULTS.stability)
    assert ja["recording"]["c3d_content"] == "anatomical markers"
    assert ja["recording"]["thorax_definition"] == "Plug-in Gait (C7, T10, CLAV, STRN)"
    assert ja["cycles_detected"] == jb["cycles_detected"] and ja["cycles_kept"] == 20
    assert ja["lambda_max"] == pytest.approx(jb["lambda_max"], rel=0.01)
    assert ja["neighbours"] == "all" and ja["cycle_period_detected"] is True


def test_walking_trial_gives_a_lambda_with_a_short_trial_setting(cli, tmp_path):
    params = tmp_path / "walking.yaml"
    params.write_text(yaml.safe_dump(WALKING))
    res = cli("trial", DATA / "gait_small.c3d", "--params", params, "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["synthetic"] is False and out["cycles_kept"] == 5
    assert out["cycles_dropped"] == [0, 0]                 # 5 + 5 dropped do not fit
    assert out["cycle_period_s"] == pytest.approx(0.52, abs=0.02)
    assert np.isfinite(out["lambda_max"]) and 0.05 < out["lambda_max"] < 2.0


def test_exp_without_a_rate_line_takes_fs(cli, tmp_path):
    from trunkdyn.synth import simulate_trial, trial_rotations

    p = Synth(fs_hz=120.0, duration_s=60.0)
    sim = simulate_trial(p, 1, "before", "symmetric", "constrained", 1)
    t10, s1 = trial_rotations(p, sim)
    write_sensor_export(tmp_path / "t.exp", sim["time"], t10, s1)          # no rate line
    with pytest.raises(InputError, match=r"give the rate \(trunkdyn trial --fs 120\)"):
        analyze_trial(tmp_path / "t.exp")
    res = cli("trial", tmp_path / "t.exp", "--fs", "120", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["cycles_kept"] == 20


def _gap_file(path):
    thorax, pelvis, _ = _frames_of(n=300)
    m = _pig_markers(thorax, pelvis)
    m["LASI"][100:130] = np.nan                                  # 0.3 s
    _write_markers(path, m)


def _numbered_file(path):
    """Plug-in Gait markers labelled Marker_1..Marker_N, as an Optotrak export labels them."""
    thorax, pelvis, _ = _frames_of(n=300)
    m = _pig_markers(thorax, pelvis)
    _write_markers(path, m, labels={k: f"Marker_{i + 1}" for i, k in enumerate(m)})


def _slow_file(path):
    thorax, pelvis, _ = _frames_of(n=300)
    _write_markers(path, _pig_markers(thorax, pelvis), rate=15.0)


def _rateless_file(path):
    thorax, pelvis, _ = _frames_of(n=300)
    _write_markers(path, _pig_markers(thorax, pelvis), rate=100.0)
    _zero_rate(path)


@pytest.mark.parametrize("command, make, extra, message", [
    ("angles", _numbered_file, (), "pelvis: missing LASI, RASI, SACR"),
    ("trial", None, ("gait_small.c3d", "--markers", "map"), "names 'NOPE' for C7, but the file"),
    ("angles", _gap_file, (), "marker LASI missing in frames 101-130 (30 frames, 0.3 s)"),
    ("trial", None, ("gait_small.c3d",), "found 5 complete movement cycles, need at least 20"),
    ("trial", _rateless_file, (), "gives no sampling rate (POINT:RATE is missing or 0)"),
    ("trial", _slow_file, (), "sampling rate 15 Hz is not above twice the low-pass cut-off"),
])
def test_bad_inputs_are_one_line_exit_2_no_output(capsys, tmp_path, command, make, extra,
                                                  message):
    """The command line's own entry point, in this process (the subprocess runs of the
    command line are in the tests above and in test_cli.py)."""
    if make is not None:
        make(tmp_path / "bad.c3d")
        args = [tmp_path / "bad.c3d"]
    else:
        args = [DATA / extra[0]] + list(extra[1:])
    if "map" in args:
        (tmp_path / "map.yaml").write_text("C7: NOPE\n")
        args[args.index("map")] = tmp_path / "map.yaml"
    out = tmp_path / ("out.csv" if command == "angles" else "out.nc")
    code = cli_main([command, *map(str, args), "--out", str(out)])
    captured = capsys.readouterr()
    res = subprocess.CompletedProcess([], code, captured.out, captured.err)
    _one_line_error(res, message)
    assert res.stderr.startswith(f"trunkdyn {command}: error: ")
    assert "truncated" not in res.stderr and res.stdout == ""
    assert not out.exists() and not list(tmp_path.glob(".out.*"))
