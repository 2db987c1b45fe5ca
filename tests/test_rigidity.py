"""Marker quality (trunkdyn.segments.rigidity): frames in which a segment's markers are not
rigid become gaps, on a real stoop lift (tests/data, Millard et al. 2017)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from trunkdyn.errors import InputError
from trunkdyn.io import read_c3d
from trunkdyn.kinematics import lumbar_angles
from trunkdyn.segments.recording import c3d_recording
from trunkdyn.segments.rigidity import outlier_frames

LIFT = Path(__file__).parent / "data" / "stoop_lift_15kg.c3d"


@pytest.fixture(scope="module")
def lift():
    return read_c3d(LIFT)


def _moved(content, label: str, frames, offset_mm):
    """The recording with marker ``label`` moved by ``offset_mm`` (x, y, z) in ``frames``."""
    points = content.points.copy()
    k = [label_key for label_key, lab in enumerate(content.point_labels) if lab == label][0]
    points[frames, k] += np.asarray(offset_mm, float)
    return dataclasses.replace(content, points=points)


def test_the_real_lift_is_rigid(lift):
    ds = c3d_recording(lift)
    assert json.loads(ds.attrs["rigid_outlier_frames"]) == []
    assert ds.attrs["rigid_tolerance_mm"] == 30.0


def test_a_displaced_marker_is_a_gap_and_the_angles_have_no_spike(lift):
    """C7 moved 150 mm in one frame: without the check the angles jump there; with it the
    frame is a gap of the thorax's markers, filled, and the angles are the clean
    recording's within a tenth of a degree."""
    def degrees(content, **kw):
        return np.rad2deg(lumbar_angles(c3d_recording(content, **kw)))

    clean = degrees(lift)
    bad = _moved(lift, "C7", [80], (0.0, 150.0, 0.0))
    unchecked = degrees(bad, rigid_tolerance_mm=1e9)
    assert np.abs(unchecked - clean).max() > 5.0             # the spike the check removes
    ds = c3d_recording(bad)
    assert json.loads(ds.attrs["rigid_outlier_frames"]) == [["thorax", 81, 81]]
    assert np.abs(np.rad2deg(lumbar_angles(ds)) - clean).max() < 0.1


def test_a_long_run_of_non_rigid_frames_is_an_input_error_naming_them(lift):
    bad = _moved(lift, "LASI", list(range(60, 75)), (80.0, 0.0, 0.0))  # 0.3 s at 50 Hz
    with pytest.raises(InputError, match=r"not rigid in pelvis frames 61-75.*30 mm"):
        c3d_recording(bad)


def test_random_damage_to_the_data_block_leaves_no_spike(lift, tmp_path):
    """50 random bytes of the file's data block overwritten (a fixed seed): the frames whose
    cluster distances moved by more than the tolerance are gaps, and the flexion angle
    steps from frame to frame no more than the clean lift's largest step (0.8 degrees)
    allows, with a quarter of margin; without the check it jumps by tens of degrees."""
    raw = bytearray(LIFT.read_bytes())
    start = 512 * (int.from_bytes(raw[16:18], "little") - 1)
    rng = np.random.default_rng(2)
    for pos in rng.integers(start, len(raw), 50):
        raw[pos] = rng.integers(0, 256)
    damaged = tmp_path / "damaged.c3d"
    damaged.write_bytes(bytes(raw))
    content = read_c3d(damaged)
    unchecked = np.rad2deg(lumbar_angles(c3d_recording(content, rigid_tolerance_mm=1e9))[:, 0])
    assert np.abs(np.diff(unchecked)).max() > 30.0
    ds = c3d_recording(content)
    assert json.loads(ds.attrs["rigid_outlier_frames"])         # some frames were caught
    flex = np.rad2deg(lumbar_angles(ds)[:, 0])
    clean = np.rad2deg(lumbar_angles(c3d_recording(lift))[:, 0])
    assert np.abs(np.diff(flex)).max() < 1.25 * np.abs(np.diff(clean)).max()


def test_outlier_frames_in_metres_and_without_enough_frames():
    rng = np.random.default_rng(0)
    base = {"a": np.zeros((20, 3)), "b": np.tile([0.2, 0.0, 0.0], (20, 1)),
            "c": np.tile([0.0, 0.25, 0.0], (20, 1))}
    pts = {k: v + 1e-4 * rng.standard_normal(v.shape) for k, v in base.items()}
    pts["b"][7] += [0.05, 0.0, 0.0]                              # 50 mm, in metres
    assert np.flatnonzero(outlier_frames(pts, 30.0, unit_mm=1000.0)).tolist() == [7]
    assert not outlier_frames(pts, 30.0, unit_mm=1.0).any()      # read as mm: 0.05 mm
    few = {k: v[:2] for k, v in pts.items()}
    assert not outlier_frames(few, 1e-9, unit_mm=1000.0).any()  # no median from two frames
