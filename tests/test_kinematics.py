"""Kinematics: Euler convention, relative rotation, filter, cycles, resampling."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.spatial.transform import Rotation

from trunkdyn import kinematics as kin
from trunkdyn.errors import InputError
from trunkdyn.config import Synth
from trunkdyn.synth import simulate_trial, trial_rotations


def _dataset(t10, s1, fs=100.0):
    n = t10.shape[0]
    return xr.Dataset({"rotation": (("sensor", "time", "row", "col"), np.stack([t10, s1]))},
                      coords={"sensor": ["T10", "S1"], "time": np.arange(n) / fs},
                      attrs={"sampling_rate_hz": fs, "source": "test"})


def test_euler_angles_match_scipy_zyx():
    r = Rotation.random(200, random_state=np.random.default_rng(0))
    ours = kin.euler_angles(r.as_matrix())
    ref = r.as_euler("ZYX")
    np.testing.assert_allclose(ours, ref, atol=1e-12)


def test_relative_rotation_removes_pelvis_motion():
    p = Synth()
    sim = simulate_trial(p, 2, "before", "asymmetric", "free", 1)
    t10, s1 = trial_rotations(Synth(noise_deg=0.0), sim)
    ang = kin.lumbar_angles(_dataset(t10, s1))
    lum = Rotation.from_euler("ZYX", sim["lumbar"])
    ref = (lum[0].inv() * lum).as_euler("ZYX")
    np.testing.assert_allclose(ang, ref, atol=1e-9)


def test_appendix_b_variant_equals_relative_only_for_a_still_pelvis():
    n = 500
    rng = np.random.default_rng(4)
    lum = Rotation.from_euler("ZYX", np.column_stack([
        np.linspace(0, 1.0, n), 0.2 * np.sin(np.linspace(0, 6, n)), 0.3 * np.sin(np.linspace(0, 4, n))]))
    mount = Rotation.random(random_state=rng)
    still = mount * Rotation.identity(n)
    ds_still = _dataset((still * lum).as_matrix(), still.as_matrix())
    np.testing.assert_allclose(kin.lumbar_angles(ds_still, angles="appendix_b"),
                               kin.lumbar_angles(ds_still), atol=1e-9)
    pelvis = mount * Rotation.from_euler("ZYX", np.column_stack([
        np.linspace(0, 0.4, n), np.zeros(n), 0.2 * np.linspace(0, 1, n)]))
    ds_moving = _dataset((pelvis * lum).as_matrix(), pelvis.as_matrix())
    diff = np.abs(kin.lumbar_angles(ds_moving, angles="appendix_b") - kin.lumbar_angles(ds_moving))
    assert diff.max() > np.radians(1.0)
    with pytest.raises(InputError, match="unknown angle method"):
        kin.lumbar_angles(ds_moving, angles="nope")


def test_orthonormalize_projects_to_rotation():
    r = Rotation.random(10, random_state=np.random.default_rng(1)).as_matrix()
    noisy = r + 1e-3 * np.random.default_rng(2).standard_normal(r.shape)
    q = kin.orthonormalize(noisy)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", q, q), np.broadcast_to(np.eye(3), q.shape),
                               atol=1e-12)
    assert np.abs(q - r).max() < 3e-3


def test_lowpass_zero_phase_and_cutoff():
    from scipy import signal

    fs = 100.0
    t = np.arange(6000) / fs
    core = slice(500, -500)
    slow = np.sin(2 * np.pi * 0.5 * t)
    np.testing.assert_allclose(kin.lowpass(slow, fs)[core], slow[core], atol=1e-3)  # no lag
    b, a = signal.butter(2, 10 / 50)
    for f in (10.0, 30.0):
        tone = np.sin(2 * np.pi * f * t)
        gain = np.std(kin.lowpass(tone, fs)[core]) / np.std(tone[core])
        # filtfilt applies |H|² of the 2nd-order design; at the cut-off that is 1/2.
        h = np.abs(signal.freqz(b, a, worN=[f], fs=fs)[1][0]) ** 2
        assert gain == pytest.approx(h, rel=0.01)
        if f == 10.0:
            assert gain == pytest.approx(0.5, abs=0.01)
    with pytest.raises(InputError, match="Nyquist"):
        kin.lowpass(slow, fs, cutoff_hz=60.0)


def test_cycle_detection_finds_every_synthetic_cycle():
    p = Synth()
    sim = simulate_trial(p, 3, "before", "symmetric", "constrained", 1)
    flex = kin.lowpass(sim["lumbar"], p.fs_hz)[:, 0]
    bounds = kin.detect_cycles(flex, p.fs_hz)
    from trunkdyn.synth.cohort import subject_parameters
    period = subject_parameters(p, 3)["period_s"]
    # Every interior upright instant of the reference is found, one per period.
    durations = np.diff(bounds) / p.fs_hz
    assert np.allclose(durations, period, rtol=0.15)
    assert len(bounds) - 1 >= 30
    assert abs(len(bounds) - p.duration_s / period) <= 1.0


def test_select_cycles_drops_fewer_in_a_short_trial_and_refuses_below_keep():
    b = np.arange(40) * 190                       # 39 cycles: 5 + 20 + 5 fit
    assert kin.select_cycles(b[:31]) == (5 * 190, 25 * 190, 5, 5)
    # A paced minute at the 2-s metronome: 28 complete cycles; 4 dropped at each end.
    assert kin.select_cycles(b[:29]) == (4 * 190, 24 * 190, 4, 4)
    # 27: one more off the start than the end; 20: none dropped.
    assert kin.select_cycles(b[:28])[2:] == (4, 3)
    assert kin.select_cycles(b[:21]) == (0, 20 * 190, 0, 0)
    with pytest.raises(InputError, match="found 19 complete movement cycles, need at least 20"):
        kin.select_cycles(b[:20])
    with pytest.raises(InputError, match="found 0 complete"):
        kin.select_cycles(np.array([], dtype=int))


@pytest.mark.parametrize("period", [0.53, 1.1, 1.87, 2.0, 3.2])
def test_detect_period_finds_the_period_of_an_uneven_cycle(period):
    """A flexion-like cycle (fast rise, slow return, a second harmonic, noise) at 100 Hz:
    the detected period is the true one to 1 %, not a multiple or a half of it."""
    fs = 100.0
    t = np.arange(int(30 * period * fs)) / fs
    rng = np.random.default_rng(4)
    ph = 2 * np.pi * t / period + 0.05 * np.cumsum(rng.standard_normal(t.size)) / np.sqrt(fs)
    f = 30 * (1 - np.cos(ph)) + 6 * np.sin(2 * ph + 0.4) + rng.normal(0, 0.5, t.size)
    assert kin.detect_period(f, fs) == pytest.approx(period, rel=0.01)
    bounds = kin.detect_cycles(f, fs, cycle_period_s=None)
    assert abs(len(bounds) - 30) <= 1


def test_detect_period_refuses_a_signal_without_repetition():
    with pytest.raises(InputError, match="does not repeat|does not vary"):
        kin.detect_period(np.linspace(0, 1, 500) ** 2, 100.0)
    with pytest.raises(InputError, match="does not vary"):
        kin.detect_period(np.zeros(100), 100.0)


def test_paced_minute_of_28_cycles_is_analysed(tmp_path):
    """A one-minute trial paced exactly at the 2-s metronome gives 28 complete cycles
    (the first and last upright instants fall outside the minute): it is accepted with 4
    cycles dropped at each end, and the period is detected as 2 s."""
    from trunkdyn.synth.cohort import write_cohort

    p = Synth(period_range_s=(2.0, 2.0), phase_sd=0.0)
    write_cohort(tmp_path, p, subjects=[2], trials=[("before", "symmetric", "constrained", 1)])
    from trunkdyn.segments import read_recording
    pre = kin.preprocess(read_recording(tmp_path / "S02" / "before_symmetric_constrained_r1.exp"))
    s = pre.summary()
    assert s["cycles_detected"] == 28
    assert s["cycle_period_s"] == pytest.approx(2.0, rel=0.01) and s["cycle_period_detected"]
    assert (s["cycles_dropped_first"], s["cycles_dropped_last"]) == (4, 4)
    assert s["cycles_kept"] == 20 and pre.x.size == 6000


def test_trunk_angles_are_the_thorax_in_the_pelvis_frame():
    """Pelvis tilted 20° forward and turned 30°, thorax a further 15° flexed: the angles
    are (15, 0, 0) degrees whatever the pelvis does (no first-frame reference)."""
    import xarray as xr
    from scipy.spatial.transform import Rotation as R

    n = 5
    # trunk axes: x up, y anterior, z left; in a lab with X forward, Y left, Z up
    base = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], float).T       # columns x, y, z
    pelvis = R.from_euler("ZY", [30, 20], degrees=True).as_matrix() @ base
    flex = R.from_rotvec(np.radians(15) * (pelvis @ [0, 0, 1])).as_matrix()
    thorax = flex @ pelvis
    rot = np.stack([np.repeat(thorax[None], n, 0), np.repeat(pelvis[None], n, 0)])
    ds = xr.Dataset({"rotation": (("sensor", "time", "row", "col"), rot)},
                    coords={"sensor": ["T10", "S1"], "time": np.arange(n) / 100.0})
    np.testing.assert_allclose(np.degrees(kin.trunk_angles(ds)), [[15, 0, 0]] * n, atol=1e-9)


def test_resample_span_keeps_ends_and_is_exact_for_cubics():
    s = np.arange(100.0)
    y = np.column_stack([s, (s / 50.0) ** 3])
    r = kin.resample_span(y, 10, 90, n_samples=6000)
    assert r.shape == (6000, 2)
    np.testing.assert_allclose(r[[0, -1], 0], [10, 90])
    u = np.linspace(10, 90, 6000)
    np.testing.assert_allclose(r[:, 0], u, atol=1e-9)
    np.testing.assert_allclose(r[:, 1], (u / 50.0) ** 3, atol=1e-9)


def test_preprocess_summary(synth_trial):
    from trunkdyn.io import read_sensor_export
    pre = kin.preprocess(read_sensor_export(synth_trial))
    s = pre.summary()
    assert s["samples"] == 6000 and pre.x.shape == (6000,)
    assert s["cycles_detected"] >= 30
    assert 50 < s["max_flexion_deg"] < 80
    assert s["cycles_outside_tolerance"] == []
    # 20 cycles of ~1.9 s are kept.
    assert 20 * 1.8 < s["kept_end_s"] - s["kept_start_s"] < 20 * 2.0
