"""The lift's stages and chapter (notebook 08): the shared stoop lift through the model of a
measured movement, beside the top-down estimate; the load taken at a time; the drive's rest
posture; the literature band; the animation."""

from __future__ import annotations


import numpy as np
import pytest

from .conftest import LIFT, ROOT, STANDING
from trunkdyn.config import DEFAULTS
from trunkdyn.errors import InputError


# ---- the stages ---------------------------------------------------------------------------

def test_the_lift_meets_the_chapter_criteria(tiny_lift):
    """At 6 steps the shared lift solves at every step with the model of a measured movement;
    its peak net L5/S1 moment is within ±15 % of the top-down estimate, the reserves carry
    ≤ 5 % of it and the compression lies in the band of stoop-lift studies (the chapter's
    criteria, at a third of the chapter's resolution)."""
    from trunkdyn.report import lift as rl

    d = tiny_lift["dir"]
    assert sorted(p.name for p in d.iterdir()) == ["drive.csv", "model.json", "model.nc",
                                                    "top_down.csv", "top_down.json"]
    lift = rl.read_lift(d)
    s = lift["summary"]
    assert "solve_time_s" not in s and s["steps"] == 6
    assert s["synthetic"] is False and s["failed_steps"] == []
    assert s["ipopt_status"] == "Solve_Succeeded" and s["moving_pelvis"] is True
    assert s["load_from_s"] == DEFAULTS.lift.load_from_s == lift["top_down_summary"]["load_from_s"]
    assert lift["ds"].attrs["rest_posture"] == "standing"            # the rule,
    assert lift["ds"].attrs["rest_posture_at"] == "upright"          # for a moving pelvis
    comp = rl.comparison(lift)
    assert abs(comp["peak_ratio"] - 1) <= 0.15
    assert s["reserve_share_peak"] <= 0.05
    low, high = rl.compression_band()
    assert low <= s["max_compression_N"] <= high
    # the deepest flexion is searched before the box is taken
    fr = s["flexion_relaxation"]
    assert fr["time_s"] < s["load_from_s"] and 25.0 < fr["lumbar_flexion_deg"] < 40.0
    assert 0.0 <= fr["extensor_activation"] <= fr["extensor_activation_peak"] <= 1.0


def test_the_lift_gives_the_same_bytes_again(tiny_lift, tmp_path):
    from trunkdyn.model.anthropometry import scaled_subject
    from trunkdyn.stages.muscle_forces import muscle_forces

    lf = DEFAULTS.lift
    muscle_forces(scaled_subject(lf.mass_kg, lf.height_m, sex=lf.sex),
                  tiny_lift["config"].for_recordings(), drive=tiny_lift["dir"] / "drive.csv",
                  load_kg=lf.load_kg, load_from_s=lf.load_from_s, out=tmp_path / "model.nc",
                  summary=tmp_path / "model.json")
    for name in ("model.json", "model.nc"):
        assert (tmp_path / name).read_bytes() == (tiny_lift["dir"] / name).read_bytes(), name


def test_the_net_moment_series_peaks_at_the_summary_peak(tiny_lift):
    """The report's per-step net moment peaks where and as the summary says."""
    from trunkdyn.report import lift as rl

    lift = rl.read_lift(tiny_lift["dir"])
    series = rl.l5s1_series(lift["ds"])
    summ = lift["summary"]
    assert series["net"].max() == pytest.approx(summ["peak_l5s1_moment_Nm"], rel=1e-12)
    assert series["net"].idxmax() == pytest.approx(summ["peak_l5s1_moment_time_s"])
    # the top-down file is the estimate its summary's peak is taken from
    td = lift["top_down"]
    assert td["moment_N_m"].max() == pytest.approx(
        lift["top_down_summary"]["peak_l5s1_moment_Nm"], abs=1e-6)


# ---- the load taken at a time -------------------------------------------------------------

def test_the_hands_carry_nothing_before_they_take_the_load():
    """Before load_from_s the hands' force is zero; from it on it is the box's weight and
    inertia, the same as a load held throughout (the same drive and steps)."""
    from trunkdyn.drive import drive_of
    from trunkdyn.model.motion import resample_drive

    drive = drive_of(LIFT, standing=STANDING)
    whole = resample_drive(drive, 12, load_kg=15.0)
    taken = resample_drive(drive, 12, load_kg=15.0, load_from_s=2.14)
    t = taken["time"].values
    f_taken = taken["hand_load"].sel(hand_dof=["F_y", "F_z"]).values
    f_whole = whole["hand_load"].sel(hand_dof=["F_y", "F_z"]).values
    assert np.all(f_taken[t < 2.14] == 0.0) and (t < 2.14).sum() >= 5
    np.testing.assert_array_equal(f_taken[t >= 2.14], f_whole[t >= 2.14])
    assert taken.attrs["load_from_s"] == 2.14
    with pytest.raises(InputError, match="outside the movement"):
        resample_drive(drive, 12, load_kg=15.0, load_from_s=9.0)
    with pytest.raises(InputError, match="needs a load"):
        resample_drive(drive, 12, load_from_s=2.0)


def test_the_top_down_load_starts_at_its_time():
    """The top-down moment with the load taken at t equals the no-load moment before t and
    the whole-recording load's after it."""
    from trunkdyn.io import read_c3d
    from trunkdyn.topdown import top_down

    content = read_c3d(LIFT)
    held = top_down(content, mass_kg=81.7, load_kg=15.0)
    taken = top_down(content, mass_kg=81.7, load_kg=15.0, load_from_s=2.14)
    before = taken.time_s < 2.14
    np.testing.assert_array_equal(taken.moment_N_m[before], held.moment_without_load_N_m[before])
    np.testing.assert_array_equal(taken.moment_N_m[~before], held.moment_N_m[~before])
    with pytest.raises(InputError, match="a time to take the load"):
        top_down(content, mass_kg=81.7, load_from_s=1.0)


def test_a_subjects_table_may_give_the_time_the_load_is_taken(tmp_path):
    from trunkdyn.io.subject_file import read_subjects_table

    path = tmp_path / "subjects.csv"
    path.write_text("file,mass_kg,height_m,load_kg,load_from_s\na.c3d,80,1.8,15,2.1\n"
                    "b.c3d,70,1.7,,\n")
    a, b = read_subjects_table(path)
    assert (a["load_kg"], a["load_from_s"]) == (15.0, 2.1)
    assert (b["load_kg"], b["load_from_s"]) == (0.0, None)
    path.write_text("file,mass_kg,height_m,load_from_s\na.c3d,80,1.8,soon\n")
    with pytest.raises(InputError, match="load_from_s 'soon' is not a number"):
        read_subjects_table(path)


# ---- the model of a measured movement ---------------------------------------------------------

def test_for_recordings_replaces_the_study_fields_with_the_recordings_section():
    c = DEFAULTS.updated({"recordings": {"stress_Pa": 7.5e5, "n_steps": 9}}).for_recordings()
    assert (c.model.profile, c.model.hill.stress_Pa, c.muscle_forces.n_steps) == (
        "anatomical", 7.5e5, 9)
    r = c.resolved().model
    assert r.sacral_slope_deg == 0.0 and r.passive_tissues and r.head_arms
    assert DEFAULTS.model.hill.stress_Pa == 4.6e5          # Chapter 6 keeps eq. 5.10's


def test_the_command_line_overrides_the_recordings_model():
    """muscle-forces on a recording takes params recordings, and --profile or --steps given
    on the command line win over it."""
    import argparse

    from trunkdyn.cli.options import config_for

    args = argparse.Namespace(params=None, profile="dissertation", steps=None)
    fields = {"profile": ("model", "profile"), "steps": ("muscle_forces", "n_steps")}
    c = config_for(args, fields, prepare=lambda c: c.for_recordings())
    assert (c.model.profile, c.model.hill.stress_Pa, c.muscle_forces.n_steps) == (
        "dissertation", 1.0e6, DEFAULTS.recordings.n_steps)
    args.profile, args.steps = None, 7
    c = config_for(args, fields, prepare=lambda c: c.for_recordings())
    assert (c.model.profile, c.muscle_forces.n_steps) == ("anatomical", 7)


def test_one_rest_posture_rule_for_every_subject():
    """The standing rule unloads the disc springs where a drive's angles are zero (its
    standing trial) and at an angle file's first posture, for a Table 6.1 subject as for
    one of its own; another rule is taken as it is."""
    from trunkdyn.model import anthropometry as an
    from trunkdyn.optimize import assembly

    from trunkdyn.model import geometry as geo
    from trunkdyn.model.statics import rest_lengths

    own = an.scaled_subject(81.7, 1.73)
    assert DEFAULTS.model.rest_posture == "standing"
    assert assembly.rest_posture(own, moving=True) == "upright"
    upright = DEFAULTS.model.updated({"rest_posture": "upright"}, where="model")
    assert assembly.rest_posture(2, upright) == "upright" == assembly.rest_posture(own, upright)
    # every Table 6.1 subject's disc springs are unloaded at its closed cycle's start (its
    # last step), subject 2 as the others (it rested upright under the per-subject rule)
    for sid in (1, 2, 3, 4, 5):
        kin = assembly.cycle_kinematics(sid, 12)
        setup = assembly.setup_for(sid, DEFAULTS.model, kin)
        q0 = geo.standing_q(setup.subject.disc_height)
        q0[0::3] = kin["theta"].values[-1]
        np.testing.assert_allclose(setup.rest, rest_lengths(
            setup.subject, DEFAULTS.model.discs, DEFAULTS.model.gravity_m_s2, q_standing=q0),
            rtol=1e-12, err_msg=f"subject {sid}")


# ---- the chapter's references -------------------------------------------------------------

def test_the_compression_band_comes_from_the_literature_rows():
    from trunkdyn.report import lift as rl

    rows = rl.anchors()
    low, high = rl.compression_band(rows)
    assert low == rows["arjmand2006_flexion40"]["value"]
    w = rows["kingma2006_stoop_wide"]
    assert high == w["value"] + w["sd"]
    rows["extra"] = {**w, "value": 9000.0, "sd": float("nan")}
    assert rl.compression_band(rows)[1] == 9000.0


def test_the_key_table_judges_each_figure(tiny_lift):
    from trunkdyn.report import lift as rl

    lift = rl.read_lift(tiny_lift["dir"])
    summ, comp = dict(lift["summary"]), rl.comparison(lift)
    assert rl.key_table(summ, comp)["met"].dropna().all()
    summ.update(max_compression_N=1.0e4, reserve_share_peak=0.2)
    comp["peak_ratio"] = 1.3
    assert not rl.key_table(summ, comp)["met"].dropna().any()


def test_before_the_box_the_net_moment_is_newton_eulers_demand(tiny_lift):
    """Before the hands take the box, what muscles, passive tissues, disc and reserve supply
    about L5/S1 equals the moment of gravity and inertia of the model's bodies above it on
    the moving pelvis, by the Newton-Euler recursion (independent of the Lagrange
    equations), plus that of head and arms, which move as their markers say and press on
    the thorax (``thorax_load``: their force at a point of its line of action)."""
    from trunkdyn.model import geometry as geo
    from trunkdyn.model.newton_euler import level_demand
    from trunkdyn.optimize.starts import kinematics_arrays
    from trunkdyn.report import lift as rl

    setup, ds, _, kin = _lift_setup(tiny_lift, with_kin=True)
    series = rl.l5s1_series(ds)
    th, thd, thdd = kinematics_arrays(kin)
    before = np.flatnonzero(ds["time"].values < DEFAULTS.lift.load_from_s)
    assert before.size >= 3
    for t in before:
        q, qd, qdd = np.zeros(geo.N_DOF), np.zeros(geo.N_DOF), np.zeros(geo.N_DOF)
        for b, body in enumerate(ds["body"].values):
            q[3 * b:3 * b + 3] = (th[t, b], float(ds["y_m"].sel(body=body)[t]),
                                  float(ds["z_m"].sel(body=body)[t]))
            qd[3 * b:3 * b + 3] = (thd[t, b], float(ds["y_dot_m_s"].sel(body=body)[t]),
                                   float(ds["z_dot_m_s"].sel(body=body)[t]))
            qdd[3 * b:3 * b + 3] = (thdd[t, b], float(ds["y_ddot_m_s2"].sel(body=body)[t]),
                                    float(ds["z_ddot_m_s2"].sel(body=body)[t]))
        demand = level_demand(setup.subject, q, qd, qdd, gravity=setup.gravity,
                              base=ds["pelvis_motion"].values[t])
        py, pz, fy, fz = ds["thorax_load"].values[t]
        oy, oz = float(ds["y_m"].sel(body="L5")[t]), float(ds["z_m"].sel(body="L5")[t])
        head_arms = (pz - oz) * fy - (py - oy) * fz
        assert head_arms > 5.0                          # in front of L5/S1 in the stoop
        assert series["net"].iloc[t] == pytest.approx(demand + head_arms, rel=1e-6,
                                                      abs=1e-6), t


def _lift_setup(tiny_lift, with_kin=False):
    from trunkdyn.model.anthropometry import scaled_subject
    from trunkdyn.optimize.assembly import cycle_kinematics, prescribed_head_arms, setup_for
    from trunkdyn.report import lift as rl

    lift = rl.read_lift(tiny_lift["dir"])
    ds, drive = lift["ds"], lift["drive"]
    subject = scaled_subject(81.7, 1.73)
    moved = prescribed_head_arms(subject, drive)           # as the stage: from the markers
    assert moved is not None and ds.attrs["head_arms"] == "prescribed motion from the drive"
    kin = cycle_kinematics(subject, ds.sizes["time"], drive=drive, load_kg=15.0,
                           load_from_s=2.14, head_arms_kg=moved)
    model = tiny_lift["config"].for_recordings().updated(
        {"model": {"head_arms": False, "anatomical": {"head_arms": False}}}).resolved().model
    out = (setup_for(subject, model, kin), ds, drive)
    return out + (kin,) if with_kin else out


def test_lift_frames_put_the_model_on_the_drive(tiny_lift):
    """The drawn spine starts at the drive's lumbar joint centre, and the distance from it
    to L5's origin is that of L5's translation in the pelvis frame (a rotation keeps it)."""
    from trunkdyn.report import lift as rl

    setup, ds, drive = _lift_setup(tiny_lift)
    fr = rl.lift_frames(setup, ds, drive)
    t = ds["time"].values
    for k in range(t.size):
        ljc = [np.interp(t[k], drive["time"].values, drive[c].values)
               for c in ("pelvis_y", "pelvis_z")]
        np.testing.assert_allclose(fr["spine"][k][0], ljc, atol=1e-12)
        l5 = np.hypot(ds["y_m"].sel(body="L5").values[k], ds["z_m"].sel(body="L5").values[k])
        assert np.linalg.norm(fr["spine"][k][1] - fr["spine"][k][0]) == pytest.approx(l5)
    assert len(fr["muscles"][0]) == ds.sizes["muscle"]


def test_the_animation_is_the_same_html_each_time(tiny_lift):
    """matplotlib's player gets a random element id per call; animation_html replaces it by
    a digest, so two renderings of the same animation are the same text."""
    import matplotlib

    matplotlib.use("Agg")
    from trunkdyn.notebooks.figures import animation_html
    from trunkdyn.report import lift as rl

    setup, ds, drive = _lift_setup(tiny_lift)
    one, two = (rl.animate_lift(setup, ds, drive, 2.14) for _ in range(2))
    assert one.to_jshtml() != two.to_jshtml()                # matplotlib's own: random ids
    a, b = animation_html(one), animation_html(two)
    assert a == b and a.count("data:image/png;base64") == ds.sizes["time"]
    # offline: matplotlib's player loads Font Awesome from a CDN, this one nothing
    assert "https://" in one.to_jshtml() and "://" not in a and 'class="fa ' not in a


# ---- the chapter --------------------------------------------------------------------------

def test_notebook_08_on_the_tiny_lift(tiny_lift, tmp_path):
    from .conftest import notebook_outputs
    from trunkdyn.notebooks.execute import run_notebook

    nb = run_notebook(ROOT / "notebooks" / "08_real_lift.ipynb", tmp_path / "08.ipynb",
                      parameters={"lift_dir": str(tiny_lift["dir"]),
                                  "params_path": str(ROOT / "params.yaml")})
    _, images = notebook_outputs(nb)
    assert images == 4
    md = "".join(o["data"]["text/markdown"] for c in nb.cells for o in c.get("outputs", [])
                 if "text/markdown" in o.get("data", {}))
    html = [o["data"]["text/html"] for c in nb.cells for o in c.get("outputs", [])
            if "_anim_img" in o.get("data", {}).get("text/html", "")]
    assert len(html) == 1 and "Figure 8.E (compendium; not in the dissertation)" in md
    assert "short of the 84–89 %" in md and "SYNTHETIC" not in md


def test_head_and_arms_are_moved_joined_or_left_out_as_asked():
    """On a drive with their centres of mass head and arms move as bodies of prescribed
    motion; ``head_arms=False`` leaves them out, under the recordings' anatomical profile
    too (whose own field would otherwise put them back on the thorax)."""
    from trunkdyn.drive import recording_drive
    from trunkdyn.io import read_c3d
    from trunkdyn.model.anthropometry import scaled_subject
    from trunkdyn.stages.muscle_forces import muscle_forces

    drive = recording_drive(read_c3d(LIFT))
    config = DEFAULTS.for_recordings().updated({"muscle_forces": {"n_steps": 4}})
    subject = scaled_subject(81.7, 1.73)
    moved, _ = muscle_forces(subject, config, drive=drive)
    bare, _ = muscle_forces(subject, config, drive=drive, head_arms=False)
    assert moved.attrs["head_arms"] == "prescribed motion from the drive"
    assert bare.attrs["head_arms"] == "none" and "thorax_load" not in bare
    assert float(abs(moved["eom_residual"]).max()) < 1e-6
    # (that they are not joined to the thorax as well: the Newton-Euler test above)
    w = moved["thorax_load"].sel(hand_dof=["F_y", "F_z"]).values
    weight = 0.161 * 81.7 * 9.81                       # head and arms, Dumas & Wojtusch
    assert np.all(np.hypot(w[:, 0], w[:, 1]) > 0.9 * weight)
    # a subject scaled as female moves the female table's head and arms (0.151 of the
    # body mass against 0.161) unless told otherwise
    from trunkdyn.optimize.assembly import cycle_kinematics, prescribed_head_arms

    her = scaled_subject(81.7, 1.73, sex="female")
    female, _ = muscle_forces(her, config, drive=drive)
    load = {sex: cycle_kinematics(her, 4, None, drive, head_arms_kg=prescribed_head_arms(
        her, drive, sex))["thorax_load"].sel(hand_dof=["F_y", "F_z"]).values
        for sex in ("female", "male")}
    got = female["thorax_load"].sel(hand_dof=["F_y", "F_z"]).values
    np.testing.assert_allclose(got, load["female"], rtol=1e-12)
    assert np.abs(got - load["male"]).max() > 0.02 * weight
    # left out, the net L5/S1 moment lacks their weight's moment in the stoop (they hang
    # 0.4-0.6 m in front of the joint there): 55-66 N·m at the first three of four steps
    from trunkdyn.optimize.results import l5s1_balance

    def net(ds):
        return np.array([l5s1_balance(ds, t)["demand_N_m"]
                         + float(ds["reserve_torque_N_m"].sel(disc="L5-S1")[t])
                         for t in range(ds.sizes["time"])])

    lack = (net(moved) - net(bare))[:3]
    assert np.all(lack > 0.3 * weight) and np.all(lack < 0.7 * weight)


def test_an_open_record_rests_at_its_first_sample():
    """The standing rule on an open angle record (not a closed cycle) unloads the disc
    springs at the record's first sample, not at its last step: the setup's rest lengths
    are statics' at that posture (model.statics.rest_lengths, eqs. 5.7-5.9)."""
    from trunkdyn.model import geometry as geo
    from trunkdyn.model.motion import vertebral_angles
    from trunkdyn.model.statics import rest_lengths
    from trunkdyn.optimize import assembly
    from trunkdyn.synth.cycles import synthetic_cycle

    ds = synthetic_cycle(1).isel(time=slice(0, 200))          # an open part of the cycle
    ds.attrs["periodic"] = 0
    from trunkdyn.model import motion

    kin = motion.resample_cycle(ds, 12)
    setup = assembly.setup_for(1, DEFAULTS.model, kin, cache=False)
    s = setup.subject
    first = vertebral_angles(ds["trunk_angle"].values[:1], ds["lumbar_angle"].values[:1])[0]
    assert np.degrees(np.abs(first - kin["theta"].values[-1])).max() > 5   # they differ
    q0 = geo.standing_q(s.disc_height)
    q0[0::3] = first
    np.testing.assert_allclose(setup.rest, rest_lengths(s, DEFAULTS.model.discs,
                                                        DEFAULTS.model.gravity_m_s2,
                                                        q_standing=q0), rtol=1e-12)


def test_the_reserves_optimal_torque_reaches_the_problem():
    """muscle_forces.reserve_torque_N_m sets the reserves' weight P_max / τ_opt² (eq. 5.18
    at full activation of the heaviest fascicle), and reserves: false builds none."""
    from trunkdyn.optimize import assembly

    kin = assembly.cycle_kinematics(1, 3)
    setup = assembly.setup_for(1, DEFAULTS.model, kin)
    p_max = float(np.max(setup.mass_kg)) * (37.0 + 55.5)
    mf = DEFAULTS.muscle_forces.updated({"reserve_torque_N_m": 0.5}, where="muscle_forces")
    prob = assembly.problem_for(setup, kin, mf)
    assert prob.reserve_weight == pytest.approx(p_max / 0.25, rel=1e-12)
    assert "reserve" in prob.pos
    none = assembly.problem_for(setup, kin, mf, reserves=False)
    assert none.reserve_weight == 0.0 and "reserve" not in none.pos
