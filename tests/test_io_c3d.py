"""C3D reader and writer (trunkdyn.io.c3d, trunkdyn.io.c3d_check): what a file holds."""

from __future__ import annotations

import struct

import ezc3d
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trunkdyn.errors import InputError
from trunkdyn.io.c3d import read_c3d, write_c3d

from .conftest import ROOT

DATA = ROOT / "tests" / "data"
FS = 100.0
N = 60


def _recording(seed: int = 7, n: int = N, t0: float = 0.0):
    time = t0 + np.arange(n) / FS
    t10 = Rotation.random(n, random_state=seed).as_matrix()
    s1 = Rotation.random(n, random_state=seed + 1).as_matrix()
    return time, t10, s1


def ezc3d_file(path, *, rate=FS, points=None, point_labels=(), rotations=None,
               rotation_labels=(), residuals=None):
    """Write a C3D directly with ezc3d, independently of write_c3d.

    ``points`` (3, marker, frame); ``rotations`` (4, 4, segment, frame); ``residuals``
    (marker, frame), -1 for an invalid sample."""
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([rate])
    if points is None:
        n = rotations.shape[-1]
        points = np.zeros((3, 0, n))
    pts = np.ones((4,) + points.shape[1:])
    pts[:3] = points
    c["parameters"]["POINT"]["LABELS"]["value"] = list(point_labels)
    c["data"]["points"] = pts
    if residuals is not None:
        c["data"]["meta_points"]["residuals"] = residuals[None].astype(float)
    if rotations is not None:
        c["data"]["rotations"] = rotations
        c.add_parameter("ROTATION", "LABELS", list(rotation_labels))
    c.write(str(path))


def test_points_and_rotations_as_arrays(tmp_path):
    """Independent of write_c3d: positions come back (frame, marker, xyz), the 3×3 block
    of each segment [row, col], invalid samples NaN, labels stripped, time base."""
    n = 7
    rng = np.random.default_rng(0)
    points = rng.normal(0, 500, (3, 2, n))
    res = np.zeros((2, n))
    res[1, 3] = -1.0                                              # invalid sample
    mats = Rotation.random(n, random_state=2).as_matrix()
    rot = np.zeros((4, 4, 2, n))
    rot[3, 3] = 1.0
    rot[:3, :3, 0] = np.eye(3)[:, :, None]
    rot[:3, :3, 1] = np.moveaxis(mats, 0, -1)
    rot[:3, 3] = 9.0                                              # translation, ignored
    ezc3d_file(tmp_path / "r.c3d", points=points, point_labels=[" A ", "Subj:B"],
               residuals=res, rotations=rot, rotation_labels=["world", "pelvis_4X4"])
    c = read_c3d(tmp_path / "r.c3d")
    assert c.point_labels == ("A", "Subj:B") and c.rotation_labels == ("world", "pelvis_4X4")
    assert c.points.shape == (n, 2, 3) and c.rotations.shape == (n, 2, 3, 3)
    np.testing.assert_allclose(c.points[:, 0], points[:, 0].T, rtol=1e-6)
    assert np.isnan(c.points[3, 1]).all() and np.isfinite(np.delete(c.points[:, 1], 3, 0)).all()
    np.testing.assert_allclose(c.rotations[:, 1], mats, atol=1e-6)
    assert c.rate == FS and c.rotation_rate == FS and c.first_frame == 0
    assert c.frames.frames == n and c.frames.basis == "POINT:FRAMES"
    assert c.synthetic == 0 and c.point_units == "mm"


@pytest.mark.parametrize("synthetic", [False, True])
def test_write_c3d_round_trip(tmp_path, synthetic):
    time, t10, s1 = _recording(t0=2.5)
    write_c3d(tmp_path / "t.c3d", time, t10, s1, synthetic=synthetic)
    c = read_c3d(tmp_path / "t.c3d")
    assert c.synthetic == int(synthetic)
    assert c.first_frame == 250 and c.frame_label(0) == "frame 251"
    assert c.point_labels == ("T10_O", "T10_X", "T10_Y", "S1_O", "S1_X", "S1_Y")
    np.testing.assert_allclose(c.rotations[:, 0], t10, atol=1e-6)
    np.testing.assert_allclose(c.rotations[:, 1], s1, atol=1e-6)
    np.testing.assert_allclose(c.points[:, 1] - c.points[:, 0], 100.0 * t10[:, :, 0], atol=1e-3)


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
@pytest.mark.parametrize("keep", [0.3, 0.47, 0.6, 0.8])
def test_truncated_file_is_refused_or_read_as_its_whole_frames(tmp_path, kw, keep):
    """ezc3d aborts the process on a file cut inside its ROTATION section; the reader
    must refuse truncated files before ezc3d sees them. A markers-only file that happens
    to end on a frame boundary inside a 512-byte block is read as the frames it holds
    (the rule that reads an Optotrak export whose header declares more frames than it holds), and then those frames are the originals."""
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, **kw)
    whole = read_c3d(path)
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * keep)])
    try:
        c = read_c3d(path)
    except InputError as exc:
        assert "truncated" in str(exc)
        return
    assert kw == {"rotations": False} and c.frames.basis == "file length"
    assert 0 < c.frames.frames < N and len(data[:int(len(data) * keep)]) % 512
    np.testing.assert_array_equal(c.points, whole.points[:c.frames.frames])


def test_cut_on_a_frame_boundary_inside_a_block_is_read_and_on_a_block_refused(tmp_path):
    time, t10, s1 = _recording()
    path = tmp_path / "t.c3d"
    write_c3d(path, time, t10, s1, rotations=False)              # 6 markers: 96 bytes/frame
    data = path.read_bytes()
    start = 3 * 512                                               # POINT:DATA_START = 4
    assert read_c3d(path).frames.frames == N
    (tmp_path / "a.c3d").write_bytes(data[:start + 8 * 96])      # 2304 bytes: inside a block
    assert read_c3d(tmp_path / "a.c3d").points.shape == (8, 6, 3)
    (tmp_path / "b.c3d").write_bytes(data[:start + 16 * 96])     # 3072 bytes: 6 whole blocks
    with pytest.raises(InputError, match="truncated"):
        read_c3d(tmp_path / "b.c3d")
    (tmp_path / "c.c3d").write_bytes(data[:start + 8 * 96 + 50])  # inside a frame
    with pytest.raises(InputError, match="POINT:FRAMES declares 60 frames"):
        read_c3d(tmp_path / "c.c3d")


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_c3d(tmp_path / "absent.c3d")
    with pytest.raises(InputError, match="directory"):
        read_c3d(tmp_path)


def _frames_record(data: bytes) -> int:
    """Byte offset of the int16 value of POINT:FRAMES in a file written by ezc3d."""
    i = data.index(b"FRAMES")
    assert data[i + 6 + 2] == 2 and data[i + 6 + 3] == 0            # int16, scalar
    return i + 6 + 4


@pytest.mark.parametrize("header, frames_param, basis", [
    (1149, None, "POINT:FRAMES"),          # header wrong, POINT:FRAMES right
    (None, 1149, "header"),                # POINT:FRAMES wrong, header right
])
def test_header_and_point_frames_disagree(tmp_path, header, frames_param, basis):
    """The count that the file's length confirms is used, and exactly that many frames
    are returned (ezc3d alone reads the padding of the last block as 3 more frames when
    POINT:FRAMES is too large)."""
    n = 29
    rng = np.random.default_rng(1)
    pts = rng.normal(0, 100, (3, 3, n))
    ezc3d_file(tmp_path / "ok.c3d", points=pts, point_labels=["A", "B", "C"])
    data = bytearray((tmp_path / "ok.c3d").read_bytes())
    if header is not None:
        data[8:10] = struct.pack("<H", header)
    if frames_param is not None:
        at = _frames_record(data)
        data[at:at + 2] = struct.pack("<h", frames_param)
    (tmp_path / "bad.c3d").write_bytes(bytes(data))
    c = read_c3d(tmp_path / "bad.c3d")
    assert c.frames.basis == basis and c.points.shape == (n, 3, 3)
    np.testing.assert_allclose(c.points, np.moveaxis(pts, (0, 1, 2), (2, 1, 0)), rtol=1e-6)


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


def test_package_entry_point_is_lazy(tmp_path):
    from trunkdyn.io import read_c3d as lazy_read_c3d

    time, t10, s1 = _recording()
    write_c3d(tmp_path / "trial.c3d", time, t10, s1, synthetic=True)
    c = lazy_read_c3d(tmp_path / "trial.c3d")
    assert c.synthetic == 1
    np.testing.assert_allclose(c.rotations[:, 1], s1, atol=1e-6)
