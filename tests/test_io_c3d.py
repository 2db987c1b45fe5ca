"""C3D reader and writer (trunkdyn.io.c3d)."""

from __future__ import annotations

import ezc3d
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trunkdyn.errors import InputError
from trunkdyn.io import read_sensor_export, write_sensor_export
from trunkdyn.io.c3d import read_c3d, write_c3d

FS = 100.0
N = 60


def _recording(seed: int = 7, n: int = N, t0: float = 0.0):
    time = t0 + np.arange(n) / FS
    t10 = Rotation.random(n, random_state=seed).as_matrix()
    s1 = Rotation.random(n, random_state=seed + 1).as_matrix()
    return time, t10, s1


def _ezc3d_file(path, *, rate=FS, points=None, point_labels=(), rotations=None,
                rotation_labels=()):
    """Write a C3D directly with ezc3d, independently of write_c3d."""
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([rate])
    if points is None:
        n = rotations.shape[-1]
        points = np.zeros((3, 0, n))
    pts = np.ones((4,) + points.shape[1:])
    pts[:3] = points
    c["parameters"]["POINT"]["LABELS"]["value"] = list(point_labels)
    c["data"]["points"] = pts
    if rotations is not None:
        c["data"]["rotations"] = rotations
        c.add_parameter("ROTATION", "LABELS", list(rotation_labels))
    c.write(str(path))


@pytest.mark.parametrize("content, kw", [
    ("ROTATION section", {}),
    ("ROTATION section", {"markers": False}),
    ("markers", {"rotations": False}),
])
@pytest.mark.parametrize("synthetic", [False, True])
def test_round_trip_matches_sensor_export(tmp_path, content, kw, synthetic):
    time, t10, s1 = _recording()
    write_c3d(tmp_path / "trial.c3d", time, t10, s1, synthetic=synthetic, **kw)
    write_sensor_export(tmp_path / "trial.exp", time, t10, s1)
    ds = read_c3d(tmp_path / "trial.c3d")
    ref = read_sensor_export(tmp_path / "trial.exp")

    assert ds.attrs["format"] == "C3D"
    assert ds.attrs["c3d_content"] == content
    assert ds.attrs["synthetic"] == int(synthetic)
    assert ds.attrs["sampling_rate_hz"] == pytest.approx(FS)
    assert ds["rotation"].dims == ref["rotation"].dims
    assert list(ds["sensor"].values) == list(ref["sensor"].values)
    np.testing.assert_allclose(ds["time"].values, ref["time"].values, atol=1e-9)
    np.testing.assert_allclose(ds["rotation"].values, ref["rotation"].values, atol=1e-5)
    # and against the matrices themselves, so a transpose shared by both paths would show
    np.testing.assert_allclose(ds["rotation"].sel(sensor="T10").values, t10, atol=1e-5)
    np.testing.assert_allclose(ds["rotation"].sel(sensor="S1").values, s1, atol=1e-5)


def test_markers_give_sensor_to_lab_matrix(tmp_path):
    """Independent of write_c3d: markers placed along known sensor axes.

    The Y marker is off the y axis (only in the x-y plane), so Gram-Schmidt is exercised.
    """
    n = 5
    true = Rotation.random(n, random_state=3).as_matrix()
    true[0] = Rotation.from_euler("z", 90, degrees=True).as_matrix()  # x axis → lab +y
    origin = np.array([120.0, -40.0, 800.0])
    x_axis, y_axis = true[:, :, 0], true[:, :, 1]  # columns = sensor axes in the lab
    markers = []
    for o in (origin, origin + 300.0):
        markers += [np.tile(o, (n, 1)), o + 80.0 * x_axis, o + 50.0 * x_axis + 30.0 * y_axis]
    points = np.stack(markers, axis=1).transpose(2, 1, 0)  # (xyz, marker, frame)
    labels = ["T10_O", "T10_X", "T10_Y", "S1_O", "S1_X", "S1_Y"]
    _ezc3d_file(tmp_path / "m.c3d", points=points, point_labels=labels)

    ds = read_c3d(tmp_path / "m.c3d")
    assert ds.attrs["c3d_content"] == "markers"
    got = ds["rotation"].sel(sensor="T10").values
    np.testing.assert_allclose(got, true, atol=1e-5)
    # R21 = 1: the sensor x axis is the lab y axis (rows as in the export: R11 R12 R13 / R21 ..)
    assert ds["rotation"].sel(sensor="T10", row=2, col=1).values[0] == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(ds["rotation"].sel(sensor="S1").values, true, atol=1e-5)


def test_rotation_section_rows_and_labels(tmp_path):
    """Independent of write_c3d: the 3×3 block is taken as [row, col], by label."""
    n = 4
    t10 = Rotation.random(n, random_state=11).as_matrix()
    s1 = Rotation.random(n, random_state=12).as_matrix()
    rot = np.zeros((4, 4, 3, n))
    rot[3, 3] = 1.0
    rot[:3, :3, 0] = np.eye(3)[:, :, None]  # an unrelated segment first
    rot[:3, :3, 1] = np.moveaxis(s1, 0, -1)
    rot[:3, :3, 2] = np.moveaxis(t10, 0, -1)
    rot[:3, 3, :, :] = 7.0  # translation, ignored
    _ezc3d_file(tmp_path / "r.c3d", rotations=rot, rotation_labels=["PELVIS", "S1", "T10"])

    ds = read_c3d(tmp_path / "r.c3d")
    assert ds.attrs["c3d_content"] == "ROTATION section"
    np.testing.assert_allclose(ds["rotation"].sel(sensor="T10").values, t10, atol=1e-6)
    np.testing.assert_allclose(ds["rotation"].sel(sensor="S1").values, s1, atol=1e-6)


@pytest.mark.parametrize("kw", [{}, {"rotations": False}])
def test_custom_labels_and_first_frame(tmp_path, kw):
    time, t10, s1 = _recording(t0=2.5)
    write_c3d(tmp_path / "t.c3d", time, t10, s1, **kw)
    with pytest.raises(InputError):
        read_c3d(tmp_path / "t.c3d", t10="S1", s1="S1")
    ds = read_c3d(tmp_path / "t.c3d", t10="S1", s1="T10")  # swapped on purpose
    np.testing.assert_allclose(ds["rotation"].sel(sensor="T10").values, s1, atol=1e-6)
    np.testing.assert_allclose(ds["time"].values, time, atol=1e-9)
    assert ds["time"].values[0] == pytest.approx(2.5)


def test_missing_label_lists_labels_present(tmp_path):
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, rotations=False)
    with pytest.raises(InputError) as err:
        read_c3d(path, t10="T12")
    msg = str(err.value)
    assert err.value.source == str(path)
    assert "T12_O" in msg and "T12_X" in msg and "T12_Y" in msg
    for present in ("T10_O", "T10_X", "T10_Y", "S1_O", "S1_X", "S1_Y"):
        assert present in msg


def test_missing_rotation_label_falls_back_and_lists(tmp_path):
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, markers=False)
    with pytest.raises(InputError) as err:
        read_c3d(path, s1="L5")
    msg = str(err.value)
    assert "'L5'" in msg and "ROTATION: T10, S1" in msg


@pytest.mark.parametrize("content", [
    np.random.default_rng(0).bytes(4096),
    b"",
    b"time\tT10_R11\n0.00\t1.0\n" * 50,
    b"\x02\x50" + bytes(3000),
])
def test_corrupt_file_is_input_error(tmp_path, content):
    path = tmp_path / "broken.c3d"
    path.write_bytes(content)
    with pytest.raises(InputError) as err:
        read_c3d(path)
    assert err.value.source == str(path)


@pytest.mark.parametrize("kw", [{}, {"rotations": False}, {"markers": False}])
@pytest.mark.parametrize("keep", [0.3, 0.6, 0.8])
def test_truncated_file_is_input_error(tmp_path, kw, keep):
    """ezc3d aborts the process on a file cut inside its ROTATION section; the reader
    must refuse truncated files before ezc3d sees them."""
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, **kw)
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * keep)])
    with pytest.raises(InputError):
        read_c3d(path)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_c3d(tmp_path / "absent.c3d")
    with pytest.raises(InputError, match="directory"):
        read_c3d(tmp_path)


@pytest.mark.parametrize("frame", [0, 17, N - 1])
def test_nan_marker_frame_is_named(tmp_path, frame):
    time, t10, s1 = _recording()
    s1[frame] = np.nan
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, rotations=False)
    with pytest.raises(InputError) as err:
        read_c3d(path)
    assert err.value.where == f"frame {frame + 1}"
    # O stays at the origin; X and Y are NaN: exactly those two are named as missing
    assert "marker(s) S1_X, S1_Y missing" in err.value.problem
    assert "T10" not in err.value.problem and "S1_O" not in err.value.problem
    assert f"frame {frame + 1}" in str(err.value)


def test_nan_rotation_frame_is_named(tmp_path):
    time, t10, s1 = _recording()
    t10[9, 1, 2] = np.nan
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, markers=False)
    with pytest.raises(InputError) as err:
        read_c3d(path)
    assert err.value.where == "frame 10"
    assert "T10" in err.value.problem


def test_collinear_markers_are_refused(tmp_path):
    time, t10, s1 = _recording()
    t10[4, :, 1] = t10[4, :, 0]  # y marker on the x axis
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, rotations=False)
    with pytest.raises(InputError, match="collinear") as err:
        read_c3d(path)
    assert err.value.where == "frame 5"


@pytest.mark.parametrize("fs", [50.0, 120.0, 200.0])
def test_wrong_rate_is_input_error(tmp_path, fs):
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1)
    assert read_c3d(path, fs=FS).attrs["sampling_rate_hz"] == FS
    with pytest.raises(InputError, match=rf"100 Hz.*expected {fs:g} Hz"):
        read_c3d(path, fs=fs)


def test_file_rate_is_default_and_used_for_time(tmp_path):
    n = 40
    time = np.arange(n) / 60.0
    t10 = Rotation.random(n, random_state=5).as_matrix()
    write_c3d(tmp_path / "t.c3d", time, t10, t10)
    ds = read_c3d(tmp_path / "t.c3d")
    assert ds.attrs["sampling_rate_hz"] == pytest.approx(60.0)
    np.testing.assert_allclose(ds["time"].values, time, atol=1e-9)


def test_write_is_atomic_and_validates(tmp_path):
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    with pytest.raises(ValueError):
        write_c3d(path, time, t10[:-1], s1)
    with pytest.raises(ValueError):
        write_c3d(path, np.r_[time[:10], time[11:]], t10[1:], s1[1:])  # gap
    assert list(tmp_path.iterdir()) == []
    write_c3d(path, time, t10, s1)
    assert [p.name for p in tmp_path.iterdir()] == ["t.c3d"]


def test_inconsistent_parameter_section_is_input_error(tmp_path):
    """A parameter record turned into a bogus group makes ezc3d 1.7 segfault; the reader
    must refuse the file before ezc3d parses it."""
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1)
    data = bytearray(path.read_bytes())
    at = data.index(b"ROTATION") - 1  # group record: [nchar][-id]ROTATION
    group_id = 256 - data[at]
    assert data[at - 1] == len("ROTATION") and 0 < group_id < 128
    rec = data.index(bytes([12, group_id]) + b"DESCRIPTIONS", at)
    data[rec + 1] = 0xE0  # negative id: read as a group whose description overruns
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="damaged C3D") as err:
        read_c3d(path)
    assert err.value.source == str(path)


def test_package_entry_points_dispatch_to_c3d(tmp_path):
    from trunkdyn.io import read_c3d as lazy_read_c3d, read_recording

    time, t10, s1 = _recording()
    path = tmp_path / "trial.c3d"
    write_c3d(path, time, t10, s1, synthetic=True)
    for ds in (lazy_read_c3d(path, fs=FS), read_recording(path)):
        assert ds.attrs["format"] == "C3D" and ds.attrs["synthetic"] == 1
        np.testing.assert_allclose(ds["rotation"].sel(sensor="S1").values, s1, atol=1e-6)
