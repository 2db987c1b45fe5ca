"""A movement's drive for the trunk model (trunkdyn.drive, trunkdyn.io.drive, `trunkdyn
cycle`): known motions recovered exactly, the real stoop lift, OpenSim's coordinates, the
CSV's round trip and bad inputs."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trunkdyn.cli import main as cli_main
from trunkdyn.drive import GAIT_BACK_OFFSET_M, mot_drive, recording_drive
from trunkdyn.errors import InputError
from trunkdyn.io import read_c3d
from trunkdyn.io.c3d import C3DContent
from trunkdyn.io.drive import read_drive_file, write_drive_file
from trunkdyn.io.opensim import read_storage, write_storage
from trunkdyn.topdown import lumbar_joint_centre

from .test_cli import _one_line_error

DATA = Path(__file__).parent / "data"
LIFT = DATA / "stoop_lift_15kg.c3d"
FS = 50.0

#: An upright body in the lab (x forwards, y left, z up), mm: a symmetric pelvis and
#: Plug-in Gait thorax, the fingers held in front.
PELVIS = {"LASI": (0, 120, 1000), "RASI": (0, -120, 1000), "LPSI": (-150, 50, 1030),
          "RPSI": (-150, -50, 1030)}
THORAX = {"C7": (-100, 0, 1450), "T10": (-130, 0, 1250), "CLAV": (40, 0, 1420),
          "STRN": (80, 0, 1260), "LFIN": (300, 150, 900), "RFIN": (300, -150, 900)}
HIP = np.array([-40.0, 0.0, 920.0])


def _turn(points, angle, about):
    """Points (n, 3) turned forwards (about +y: up towards forwards) by ``angle`` (n,)
    about the points ``about`` (n, 3)."""
    r = Rotation.from_rotvec(np.outer(angle, [0.0, 1.0, 0.0])).as_matrix()
    return about + np.einsum("nij,nj->ni", r, points - about)


def _moving_body(n=150):
    """Markers of a pelvis tilting by φ(t) about the hip while it shifts, and a thorax and
    hands flexing by θ(t) about the lumbar joint centre: (content, φ, θ, L5/S1 path mm,
    hands' midpoint path mm)."""
    t = np.arange(n) / FS
    s = np.sin(np.pi * t / t[-1])
    phi, theta = np.radians(55.0) * s ** 2, np.radians(30.0) * s - np.radians(5.0) * t
    shift = np.stack([-60 * s, 0 * s, -90 * s ** 2], 1)
    rest = {k: np.repeat(np.array(v, float)[None], n, 0) for k, v in {**PELVIS, **THORAX}.items()}
    pelvis = {k: _turn(rest[k], phi, HIP) + shift for k in PELVIS}
    back = 0.5 * (np.array(PELVIS["LPSI"], float) + PELVIS["RPSI"])
    ljc0, _ = lumbar_joint_centre(np.array([PELVIS["LASI"]], float),
                                  np.array([PELVIS["RASI"]], float), back[None])
    ljc = _turn(np.repeat(ljc0, n, 0), phi, HIP) + shift
    thorax = {k: _turn(_turn(rest[k], phi, HIP) + shift, theta, ljc) for k in THORAX}
    markers = {**pelvis, **thorax}
    labels = tuple(markers)
    content = C3DContent(source="moving.c3d", rate=FS, first_frame=0, point_labels=labels,
                         points=np.stack([markers[k] for k in labels], 1), point_units="mm",
                         rotation_labels=(), rotations=np.zeros((0, 0, 3, 3)),
                         rotation_rate=None, rotation_first_frame=0, synthetic=1)
    hands = 0.5 * (thorax["LFIN"] + thorax["RFIN"])
    return content, phi, theta, ljc, hands


def test_a_known_motion_is_recovered_exactly():
    """Pelvis tilt, trunk flexion about the pelvis, the lumbar joint centre's path and the
    hands' path of markers moved by known rotations and shifts (unfiltered)."""
    content, phi, theta, ljc, hands = _moving_body()
    d = recording_drive(content, cutoff_hz=None)
    np.testing.assert_allclose(d["pelvis_angle"].values, phi, atol=1e-9)
    np.testing.assert_allclose(d["trunk_angle"].values, theta - theta[0], atol=1e-9)
    np.testing.assert_allclose(d["lumbar_angle"].values, d["trunk_angle"].values)
    np.testing.assert_allclose(d["pelvis_y"].values, 1e-3 * (ljc[:, 0] - ljc[0, 0]), atol=1e-9)
    np.testing.assert_allclose(d["pelvis_z"].values, 1e-3 * ljc[:, 2], atol=1e-9)
    np.testing.assert_allclose(d["hand_y"].values, 1e-3 * (hands[:, 0] - ljc[0, 0]), atol=1e-9)
    np.testing.assert_allclose(d["hand_z"].values, 1e-3 * hands[:, 2], atol=1e-9)
    assert d.attrs["hands"] == "midpoint of LFIN and RFIN"
    assert d.attrs["synthetic"] == 1
    # the default low-pass leaves this smooth motion nearly as it is
    f = recording_drive(content)
    assert np.abs(f["pelvis_angle"].values - phi).max() < np.radians(0.5)


def test_a_standing_trial_is_the_reference_posture():
    """The same motion started from a flexed posture: with the upright body as the standing
    trial, the angles are measured from upright, not from the first frame."""
    content, phi, theta, _, _ = _moving_body()
    k = 40                                                 # start part-way into the movement
    late = dataclasses.replace(content, points=content.points[k:])
    upright = dataclasses.replace(content, points=content.points[:1].repeat(30, 0))
    d = recording_drive(late, standing=upright, cutoff_hz=None)
    np.testing.assert_allclose(d["pelvis_angle"].values, phi[k:], atol=1e-9)
    np.testing.assert_allclose(d["trunk_angle"].values, theta[k:] - theta[0], atol=1e-9)
    first = recording_drive(late, cutoff_hz=None)
    assert first["pelvis_angle"].values[0] == pytest.approx(0.0, abs=1e-12)
    assert "standing trial" in d.attrs["reference_posture"]


def test_the_real_stoop_lift():
    """Millard et al.'s lift: the pelvis tilts about 60° (10° → 70° against the vertical),
    the thorax flexes about 29° on it at most and ends leaning back; the hands go down to
    the box and the lumbar joint centre drops and moves back."""
    d = recording_drive(read_c3d(LIFT))
    pel, trunk = np.degrees(d["pelvis_angle"].values), np.degrees(d["trunk_angle"].values)
    assert 55 < pel.max() < 65 and abs(pel[0]) < 0.5
    assert 26 < trunk.max() < 32 and trunk[-1] < -5
    assert d["hand_z"].values.min() < 0.3 < 0.7 < d["hand_z"].values[0]
    assert d["pelvis_z"].values.min() < d["pelvis_z"].values[0] - 0.1
    assert d["pelvis_y"].values.min() < -0.08
    # thorax flexion on the pelvis is, for a sagittal movement, the difference of their
    # inclinations, computed here from the raw markers on its own
    c = read_c3d(LIFT)
    p = {lab: c.points[:, c.point_labels.index(lab)] for lab in
         ("C7", "T10", "CLAV", "STRN", "LASI", "RASI", "LPSI", "RPSI")}
    axis = 0.5 * (p["CLAV"] + p["C7"]) - 0.5 * (p["STRN"] + p["T10"])
    fwd = np.array([float(v) for v in d.attrs["sagittal_forward"].strip("[]").split(",")])
    incl = np.arctan2(axis @ fwd, axis[:, 2])
    right = p["RASI"] - p["LASI"]
    ant = 0.5 * (p["LASI"] + p["RASI"]) - 0.5 * (p["LPSI"] + p["RPSI"])
    up = np.cross(right, ant)
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    tilt = np.arctan2(up @ fwd, up[:, 2])
    raw = recording_drive(c, cutoff_hz=None)
    np.testing.assert_allclose(raw["pelvis_angle"].values, tilt - tilt[0], atol=1e-7)
    rel = (incl - tilt) - (incl - tilt)[0]
    assert np.abs(raw["trunk_angle"].values - rel).max() < np.radians(2.5)


def _mot(tmp_path, columns, in_degrees=True, n=60):
    t = np.arange(n) / 100.0
    path = tmp_path / "ik.mot"
    write_storage(path, t, {k: v(t) for k, v in columns.items()}, name="Coordinates",
                  in_degrees=in_degrees)
    return path, t


def test_opensim_coordinates_become_a_drive(tmp_path):
    """pelvis_tilt, pelvis_tx/ty and lumbar_extension (in degrees): forward tilt and
    flexion are their negatives, the lumbar joint is the back joint's offset turned by the
    tilt."""
    path, t = _mot(tmp_path, {"pelvis_tilt": lambda t: -40 * t, "pelvis_tx": lambda t: 0.3 * t,
                              "pelvis_ty": lambda t: 0.95 - 0.1 * t,
                              "lumbar_extension": lambda t: -20 * t,
                              "hip_flexion_r": lambda t: 60 * t})
    d = mot_drive(read_storage(path), source=str(path), cutoff_hz=None)
    tilt = np.radians(-40 * t)
    np.testing.assert_allclose(d["pelvis_angle"].values, -tilt, atol=1e-9)
    np.testing.assert_allclose(d["lumbar_angle"].values, np.radians(20 * t), atol=1e-9)
    dx, dy = GAIT_BACK_OFFSET_M
    y = 0.3 * t + dx * np.cos(tilt) - dy * np.sin(tilt)
    z = 0.95 - 0.1 * t + dx * np.sin(tilt) + dy * np.cos(tilt)
    np.testing.assert_allclose(d["pelvis_y"].values, y - y[0], atol=1e-7)
    np.testing.assert_allclose(d["pelvis_z"].values, z, atol=1e-7)
    assert "hand_y" not in d
    # a forward tilt moves the lumbar joint (behind and above the pelvis origin) forwards
    assert d["pelvis_y"].values[-1] > 0.3 * t[-1]


def test_per_level_lumbar_coordinates_in_radians(tmp_path):
    levels = {"L5_S1_FE": -0.05, "L4_L5_FE": -0.06, "L3_L4_FE": -0.04, "L2_L3_FE": -0.03,
              "L1_L2_FE": -0.02, "T12_L1_FE": -0.01}
    cols = {"pelvis_tilt": lambda t: 0 * t, "pelvis_tx": lambda t: 0 * t,
            "pelvis_ty": lambda t: 0 * t + 1}
    cols |= {k: (lambda t, r=r: r * t * 10) for k, r in levels.items()}
    path, t = _mot(tmp_path, cols, in_degrees=False)
    d = mot_drive(read_storage(path), cutoff_hz=None)
    lumbar = -sum(r for k, r in levels.items() if not k.startswith("T12")) * t * 10
    np.testing.assert_allclose(d["lumbar_angle"].values, lumbar, atol=1e-7)
    np.testing.assert_allclose(d["trunk_angle"].values, lumbar + 0.01 * t * 10, atol=1e-7)


def test_the_drive_file_round_trip(tmp_path):
    content, *_ = _moving_body(60)
    d = recording_drive(content)
    write_drive_file(d, tmp_path / "d.csv")
    back = read_drive_file(tmp_path / "d.csv")
    for v in d.data_vars:
        np.testing.assert_allclose(back[v].values, d[v].values, rtol=1e-14, atol=1e-15)
    assert back.attrs["synthetic"] == 1
    assert (tmp_path / "d.csv").read_text().startswith("# SYNTHETIC DATA")
    assert back.attrs["hands"] == d.attrs["hands"]


def test_the_lift_drive_carries_head_and_arms_and_they_round_trip(tmp_path):
    """The stoop lift has every marker of the top-down estimate: its drive carries the
    centres of mass of head, upper arms, forearms and hands, where the top-down estimate
    puts them (the same function; here compared after the drive's 6-Hz smoothing, so to
    1 cm), in the file and back; without the arm markers there are none."""
    from trunkdyn.io.drive import SEGMENTS
    from trunkdyn.topdown import top_down

    d = recording_drive(read_c3d(LIFT))
    assert d.attrs["head_arms"].startswith("centres of mass from the markers")
    assert "LFHD" in d.attrs["head_arms"]
    td = top_down(read_c3d(LIFT), mass_kg=81.7)
    forward = np.array(json.loads(d.attrs["sagittal_forward"]))
    ljc0 = td.lumbar_joint_m[0]
    for seg, (cy, cz) in SEGMENTS.items():
        c = td.centres_m.get(seg)
        if c is None:
            c = 0.5 * (td.centres_m[f"{seg}_L"] + td.centres_m[f"{seg}_R"])
        np.testing.assert_allclose(d[cy].values, (c - ljc0) @ forward, atol=0.01, err_msg=seg)
        np.testing.assert_allclose(d[cz].values, c[:, 2], atol=0.01, err_msg=seg)
    write_drive_file(d, tmp_path / "d.csv")
    back = read_drive_file(tmp_path / "d.csv")
    for cols in SEGMENTS.values():
        for c in cols:
            np.testing.assert_allclose(back[c].values, d[c].values, rtol=1e-14)
    content = read_c3d(LIFT)
    keep = [i for i, lab in enumerate(content.point_labels) if lab not in ("LELB", "RELB")]
    armless = dataclasses.replace(content, points=content.points[:, keep],
                                  point_labels=tuple(content.point_labels[i] for i in keep))
    bare = recording_drive(armless)
    assert "com_head_y" not in bare and bare.attrs["head_arms"].startswith("absent")
    # a head marker missing for a second: the head on the torso's axis, the drive made
    points = content.points.copy()
    points[50:100, content.point_labels.index("LFHD")] = np.nan
    gappy = recording_drive(dataclasses.replace(content, points=points))
    assert "the head on the torso's axis (marker LFHD" in gappy.attrs["head_arms"]
    assert np.isfinite(gappy["com_head_y"].values).all()


def test_bodies_at_the_hands_press_as_a_load_there_on_a_moving_pelvis():
    """On the real lift's tilting, accelerating pelvis: four bodies of 1 kg, each moving
    with the hands, press on the thorax exactly as a 4-kg load in the hands (the frames,
    the accelerations and the point of application of both paths agree)."""
    from trunkdyn.io.drive import SEGMENTS
    from trunkdyn.model.motion import resample_drive

    d = recording_drive(read_c3d(LIFT))
    for cy, cz in SEGMENTS.values():
        d[cy], d[cz] = d["hand_y"].copy(), d["hand_z"].copy()
    bodies = resample_drive(d, 20, head_arms_kg=dict.fromkeys(SEGMENTS, 1.0))
    load = resample_drive(d, 20, load_kg=4.0)
    assert np.ptp(np.degrees(load["base"].sel(pelvis_dof="phi").values)) > 40
    np.testing.assert_allclose(bodies["thorax_load"].values, load["hand_load"].values,
                               rtol=1e-12, atol=1e-9)


def test_head_and_arms_press_on_the_thorax_with_their_weight_and_inertia():
    """An analytic case: a pelvis at rest and upright, the head still and the hands, arms
    and forearms swinging on circles. The thorax takes Σ m (g − a) (with the load's), and
    the point given lies on that force's line of action: its moment about the origin is
    the bodies' Σ r × m (g − a)."""
    from trunkdyn.io.drive import SEGMENTS, drive_dataset
    from trunkdyn.model.motion import resample_drive

    t = np.arange(0, 2.0001, 0.01)
    w = 2.0                                                          # rad/s
    centre = {"head": (0.05, 0.75), "upper_arm": (0.15, 0.45), "forearm": (0.25, 0.3),
              "hand": (0.3, 0.2)}
    radius = {"head": 0.0, "upper_arm": 0.1, "forearm": 0.2, "hand": 0.3}
    masses = {"head": 5.0, "upper_arm": 4.0, "forearm": 2.8, "hand": 1.0}
    cols = {}
    for seg, (cy, cz) in centre.items():
        cols[f"{SEGMENTS[seg][0]}_m"] = cy + radius[seg] * np.cos(w * t)
        cols[f"{SEGMENTS[seg][1]}_m"] = cz + radius[seg] * np.sin(w * t)
    zero = np.zeros_like(t)
    d = drive_dataset(t, pelvis_rad=zero, pelvis_y_m=zero, pelvis_z_m=zero + 1.0,
                      trunk_rad=0.3 * np.sin(t), lumbar_rad=0.2 * np.sin(t),
                      hand_y_m=0.3 + 0.3 * np.cos(w * t), hand_z_m=0.2 + 0.3 * np.sin(w * t),
                      **cols)
    kin = resample_drive(d, 20, load_kg=3.0, head_arms_kg=masses, gravity=9.81)
    tk = kin["time"].values
    force = np.zeros((tk.size, 2))
    moment = np.zeros(tk.size)
    for seg, m in [*masses.items(), ("load", 3.0)]:
        (cy, cz), r = centre.get(seg, centre["hand"]), radius.get(seg, radius["hand"])
        p = np.column_stack([cy + r * np.cos(w * tk), cz - 1.0 + r * np.sin(w * tk)])
        a = -w ** 2 * r * np.column_stack([np.cos(w * tk), np.sin(w * tk)])
        f = m * (np.array([0.0, -9.81]) - a)
        force += f
        moment += p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0]
    load = kin["thorax_load"].values
    # the splines' accelerations of the 100-Hz circles: within 2e-3 N at the last step
    np.testing.assert_allclose(load[:, 2:], force, rtol=1e-4, atol=5e-3)
    np.testing.assert_allclose(load[:, 0] * load[:, 3] - load[:, 1] * load[:, 2], moment,
                               rtol=1e-4, atol=5e-3)
    assert json.loads(kin.attrs["head_arms_kg"]) == masses
    with pytest.raises(InputError, match="need their centres of mass in the drive"):
        resample_drive(d.drop_vars(["com_head_y"]), 20, head_arms_kg=masses)


@pytest.mark.parametrize("edit, message", [
    (lambda h, r: ("time_s,pelvis_deg,pelvis_y_m,trunk_deg,lumbar_deg", r),
     "missing column(s) pelvis_z"),
    (lambda h, r: (h.replace("pelvis_z_m", "pelvis_z_ft"), r), "has unknown unit 'ft'"),
    (lambda h, r: (h + ",hand_y_m", [x + ",0.1" for x in r]), "has one hand column"),
    (lambda h, r: (h + ",com_head_y_m,com_head_z_m", [x + ",0.1,0.6" for x in r]),
     "has 2 of the 8 centre-of-mass columns"),
    (lambda h, r: (h, r[:3] + ["0.15,150,0,1,10,10"] + r[4:]), "pelvis"),
    (lambda h, r: (h, r[:3] + ["0.15,x,0,1,10,10"] + r[4:]), "is not a number"),
    (lambda h, r: (h, r[:3] + ["0.15,1,0,1,10"] + r[4:]), "has 5 cells, the header has 6"),
])
def test_bad_drive_files_say_what_is_wrong(tmp_path, edit, message):
    head = "time_s,pelvis_deg,pelvis_y_m,pelvis_z_m,trunk_deg,lumbar_deg"
    rows = [f"{0.05 * i:.2f},{i},0,1,{i},{i}" for i in range(20)]
    head, rows = edit(head, rows)
    (tmp_path / "d.csv").write_text("\n".join([head, *rows]) + "\n")
    with pytest.raises(InputError) as err:
        read_drive_file(tmp_path / "d.csv")
    assert message in str(err.value)


def _cli(capsys, *args):
    code = cli_main(["cycle", *map(str, args)])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess([], code, cap.out, cap.err)


def test_cycle_command_writes_the_drive(capsys, tmp_path):
    import json

    res = _cli(capsys, LIFT, "--out", tmp_path / "drive.csv", "--json")
    assert res.returncode == 0, res.stderr
    summ = json.loads(res.stdout)
    assert summ["frames"] == 181 and summ["synthetic"] is False
    assert 55 < summ["range_deg"]["pelvis"][1] < 65
    d = read_drive_file(tmp_path / "drive.csv")
    assert d.sizes["time"] == 181 and "hand_y" in d


def _without(labels, tmp_path):
    """The lift without the markers ``labels``, as a C3D file."""
    from .test_io_c3d import ezc3d_file

    c = read_c3d(LIFT)
    keep = [i for i, lab in enumerate(c.point_labels) if lab not in labels]
    path = tmp_path / "bad.c3d"
    ezc3d_file(path, rate=c.rate, points=c.points[:, keep].transpose(2, 1, 0),
               point_labels=[c.point_labels[i] for i in keep])
    return path


@pytest.mark.parametrize("make, message", [
    (lambda p: _without(("LPSI", "RPSI"), p), "pelvis: missing SACR (or LPSI+RPSI)"),
    (lambda p: _without(("STRN",), p), "thorax: missing STRN"),
    (lambda p: p / "x.txt", "a drive is made from a .c3d recording or OpenSim coordinates"),
    (lambda p: _mot(p, {"pelvis_tilt": lambda t: t, "pelvis_tx": lambda t: t,
                        "pelvis_ty": lambda t: t})[0], "has no lumbar coordinate"),
    (lambda p: _mot(p, {"pelvis_tx": lambda t: t, "pelvis_ty": lambda t: t,
                        "lumbar_extension": lambda t: t})[0], "has no column 'pelvis_tilt'"),
])
def test_bad_inputs_exit_2_with_one_line_and_no_output(capsys, tmp_path, make, message):
    src = make(tmp_path)
    if src.suffix == ".txt":
        src.write_text("nothing\n")
    out = tmp_path / "drive.csv"
    res = _cli(capsys, src, "--out", out)
    _one_line_error(res, message)
    assert not out.exists() and not list(tmp_path.glob(".drive.*"))


def test_the_lift_through_the_model_on_its_moving_pelvis(capsys, tmp_path):
    """`trunkdyn cycle` then `trunkdyn muscle-forces --drive` for the lift's subject (81.7
    kg, 1.73 m), nine steps: solved on the moving pelvis, the equations of motion closed by
    the independent Newton–Euler check with the pelvis's motion (module
    tests/test_base_motion.py has the physics), the tilt of the drive reported."""
    import json

    drive = tmp_path / "drive.csv"
    assert _cli(capsys, LIFT, "--out", drive).returncode == 0
    code = cli_main(["muscle-forces", "--mass-kg", "81.7", "--height-m", "1.73", "--drive",
                     str(drive), "--steps", "9", "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    summ = json.loads(cap.out)
    assert summ["moving_pelvis"] is True and summ["synthetic"] is False
    assert summ["ipopt_status"] == "Solve_Succeeded" and summ["max_eom_residual"] < 1e-6
    assert 55 < summ["pelvis_tilt_range_deg"][1] < 65
    # the extensors carry the bent trunk, its head and arms (no hand load here)
    assert summ["max_activation"]["ES"] > 0.2 and summ["max_compression_N"] > 1000


def test_a_drive_and_an_angle_file_together_are_refused(capsys, tmp_path):
    drive = tmp_path / "drive.csv"
    assert _cli(capsys, LIFT, "--out", drive).returncode == 0
    code = cli_main(["muscle-forces", "--subject", "1", "--drive", str(drive), "--angles",
                     str(drive)])
    cap = capsys.readouterr()
    _one_line_error(subprocess.CompletedProcess([], code, cap.out, cap.err),
                    "as an angle file or as a drive, not both")


@pytest.fixture(scope="module")
def lift_cycles(tmp_path_factory):
    """The lift's subject on its drive, nine steps, with reserves: without a load and with
    the 15-kg box in the hands (Datasets and summaries)."""
    from trunkdyn.io.drive import write_drive_file
    from trunkdyn.model.anthropometry import scaled_subject
    from trunkdyn.stages.muscle_forces import muscle_forces

    path = tmp_path_factory.mktemp("lift") / "drive.csv"
    write_drive_file(recording_drive(read_c3d(LIFT)), path)
    from trunkdyn.config import DEFAULTS

    config = DEFAULTS.updated({"muscle_forces": {"n_steps": 9}})
    subject = scaled_subject(81.7, 1.73)
    return {load: muscle_forces(subject, config, drive=path, load_kg=load)
            for load in (0.0, 15.0)}


def test_a_load_in_the_hands_adds_its_moment_about_l5s1(lift_cycles):
    """At every step of the lift with the 15-kg box, the net L5/S1 moment that muscles, the
    disc and reserves supply equals, by the superstructure's angular momentum, the moment
    of gravity and inertia of the model's bodies above the joint on the moving pelvis
    (Newton–Euler in the lab, :func:`trunkdyn.model.newton_euler.level_demand`, independent
    of the optimisation) plus that of what the shoulders and neck pass on: head and arms,
    moving as their markers say, and the box, one force at a point of its line of action
    (``thorax_load``) times its lever about the L5/S1 centre of moments. The reserves and
    that node also close the Newton–Euler check."""
    from trunkdyn.model.anthropometry import scaled_subject
    from trunkdyn.model.newton_euler import level_demand
    from trunkdyn.optimize.results import l5s1_balance

    (ds0, s0), (ds1, s1) = lift_cycles[0.0], lift_cycles[15.0]
    assert s1["load_kg"] == 15.0 and s1["max_eom_residual"] < 1e-6
    assert ds1.attrs["head_arms"] == "prescribed motion from the drive"
    subject = scaled_subject(81.7, 1.73)                 # the thorax without head and arms
    n = ds1.sizes["time"]
    net = np.array([l5s1_balance(ds1, k)["demand_N_m"] for k in range(n)]) \
        + ds1["reserve_torque_N_m"].sel(disc="L5-S1").values
    hand = ds1["thorax_load"].values
    oy, oz = ds1["y_m"].sel(body="L5").values, ds1["z_m"].sel(body="L5").values
    flexion = (hand[:, 1] - oz) * hand[:, 2] - (hand[:, 0] - oy) * hand[:, 3]
    assert np.all(flexion > 20.0)                        # the box is in front: it flexes
    # the box adds its own force to head and arms' (the same bodies in both cycles)
    np.testing.assert_allclose(hand[:, 2:] - ds0["thorax_load"].values[:, 2:],
                               ds1["hand_load"].values[:, 2:], atol=1e-9)
    q, qd, qdd = (np.zeros((n, 18)) for _ in range(3))
    q[:, 0::3], q[:, 1::3], q[:, 2::3] = (ds1[v].values for v in ("theta_rad", "y_m", "z_m"))
    qd[:, 1::3], qd[:, 2::3] = ds1["y_dot_m_s"].values, ds1["z_dot_m_s"].values
    qdd[:, 1::3], qdd[:, 2::3] = ds1["y_ddot_m_s2"].values, ds1["z_ddot_m_s2"].values
    from trunkdyn.model import motion
    kin = motion.resample_drive(recording_drive(read_c3d(LIFT)), n)
    qd[:, 0::3], qdd[:, 0::3] = kin["theta_dot"].values, kin["theta_ddot"].values
    demand = np.array([level_demand(subject, q[k], qd[k], qdd[k], gravity=9.81,
                                    base=ds1["pelvis_motion"].values[k]) for k in range(n)])
    np.testing.assert_allclose(net, demand + flexion, rtol=1e-6, atol=1e-6)
    assert s1["peak_l5s1_moment_Nm"] > s0["peak_l5s1_moment_Nm"] + 30


def test_reserves_take_what_the_muscles_cannot(lift_cycles):
    """The lift's subject with head and arms (the dissertation's 46 N/cm² muscles): the extensors at full activation and the
    reserves carrying a large share (the L5-S1 disc's compression is capped by its axial
    spring under the translation bound: docs/decisions.md); more with the box. Where the
    muscles suffice, a walk, the reserves stay near zero (the recordings test)."""
    (_, s0), (_, s1) = lift_cycles[0.0], lift_cycles[15.0]
    assert s1["reserve_share_peak"] > s0["reserve_share_peak"] > 0.2
    assert s1["max_activation"]["ES"] > 0.9               # the extensors near their limit
    assert max(s1["max_compression_N"], s0["max_compression_N"]) < 2500.0   # the cap


@pytest.mark.parametrize("drop, load, message", [
    (("LASI",), 0, "pelvis: missing LASI"),
    (("LFIN", "RFIN", "LWRA", "LWRB", "RWRA", "RWRB"), 15,
     "a load in the hands (15 kg) needs the hands' position, and the drive has none"),
])
def test_bad_recordings_for_the_model_exit_2_naming_the_problem(capsys, tmp_path, drop, load,
                                                               message):
    bad = _without(drop, tmp_path)
    code = cli_main(["muscle-forces", "--mass-kg", "81.7", "--height-m", "1.73",
                     "--recording", str(bad), "--load-kg", str(load), "--steps", "6",
                     "--out", str(tmp_path / "o.nc")])
    cap = capsys.readouterr()
    _one_line_error(subprocess.CompletedProcess([], code, cap.out, cap.err), message)
    assert not (tmp_path / "o.nc").exists()


def test_a_directory_of_recordings_gives_one_result_each(capsys, tmp_path):
    """`--recordings DIR` with its subjects table: each recording as the single command
    solves it (the same figures), results named after the files; a bad table exits 2."""
    import json
    import shutil

    shutil.copy(LIFT, tmp_path / "lift.c3d")
    shutil.copy(DATA / "gait_small.c3d", tmp_path / "walk.c3d")
    (tmp_path / "subjects.csv").write_text("file,mass_kg,height_m,sex,load_kg,standing\n"
                                           "lift.c3d,81.7,1.73,male,15,\nwalk.c3d,70,1.75,,,\n")
    code = cli_main(["muscle-forces", "--recordings", str(tmp_path), "--steps", "6",
                     "--workers", "0", "--out", str(tmp_path / "out"), "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    rows = json.loads(cap.out)["recordings"]
    assert [r["recording"].rsplit("/", 1)[-1] for r in rows] == ["lift.c3d", "walk.c3d"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "lift.json", "lift.nc", "walk.json", "walk.nc"]
    code = cli_main(["muscle-forces", "--mass-kg", "81.7", "--height-m", "1.73",
                     "--recording", str(tmp_path / "lift.c3d"), "--load-kg", "15",
                     "--steps", "6", "--json"])
    single = json.loads(capsys.readouterr().out)
    assert code == 0 and rows[0]["peak_l5s1_moment_Nm"] == single["peak_l5s1_moment_Nm"]
    assert rows[1]["load_kg"] == 0.0 and rows[1]["peak_l5s1_moment_Nm"] < rows[0][
        "peak_l5s1_moment_Nm"] / 3                          # walking asks far less
    assert rows[1]["reserve_share_peak"] < 0.01             # and the muscles suffice
    (tmp_path / "subjects.csv").write_text("file,mass\nlift.c3d,81.7\n")
    code = cli_main(["muscle-forces", "--recordings", str(tmp_path), "--workers", "0"])
    cap = capsys.readouterr()
    _one_line_error(subprocess.CompletedProcess([], code, cap.out, cap.err),
                    "needs the columns file, mass_kg, height_m")
