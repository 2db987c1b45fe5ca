"""A model subject from its anthropometry (trunkdyn.model.anthropometry.scaled_subject,
the subject file, `trunkdyn muscle-forces --mass-kg/--height-m/--subject-file`): Table 6.1's
subjects recovered from their own mass and torso length, de Leva's statures, the model of
such a subject beside the preset's, and bad descriptions."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from trunkdyn.cli import main as cli_main
from trunkdyn.errors import InputError
from trunkdyn.model import anthropometry as an

from .test_cli import _one_line_error


@pytest.mark.parametrize("sid", an.SUBJECT_IDS)
def test_table_6_1_subjects_follow_the_scaling_rule(sid):
    """From its body mass and torso length each subject's masses come back to the table's
    rounding; the lengths to the spread of the table's own proportions (subject 4's thorax
    is 7 % longer than the rule, the others' lengths within 5 %)."""
    t = an.subject(sid)
    s = an.scaled_subject(t.total_mass_kg, torso_length_m=t.torso_length_m)
    np.testing.assert_allclose(s.mass, t.mass, rtol=5e-4)
    assert s.id == an.CUSTOM_ID and an.preset_id(s) is None and an.preset_id(t) == sid
    tol = np.array([0.08 if sid == 4 else 0.01] + [0.05] * 5)
    assert np.all(np.abs(s.height / t.height - 1) <= tol)
    assert s.inertia[0] == pytest.approx(t.inertia[0], rel=0.2)


def test_subject_1_is_recovered_exactly_and_the_rule_is_the_tables():
    t = an.subject(1)
    s = an.scaled_subject(t.total_mass_kg, torso_length_m=t.torso_length_m)
    np.testing.assert_allclose(s.height, t.height, rtol=2e-3)
    r = an.table_proportions()
    assert r["thorax_mass"] == pytest.approx(16.70 / 59.87, abs=2e-4)
    assert r["lumbar_mass"] == pytest.approx(8.32 / 59.87, abs=2e-4)


@pytest.mark.parametrize("sex, ratio", [("male", 0.6033 / 1.741), ("female", 0.6148 / 1.735)])
def test_the_torso_length_from_stature_is_de_levas(sex, ratio):
    s = an.scaled_subject(81.7, 1.73, sex=sex)
    assert s.torso_length_m == pytest.approx(1.73 * ratio)
    assert s.total_mass_kg == 81.7 and s.mass.sum() == pytest.approx(81.7 * 0.418, rel=2e-3)


@pytest.mark.parametrize("kwargs, message", [
    ({"mass_kg": 600, "height_m": 1.7}, "body mass must be 30-250 kg"),
    ({"mass_kg": 70}, "needs its height"),
    ({"mass_kg": 70, "height_m": 170}, "height must be 1.2-2.3 m"),
    ({"mass_kg": 70, "height_m": 1.7, "sex": "x"}, "sex must be male or female"),
    ({"mass_kg": 70, "torso_length_m": 5.0}, "torso length must be 0.3-0.9 m"),
])
def test_bad_anthropometry_is_an_input_error(kwargs, message):
    with pytest.raises(InputError, match=message):
        an.scaled_subject(**kwargs)


def test_the_setup_of_a_scaled_subject_is_the_presets():
    """The whole model of subject 1 made from its anthropometry — rest lengths at the
    cycle's start, muscle paths and strengths on MyoTorso — equals the preset's to the
    table's rounding of the masses."""
    from trunkdyn.optimize import assembly

    kin = assembly.cycle_kinematics(1, 60)
    preset = assembly.setup_for(1, kin=kin)
    t = an.subject(1)
    own = assembly.setup_for(an.scaled_subject(t.total_mass_kg, torso_length_m=t.torso_length_m),
                             kin=kin)
    assert assembly.rest_posture(own.subject) == "cycle_start" == assembly.rest_posture(1)
    np.testing.assert_allclose(own.rest, preset.rest, rtol=1e-3, atol=1e-7)
    np.testing.assert_allclose(own.rest_length_m, preset.rest_length_m, rtol=1e-3)
    np.testing.assert_allclose(own.f_max_N, preset.f_max_N, rtol=1e-12)
    heavier = assembly.setup_for(an.scaled_subject(90.0, torso_length_m=t.torso_length_m),
                                 kin=kin)
    assert heavier.subject.mass[0] > 1.4 * preset.subject.mass[0]


def _cli(capsys, *args):
    code = cli_main(["muscle-forces", *map(str, args)])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess([], code, cap.out, cap.err)


@pytest.fixture(scope="module")
def angle_file(tmp_path_factory):
    from trunkdyn.io.angles import write_angle_file
    from trunkdyn.synth.cycles import synthetic_cycle

    path = tmp_path_factory.mktemp("angles") / "cycle.csv"
    write_angle_file(synthetic_cycle(1), path)
    return path


def test_muscle_forces_of_a_subject_file(capsys, tmp_path, angle_file):
    (tmp_path / "subject.yaml").write_text("mass_kg: 59.87\nheight_m: 1.503\nsex: male\n")
    res = _cli(capsys, "--subject-file", tmp_path / "subject.yaml", "--angles", angle_file,
               "--steps", "12", "--json")
    assert res.returncode == 0, res.stderr
    summ = json.loads(res.stdout)
    assert summ["subject"] == an.CUSTOM_ID and summ["steps"] == 12
    assert summ["anthropometry"]["total_mass_kg"] == 59.87
    assert summ["anthropometry"]["sex"] == "male"
    assert summ["anthropometry"]["torso_length_m"] == pytest.approx(1.503 * 0.6033 / 1.741)
    assert summ["ipopt_status"] == "Solve_Succeeded" and summ["synthetic"] is True


@pytest.mark.parametrize("args, message", [
    (("--mass-kg", 60, "--height-m", 1.6), "has no SYNTHETIC cycle of its own"),
    (("--subject", 1, "--height-m", 1.6), "--height-m: for a subject of its own"),
    (("--mass-kg", 600, "--height-m", 1.6, "--angles", "A"), "body mass must be 30-250 kg"),
    (("--subject-file", "S", "--angles", "A"), "unknown key(s) mass;"),
    (("--subject-file", "S", "--sex", "male", "--angles", "A"), "leave out --mass-kg"),
])
def test_bad_subjects_exit_2_with_one_line(capsys, tmp_path, angle_file, args, message):
    (tmp_path / "s.yaml").write_text("mass: 60\n")
    args = [tmp_path / "s.yaml" if a == "S" else angle_file if a == "A" else a for a in args]
    _one_line_error(_cli(capsys, *args), message)


@pytest.mark.slow
def test_a_scaled_subject_solves_to_the_presets_cycle(capsys, angle_file):
    """The whole cycle of subject 1 from its anthropometry against the preset: the same
    optimum and loads to 0.1 % (the masses differ by the table's rounding)."""
    out = []
    for args in (("--subject", 1), ("--mass-kg", 59.87, "--torso-length-m", 0.5207)):
        res = _cli(capsys, *args, "--angles", angle_file, "--json")
        assert res.returncode == 0, res.stderr
        out.append(json.loads(res.stdout))
    for key in ("objective_W", "max_compression_N", "max_shear_N"):
        assert out[1][key] == pytest.approx(out[0][key], rel=1e-3)
