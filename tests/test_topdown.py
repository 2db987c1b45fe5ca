"""Top-down inverse dynamics above L5/S1 (trunkdyn.topdown) on the real stoop lift."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from trunkdyn.errors import InputError
from trunkdyn.io import read_c3d
from trunkdyn.topdown import SEGMENTS, top_down

LIFT = Path(__file__).parent / "data" / "stoop_lift_15kg.c3d"
G = 9.80665


@pytest.fixture(scope="module")
def lift():
    return read_c3d(LIFT)


def _static(content, frame: int, n: int = 60, shift=None):
    """The recording's posture at ``frame`` held for ``n`` frames, every marker moved by
    ``shift(t)`` (mm, shape (n, 3)) where given."""
    t = np.arange(n) / content.rate
    pts = np.repeat(content.points[frame:frame + 1], n, axis=0)
    if shift is not None:
        pts = pts + np.asarray(shift(t))[:, None, :]
    return dataclasses.replace(content, points=pts)


def test_a_body_in_free_fall_needs_no_moment_at_the_joint(lift):
    """Every marker falling at g: a − g = 0 for every segment and the load, so the joint
    carries nothing, whatever the posture (here the lift's deepest flexion)."""
    deep = int(np.argmax(top_down(lift, mass_kg=81.7).moment_N_m))
    n = 60
    fall = _static(lift, deep, n, lambda t: np.stack([0 * t, 0 * t, -0.5 * G * t ** 2 * 1e3], 1))
    still = _static(lift, deep, n)
    moving = top_down(fall, mass_kg=81.7, load_kg=15.0)
    held = top_down(still, mass_kg=81.7, load_kg=15.0)
    inner = slice(15, n - 15)                   # away from the filter's ends
    assert np.abs(moving.moment_N_m[inner]).max() < 0.5
    assert held.moment_N_m[inner].min() > 150.0   # the same posture, held: a large moment


def test_a_uniform_velocity_changes_nothing(lift):
    n = 60
    drift = _static(lift, 40, n, lambda t: np.stack([400 * t, -200 * t, 100 * t], 1))
    still = _static(lift, 40, n)
    a, b = (top_down(c, mass_kg=81.7, load_kg=15.0).moment_N_m[15:-15] for c in (drift, still))
    np.testing.assert_allclose(a, b, atol=1e-3)             # the filter's end transients, decayed


def test_the_load_adds_its_weight_times_its_horizontal_lever(lift):
    """A held posture: the load's share is 15 kg × g × the horizontal distance, forwards of
    L5/S1, of the fingers' midpoint."""
    still = _static(lift, 0, 60)
    r = top_down(still, mass_kg=81.7, load_kg=15.0)
    p = {lab: still.points[0, still.point_labels.index(lab)] * 1e-3
         for lab in ("LASI", "RASI", "LFIN", "RFIN")}
    right = p["RASI"] - p["LASI"]
    right[2] = 0.0
    right /= np.linalg.norm(right)
    forward = np.cross([0.0, 0.0, 1.0], right)
    lever = (0.5 * (p["LFIN"] + p["RFIN"]) - r.lumbar_joint_m[30]) @ forward
    assert lever > 0.1                                       # the box is in front
    share = (r.moment_N_m - r.moment_without_load_N_m)[30]
    assert share == pytest.approx(15.0 * G * lever, rel=2e-3)


def test_the_lift_needs_an_extension_moment_peaking_in_deep_flexion(lift):
    r = top_down(lift, mass_kg=81.7, load_kg=15.0)
    assert r.segment_mass_kg["torso"] == pytest.approx(SEGMENTS["male"]["torso"][0] * 81.7)
    assert sum(r.segment_mass_kg.values()) == pytest.approx(81.7 * (0.333 + 0.067 + 2 * 0.047))
    peak = int(np.argmax(r.moment_N_m))
    assert 0.2 * r.time_s.size < peak < 0.8 * r.time_s.size  # mid-lift, not at an end
    assert r.moment_N_m.min() > 0 and r.peak_N_m > 1.3 * r.moment_without_load_N_m.max()


def test_missing_markers_and_bad_arguments_are_input_errors(lift):
    labels = tuple("X" + lab if lab in ("LFIN", "RELB") else lab for lab in lift.point_labels)
    with pytest.raises(InputError, match="RELB, LFIN"):
        top_down(dataclasses.replace(lift, point_labels=labels), mass_kg=81.7)
    with pytest.raises(InputError, match="sex"):
        top_down(lift, mass_kg=81.7, sex="other")
    with pytest.raises(InputError, match="body mass"):
        top_down(lift, mass_kg=0.0)


def test_the_command_prints_the_peak_and_writes_the_moment(cli, tmp_path):
    import json

    out = tmp_path / "m.csv"
    res = cli("top-down", LIFT, "--mass-kg", "81.7", "--load-kg", "15", "--out", out, "--json")
    assert res.returncode == 0, res.stderr
    summ = json.loads(res.stdout)
    r = top_down(read_c3d(LIFT), mass_kg=81.7, load_kg=15.0)
    assert summ["peak_l5s1_moment_Nm"] == pytest.approx(r.peak_N_m, rel=1e-12)
    table = np.loadtxt(out, delimiter=",", skiprows=2)
    np.testing.assert_allclose(table[:, 1], r.moment_N_m, atol=1e-6)
    bad = cli("top-down", Path(__file__).parent / "data" / "gait_small.c3d", "--mass-kg", "70")
    assert bad.returncode == 2 and "LPSI, RPSI" in bad.stderr and "Traceback" not in bad.stderr


def _forward_up(content, frame, r):
    """(forward, up) of lab points relative to L5/S1 at ``frame``: forward horizontal and
    perpendicular to the pelvis's medio-lateral axis."""
    lab = list(content.point_labels)
    right = content.points[frame, lab.index("RASI")] - content.points[frame, lab.index("LASI")]
    right[2] = 0.0
    right /= np.linalg.norm(right)
    forward = np.cross([0.0, 0.0, 1.0], right)

    def at(point_m):
        d = np.asarray(point_m) - r.lumbar_joint_m[frame]
        return float(d @ forward), float(d[2])
    return at, lambda name: at(content.points[frame, lab.index(name)] * 1e-3)


def test_the_centres_lie_where_the_body_is(lift):
    """Upright (the first frame): L5/S1 between the ASIS and PSIS and below them, the
    cervical joint in front of C7 and just above the C7-notch line, the torso's centre of
    mass between the back (T10) and front (STRN) markers and between L5/S1 and C7, the
    head's above C7, and each arm segment's centre on its segment at its tabulated fraction
    from the proximal end."""
    r = top_down(lift, mass_kg=81.7)
    at, marker = _forward_up(lift, 0, r)
    asis, psis = marker("RASI"), marker("RPSI")
    assert psis[0] < 0.0 < asis[0]
    c7, notch, t10, strn = marker("C7"), marker("CLAV"), marker("T10"), marker("STRN")
    cervical, torso = at(r.centres_m["cervical"][0]), at(r.centres_m["torso"][0])
    assert c7[0] < cervical[0] < notch[0]
    line = c7[1] + (notch[1] - c7[1]) * (cervical[0] - c7[0]) / (notch[0] - c7[0])
    assert cervical[1] > line                            # 8° above the C7-notch line
    assert t10[0] < torso[0] < strn[0] and 0.0 < torso[1] < c7[1]
    # along the torso's axis 42 % of the way from the cervical joint to L5/S1, and 3.6 % of
    # its length behind that axis (Dumas et al. 2007a: -3.6, -42.0 % in X forward, Y up)
    axis = np.subtract(cervical, (0.0, 0.0))
    length = np.hypot(*axis)
    rel = np.subtract(torso, cervical)
    along = -(rel @ axis) / length ** 2
    behind = (rel @ np.array([axis[1], -axis[0]])) / length ** 2
    assert along == pytest.approx(0.420, abs=0.01)
    assert behind == pytest.approx(-0.036, abs=0.01)
    assert at(r.centres_m["head"][0])[1] > c7[1]
    lab = list(lift.point_labels)
    p = {m: lift.points[0, lab.index(m)] * 1e-3 for m in ("LELB", "LWRA", "LWRB", "LFIN")}
    wrist = 0.5 * (p["LWRA"] + p["LWRB"])
    for name, prox, dist in (("forearm", p["LELB"], wrist), ("hand", wrist, p["LFIN"])):
        frac = SEGMENTS["male"][name][1][1]
        np.testing.assert_allclose(r.centres_m[f"{name}_L"][0], prox - frac * (dist - prox),
                                   atol=1e-12)
        assert 0 < -frac < 1                              # between the joints
