"""The thorax and pelvis of a recording (trunkdyn.segments): sensors, segment rotations,
Plug-in Gait and ISB markers, label matching, trimming and gap filling; the angles checked
against Vicon's own LSpineAngles in two real files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trunkdyn import kinematics as kin
from trunkdyn.errors import InputError
from trunkdyn.io import read_sensor_export, write_sensor_export
from trunkdyn.io.c3d import read_c3d, write_c3d
from trunkdyn.segments import read_marker_map, read_recording
from trunkdyn.segments import frames as fr
from trunkdyn.segments.labels import find_role

from .conftest import ROOT
from .test_io_c3d import ezc3d_file

DATA = ROOT / "tests" / "data"
FS = 100.0

#: Trunk axes (x up, y anterior, z left) in a lab with X forward, Y left, Z up.
LAB_TRUNK = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]).T


def _recording(seed=7, n=60, t0=0.0):
    time = t0 + np.arange(n) / FS
    return (time, Rotation.random(n, random_state=seed).as_matrix(),
            Rotation.random(n, random_state=seed + 1).as_matrix())


# --------------------------------------------------------------------------- sensors


@pytest.mark.parametrize("content, kw", [("ROTATION section", {}),
                                         ("ROTATION section", {"markers": False}),
                                         ("markers", {"rotations": False})])
def test_sensor_c3d_reads_as_the_sensor_export(tmp_path, content, kw):
    time, t10, s1 = _recording()
    write_c3d(tmp_path / "trial.c3d", time, t10, s1, synthetic=True, **kw)
    write_sensor_export(tmp_path / "trial.exp", time, t10, s1)
    ds = read_recording(tmp_path / "trial.c3d")
    ref = read_recording(tmp_path / "trial.exp")
    assert ds.attrs["c3d_content"] == content and ds.attrs["synthetic"] == 1
    assert ds["rotation"].dims == ref["rotation"].dims
    np.testing.assert_allclose(ds["time"].values, ref["time"].values, atol=1e-9)
    np.testing.assert_allclose(ds["rotation"].values, ref["rotation"].values, atol=1e-5)
    np.testing.assert_allclose(ds["rotation"].sel(sensor="S1").values, s1, atol=1e-5)


def test_sensor_markers_give_the_sensor_to_lab_matrix(tmp_path):
    """Independent of write_c3d: the Y marker off the y axis (Gram-Schmidt)."""
    n = 5
    true = Rotation.random(n, random_state=3).as_matrix()
    markers = []
    for o in (np.array([120.0, -40.0, 800.0]), np.array([420.0, 260.0, 1100.0])):
        markers += [np.tile(o, (n, 1)), o + 80.0 * true[:, :, 0],
                    o + 50.0 * true[:, :, 0] + 30.0 * true[:, :, 1]]
    points = np.stack(markers, axis=1).transpose(2, 1, 0)
    ezc3d_file(tmp_path / "m.c3d", points=points,
               point_labels=["T10_O", "T10_X", "T10_Y", "S1_O", "S1_X", "S1_Y"])
    ds = read_recording(tmp_path / "m.c3d")
    assert ds.attrs["c3d_content"] == "markers"
    np.testing.assert_allclose(ds["rotation"].values, np.stack([true, true]), atol=1e-5)


def test_map_names_rotation_segments(tmp_path):
    time, t10, s1 = _recording()
    write_c3d(tmp_path / "t.c3d", time, t10, s1, markers=False)
    ds = read_recording(tmp_path / "t.c3d", markers={"THORAX": "S1", "PELVIS": "T10"})
    np.testing.assert_allclose(ds["rotation"].sel(sensor="T10").values, s1, atol=1e-6)
    with pytest.raises(InputError, match="names 'L5' for PELVIS, but the file has no segment"):
        read_recording(tmp_path / "t.c3d", markers={"THORAX": "T10", "PELVIS": "L5"})


def test_collinear_sensor_markers_are_refused(tmp_path):
    """A frame whose sensor arm collapses onto its origin is not rigid: a gap, filled and
    reported; without the rigidity check it is refused as collinear."""
    time, t10, s1 = _recording()
    t10[4, :, 1] = t10[4, :, 0]
    write_c3d(tmp_path / "t.c3d", time, t10, s1, rotations=False)
    ds = read_recording(tmp_path / "t.c3d")
    assert json.loads(ds.attrs["rigid_outlier_frames"]) == [["T10", 5, 5]]
    assert ds.attrs["gaps_filled"] == 3                   # the sensor's three markers
    with pytest.raises(InputError, match="collinear") as err:
        read_recording(tmp_path / "t.c3d", rigid_tolerance_mm=1e9)
    assert err.value.where == "frame 5"


# --------------------------------------------------------------------------- gaps


def _smooth(n=120, seed=5):
    """Slowly turning sensor orientations (a gap can be filled from its neighbours)."""
    t = np.arange(n) / FS
    rv = np.stack([0.4 * np.sin(2 * np.pi * 0.7 * t), 0.2 * np.cos(2 * np.pi * 0.5 * t),
                   0.3 * np.sin(2 * np.pi * 0.3 * t + 1)], axis=1)
    base = Rotation.random(1, random_state=seed)
    return t, (base * Rotation.from_rotvec(rv)).as_matrix(), \
        (base * Rotation.from_rotvec(0.5 * rv[::-1])).as_matrix()


@pytest.mark.parametrize("rotations", [False, True])
def test_edges_are_trimmed_and_short_gaps_filled(tmp_path, rotations):
    time, t10, s1 = _smooth()
    t10b, s1b = t10.copy(), s1.copy()
    t10b[:3] = np.nan                                             # first 3 frames
    s1b[-2:] = np.nan                                             # last 2 frames
    s1b[50:55] = np.nan                                           # 5 frames = 0.05 s
    t10b[80] = np.nan                                             # 1 frame
    write_c3d(tmp_path / "t.c3d", time, t10b, s1b, markers=not rotations, rotations=rotations)
    ds = read_recording(tmp_path / "t.c3d")
    a = ds.attrs
    assert (a["frames_trimmed_start"], a["frames_trimmed_end"]) == (3, 2)
    assert ds.sizes["time"] == 120 - 5
    # one gap per segment, or per marker (write_c3d leaves the O marker at the origin)
    gaps = sorted(json.loads(a["gap_frames"]))
    expect = ([["ROTATION segment S1", 51, 55], ["ROTATION segment T10", 81, 81]] if rotations
              else [[f"marker {s}_{m}", *f] for s, f in (("S1", (51, 55)), ("T10", (81, 81)))
                    for m in "XY"])
    assert gaps == expect and a["gaps_filled"] == len(expect)
    np.testing.assert_allclose(ds["time"].values, time[3:-2], atol=1e-9)
    # the filled frames are within a small angle of the truth
    for name, truth in (("T10", t10[3:-2]), ("S1", s1[3:-2])):
        got = Rotation.from_matrix(ds["rotation"].sel(sensor=name).values)
        err = np.degrees((got.inv() * Rotation.from_matrix(truth)).magnitude())
        assert err.max() < 0.05, (name, err.max())


@pytest.mark.parametrize("rotations", [False, True])
def test_a_gap_longer_than_the_limit_is_an_error_naming_frames(tmp_path, rotations):
    time, t10, s1 = _smooth()
    s1[40:52] = np.nan                                            # 12 frames = 0.12 s
    write_c3d(tmp_path / "t.c3d", time, t10, s1, markers=not rotations, rotations=rotations)
    with pytest.raises(InputError, match=r"missing in frames 41-52 \(12 frames, 0.12 s\), "
                                         r"longer than .*max_gap_s = 0.1 s") as err:
        read_recording(tmp_path / "t.c3d")
    assert "S1" in err.value.problem
    ds = read_recording(tmp_path / "t.c3d", max_gap_s=0.15)
    assert ds.attrs["gaps_filled"] == (1 if rotations else 2)


def test_nothing_present_together_is_an_error(tmp_path):
    time, t10, s1 = _smooth()
    t10[60:] = np.nan
    s1[:60] = np.nan
    write_c3d(tmp_path / "t.c3d", time, t10, s1, rotations=False)
    with pytest.raises(InputError, match="no frame has all of"):
        read_recording(tmp_path / "t.c3d")


# --------------------------------------------------------------------------- Visual3D


def _visual3d_file(path, n=200, labels=("pelvis_4X4", "torso_4X4", "head_4X4")):
    """Visual3D-style ROTATION segments (x right, y anterior, z up), NaN first and last
    frames like Theia3D's; the thorax flexes 20 sin(...)° relative to a 10°-tilted and
    turning pelvis. Returns the true flexion, deg."""
    t = np.arange(n) / 85.0
    flex = 20.0 * np.sin(2 * np.pi * 0.5 * t)
    turn = Rotation.from_euler("z", 30 * np.sin(2 * np.pi * 0.2 * t)[:, None], degrees=True)
    pelvis = turn * Rotation.from_euler("x", -10, degrees=True)   # x right: anterior tilt
    torso = pelvis * Rotation.from_euler("x", -flex[:, None], degrees=True)  # about -x (right)
    rot = np.zeros((4, 4, 3, n))
    rot[3, 3] = 1.0
    for k, r in enumerate((pelvis, torso, torso)):
        rot[:3, :3, k] = np.moveaxis(r.as_matrix(), 0, -1)
    rot[:3, :3, :, 0] = np.nan
    rot[:3, :3, 0, -3:] = np.nan
    rot[:3, :3, 1, -1] = np.nan
    ezc3d_file(path, rate=85.0, rotations=rot, rotation_labels=list(labels))
    return flex


def test_visual3d_rotations_with_nan_edges_load_with_the_flexion_forward(tmp_path):
    flex = _visual3d_file(tmp_path / "v3d.c3d")
    ds = read_recording(tmp_path / "v3d.c3d")
    a = ds.attrs
    assert a["c3d_content"] == "ROTATION section" and a["axis_convention"] == "visual3d"
    assert json.loads(a["labels_used"]) == {"THORAX": "torso_4X4", "PELVIS": "pelvis_4X4"}
    assert (a["frames_trimmed_start"], a["frames_trimmed_end"]) == (1, 3)
    assert ds.attrs["sampling_rate_hz"] == 85.0 and ds.sizes["time"] == 196
    ang = np.degrees(kin.trunk_angles(ds))
    np.testing.assert_allclose(ang[:, 0], flex[1:-3], atol=1e-4)   # flexion forward +
    np.testing.assert_allclose(ang[:, 1:], 0.0, atol=1e-4)


# --------------------------------------------------------------------------- markers


def _pig_markers(thorax, pelvis):
    """Plug-in Gait marker positions (mm) on rigid thorax and pelvis frames (trunk axes)."""
    def place(frames, origin, local):
        return origin + np.einsum("fij,j->fi", frames, np.asarray(local, float))

    o_t, o_p = np.array([0, 0, 1300.0]), np.array([0, 0, 950.0])
    # local coordinates: (up, anterior, left)
    return {
        # the midpoints CLAV/C7 and STRN/T10 (and PX/T8) on the long axis; the PSIS and
        # SACR level with the ASIS: then both constructions give exactly these frames
        "C7": place(thorax, o_t, [150, -90, 0]), "T10": place(thorax, o_t, [-120, -110, 0]),
        "CLAV": place(thorax, o_t, [150, 80, 0]), "STRN": place(thorax, o_t, [-120, 100, 0]),
        "T8": place(thorax, o_t, [-40, -110, 0]),
        "LASI": place(pelvis, o_p, [0, 60, 120]), "RASI": place(pelvis, o_p, [0, 60, -120]),
        "LPSI": place(pelvis, o_p, [0, -110, 45]), "RPSI": place(pelvis, o_p, [0, -110, -45]),
        "SACR": place(pelvis, o_p, [0, -115, 0]),
    }


def _write_markers(path, markers: dict, labels: dict | None = None, rate=FS):
    names = list(markers)
    pts = np.stack([markers[m] for m in names], axis=1).transpose(2, 1, 0)
    ezc3d_file(path, rate=rate, points=pts,
               point_labels=[(labels or {}).get(m, m) for m in names])


def _frames_of(n=30, seed=2):
    pelvis = (Rotation.random(random_state=seed)
              * Rotation.from_rotvec(np.outer(np.linspace(0, 0.3, n), [0, 0, 1]))).as_matrix()
    rel = Rotation.from_euler("zyx", np.stack([np.linspace(-10, 50, n), np.linspace(5, -5, n),
                                               np.linspace(-8, 8, n)], 1), degrees=True)
    return (Rotation.from_matrix(pelvis) * rel).as_matrix(), pelvis, rel


@pytest.mark.parametrize("drop, kind, back", [
    ((), "Plug-in Gait", "LPSI+RPSI"), (("LPSI", "RPSI"), "Plug-in Gait", "SACR"),
    (("T10",), "ISB", "LPSI+RPSI")])
def test_marker_frames_recover_the_true_rotations(tmp_path, drop, kind, back):
    """Markers placed on known thorax and pelvis frames: the frames (Plug-in Gait or ISB
    thorax; mid-PSIS or SACR pelvis) are recovered, and the angles are the known ones."""
    thorax, pelvis, rel = _frames_of()
    m = {k: v for k, v in _pig_markers(thorax, pelvis).items() if k not in drop}
    _write_markers(tmp_path / "m.c3d", m)
    ds = read_recording(tmp_path / "m.c3d")
    assert ds.attrs["thorax_definition"].startswith(kind)
    assert ("mid-PSIS" in ds.attrs["pelvis_definition"]) == (back == "LPSI+RPSI")
    np.testing.assert_allclose(ds["rotation"].sel(sensor="S1").values, pelvis, atol=1e-5)
    np.testing.assert_allclose(ds["rotation"].sel(sensor="T10").values, thorax, atol=1e-5)
    np.testing.assert_allclose(kin.trunk_angles(ds), rel.as_euler("ZYX"), atol=1e-5)


def test_frame_builders_are_right_handed_and_in_trunk_axes():
    thorax, pelvis, _ = _frames_of(n=3)
    m = _pig_markers(thorax, pelvis)
    for got in (fr.pelvis_frame(m["LASI"], m["RASI"], m["SACR"]),
                fr.thorax_pig(m["C7"], m["T10"], m["CLAV"], m["STRN"]),
                fr.thorax_isb(m["C7"], m["T8"], m["CLAV"], m["STRN"])):
        np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)
    upright = _pig_markers(np.repeat(LAB_TRUNK[None], 1, 0), np.repeat(LAB_TRUNK[None], 1, 0))
    p = fr.pelvis_frame(upright["LASI"], upright["RASI"], upright["SACR"])[0]
    np.testing.assert_allclose(p, LAB_TRUNK, atol=1e-12)          # up = Z, anterior = X
    with pytest.raises(InputError, match="LASI and RASI coincide"):
        fr.pelvis_frame(upright["LASI"], upright["LASI"], upright["SACR"])


@pytest.mark.parametrize("label, role", [
    ("LASI", "LASI"), ("Subj:LASI", "LASI"), ("LASIS", "LASI"), ("ASISl", "LASI"),
    ("l asis", "LASI"), ("L_IAS", "LASI"), ("LeftASIS", "LASI"), ("R.ASIS", "RASI"),
    ("PSISr", "RPSI"), ("L_IPS", "LPSI"), ("sacrum", "SACR"), ("XIPH", "STRN"),
    ("SXS", "STRN"), ("STER", "CLAV"), ("SNJ", "CLAV"), ("IJ", "CLAV"), ("CV7", "C7"),
    ("TV8", "T8"), ("Daphnee:T10", "T10")])
def test_aliases_match_their_role_only(label, role):
    labels = ["LFHD", "RKNE", label, "LSpineAngles"]
    assert find_role(labels, role) == 2
    others = [r for r in ("C7", "T10", "T8", "CLAV", "STRN", "LASI", "RASI", "LPSI", "RPSI",
                          "SACR") if r != role]
    assert all(find_role(labels, r) is None for r in others)


def test_ambiguous_and_mapped_labels():
    assert find_role(["LASIS", "LASI"], "LASI") == 1               # the role's own name wins
    with pytest.raises(InputError, match=r"2 markers could be LASI.*--markers"):
        find_role(["A:LASI", "B:LASI"], "LASI")
    assert find_role(["A:LASI", "B:LASI"], "LASI", mapping={"LASI": "B:LASI"}) == 1
    assert find_role(["A:LASI", "hip_front_left"], "LASI",
                     mapping={"LASI": "HIP_FRONT_LEFT"}) == 1      # case-insensitive
    with pytest.raises(InputError, match="names 'LASX' for LASI, but the file has no marker"):
        find_role(["LASI"], "LASI", mapping={"LASI": "LASX"})


def test_marker_map_file_and_its_errors(tmp_path):
    thorax, pelvis, _ = _frames_of(n=10)
    m = _pig_markers(thorax, pelvis)
    odd = {"C7": "Daphnee:T1", "CLAV": "neck_front"}
    _write_markers(tmp_path / "m.c3d", m, labels=odd)
    with pytest.raises(InputError, match="thorax: missing C7, CLAV"):
        read_recording(tmp_path / "m.c3d")
    good = tmp_path / "map.yaml"
    good.write_text("# S2M-like labels\nC7: Daphnee:T1\nCLAV: neck_front\n")
    assert read_marker_map(good) == {"C7": "Daphnee:T1", "CLAV": "neck_front"}
    ds = read_recording(tmp_path / "m.c3d", markers=good)
    assert json.loads(ds.attrs["labels_used"])["C7"] == "Daphnee:T1"
    np.testing.assert_allclose(ds["rotation"].sel(sensor="T10").values, thorax, atol=1e-5)
    for text, match in (("C7: T1\nXYZ: a\n", "line 2: unknown role 'XYZ'"),
                        ("C7: T1\nc7: T2\n", "line 2: role C7 is named twice"),
                        ("- C7\n", "must be a mapping"), ("C7: [1, 2]\n", "line 1: role C7 needs"),
                        ("C7: T1: x: [\n", "not valid YAML")):
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(InputError, match=match):
            read_marker_map(bad)
    with pytest.raises(InputError, match="C3D files only"):
        read_recording(tmp_path / "x.exp", markers=good)


def test_missing_roles_are_named_never_truncated(tmp_path):
    """A gait marker set without thorax markers (as BTS's c7/sacrum/'r asis'): the error
    names the missing roles and lists the labels present."""
    thorax, pelvis, _ = _frames_of(n=10)
    m = _pig_markers(thorax, pelvis)
    keep = {"C7": "c7", "SACR": "sacrum", "RASI": "r asis", "LASI": "l asis"}
    _write_markers(tmp_path / "bts.c3d", {k: m[k] for k in keep}, labels=keep)
    with pytest.raises(InputError) as err:
        read_recording(tmp_path / "bts.c3d")
    msg = err.value.problem
    assert "thorax: missing T10, CLAV, STRN" in msg and "pelvis: missing" not in msg
    assert "c7, sacrum, r asis, l asis" in msg and "truncated" not in msg
    numbered = {k: f"Marker_{i + 1}" for i, k in enumerate(m)}  # an Optotrak export's labels
    _write_markers(tmp_path / "opto.c3d", m, labels=numbered)
    with pytest.raises(InputError, match="pelvis: missing LASI, RASI, SACR"):
        read_recording(tmp_path / "opto.c3d")


def _zero_rate(path):
    """Set the header's rate and POINT:RATE of an ezc3d-written file to 0 (ezc3d itself
    cannot write a file without a rate)."""
    import struct

    data = bytearray(path.read_bytes())
    data[20:24] = struct.pack("<f", 0.0)                          # header: frame rate
    at = data.index(b"\x01RATE") + 5 + 2                          # POINT is group 1
    assert data[at] == 4 and data[at + 1] == 0                     # float, scalar
    data[at + 2:at + 6] = struct.pack("<f", 0.0)
    path.write_bytes(bytes(data))


def test_rate_missing_or_different(tmp_path):
    thorax, pelvis, _ = _frames_of(n=10)
    _write_markers(tmp_path / "m.c3d", _pig_markers(thorax, pelvis), rate=120.0)
    assert read_recording(tmp_path / "m.c3d").attrs["sampling_rate_hz"] == 120.0
    with pytest.raises(InputError, match=r"120 Hz \(POINT:RATE\), expected 100 Hz"):
        read_recording(tmp_path / "m.c3d", fs=100.0)
    _write_markers(tmp_path / "z.c3d", _pig_markers(thorax, pelvis), rate=120.0)
    _zero_rate(tmp_path / "z.c3d")
    with pytest.raises(InputError, match="gives no sampling rate.*--fs"):
        read_recording(tmp_path / "z.c3d")
    assert read_recording(tmp_path / "z.c3d", fs=50.0).attrs["sampling_rate_hz"] == 50.0


def test_sensor_export_takes_fs(tmp_path):
    time, t10, s1 = _recording(n=80)
    write_sensor_export(tmp_path / "t.exp", np.arange(80) / 120.0, t10, s1)
    with pytest.raises(InputError, match="--fs 120"):
        read_recording(tmp_path / "t.exp")
    ds = read_recording(tmp_path / "t.exp", fs=120.0)
    assert ds.attrs["sampling_rate_hz"] == 120.0
    np.testing.assert_allclose(ds["rotation"].values, read_sensor_export(
        tmp_path / "t.exp", fs=120.0)["rotation"].values)


# --------------------------------------------------------------------------- real files


def _vicon_spine(path):
    c = read_c3d(path)
    return c.points[:, list(c.point_labels).index("LSpineAngles")]


@pytest.mark.parametrize("name, back", [("gait_small.c3d", "SACR"),
                                        ("movement_trial.c3d", "mid-PSIS LPSI, RPSI")])
def test_flexion_agrees_with_vicon_lspineangles(name, back):
    """Two real Plug-in Gait files: the flexion of the thorax relative to the pelvis
    against Vicon's own LSpineAngles (component 0): r ≥ 0.97, RMS difference ≤ 0.5° after
    removing the mean offset, |mean offset| ≤ 1°."""
    ds = read_recording(DATA / name)
    assert back in ds.attrs["pelvis_definition"]
    assert ds.attrs["frames_trimmed_start"] == ds.attrs["frames_trimmed_end"] == 0
    ours = np.degrees(kin.trunk_angles(ds))[:, 0]
    vicon = _vicon_spine(DATA / name)[:, 0]
    d = ours - vicon
    r = np.corrcoef(ours, vicon)[0, 1]
    rms = np.sqrt(np.mean((d - d.mean()) ** 2))
    assert r >= 0.97 and rms <= 0.5 and abs(d.mean()) <= 1.0, (r, rms, d.mean())


@pytest.mark.parametrize("name", ["gait_small.c3d", "movement_trial.c3d"])
def test_frames_reproduce_vicon_exactly_in_vicons_convention(name):
    """An independent check of the frames themselves: Vicon's SpineAngles are the Y-X-Z
    Cardan angles of the *pelvis in the thorax* frame, (−α, β, −γ). Computed from our
    thorax and pelvis frames they equal all three of Vicon's components to 1e-3°, so the
    0.2° difference of the flexion above is the convention, not the frames."""
    ds = read_recording(DATA / name)
    inv = np.einsum("tji,tjk->tik", ds["rotation"].sel(sensor="T10").values,
                    ds["rotation"].sel(sensor="S1").values)        # pelvis in thorax
    z, y, x = np.degrees(kin.euler_angles(inv)).T                  # flexion, bend, twist
    vicon = _vicon_spine(DATA / name)
    np.testing.assert_allclose(np.column_stack([-z, y, -x]), vicon, atol=1e-3)
