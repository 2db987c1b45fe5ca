"""Sensor-export reader: round trip and every validation failure naming file and line."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trunkdyn.errors import InputError
from trunkdyn.io import read_sensor_export, read_series, write_sensor_export
from trunkdyn.io.sensor_export import HEADER_LINES


def _write(path, n=300, fs=100.0, seed=0):
    rng = np.random.default_rng(seed)
    t10 = Rotation.random(n, random_state=rng).as_matrix()
    s1 = Rotation.random(n, random_state=rng).as_matrix()
    time = np.arange(n) / fs
    write_sensor_export(path, time, t10, s1, header={"synthetic": 1, "sampling_rate_hz": fs})
    return time, t10, s1


def _edit(path, line_no, fn):
    lines = path.read_text().splitlines()
    lines[line_no - 1] = fn(lines[line_no - 1])
    path.write_text("\n".join(lines) + "\n")


def test_round_trip(tmp_path):
    p = tmp_path / "trial.exp"
    time, t10, s1 = _write(p)
    ds = read_sensor_export(p)
    assert ds["rotation"].dims == ("sensor", "time", "row", "col")
    np.testing.assert_allclose(ds["rotation"].sel(sensor="T10").values, t10, atol=5e-7)
    np.testing.assert_allclose(ds["rotation"].sel(sensor="S1").values, s1, atol=5e-7)
    np.testing.assert_allclose(ds["time"].values, time, atol=5e-5)
    assert ds.attrs["synthetic"] == 1
    assert ds.attrs["sampling_rate_hz"] == 100.0


def test_header_is_nine_lines(tmp_path):
    p = tmp_path / "trial.exp"
    _write(p, n=5)
    lines = p.read_text().splitlines()
    assert len(lines) == HEADER_LINES + 5
    assert len(lines[HEADER_LINES].split("\t")) == 19


def test_truncated_file(tmp_path):
    p = tmp_path / "trial.exp"
    _write(p)
    text = p.read_text()
    p.write_text(text[: len(text) - 40])  # cut inside the last row
    with pytest.raises(InputError, match=r"trial\.exp, line 309: has \d+ columns, expected 19"):
        read_sensor_export(p)


def test_file_ending_in_header(tmp_path):
    p = tmp_path / "short.exp"
    p.write_text("a\nb\nc\n")
    with pytest.raises(InputError, match="ends inside the 9-line header"):
        read_sensor_export(p)


def test_non_numeric_cell(tmp_path):
    p = tmp_path / "trial.exp"
    _write(p)
    _edit(p, 20, lambda s: "\t".join(["0.1100", "abc"] + s.split("\t")[2:]))
    with pytest.raises(InputError, match=r"line 20: column 2 is not a number: 'abc'"):
        read_sensor_export(p)


def test_nan_cell(tmp_path):
    p = tmp_path / "trial.exp"
    _write(p)
    _edit(p, 33, lambda s: "\t".join(s.split("\t")[:5] + ["NaN"] + s.split("\t")[6:]))
    with pytest.raises(InputError, match=r"line 33: column 6 is 'NaN'"):
        read_sensor_export(p)


def test_wrong_column_count(tmp_path):
    p = tmp_path / "trial.exp"
    _write(p)
    _edit(p, 15, lambda s: s + "\t1.0")
    with pytest.raises(InputError, match=r"line 15: has 20 columns, expected 19"):
        read_sensor_export(p)


def test_non_orthonormal_matrix(tmp_path):
    p = tmp_path / "trial.exp"
    _write(p)
    # Scale the T10 matrix of frame 42 (file line 9 + 42 = 51) by 1.1.
    _edit(p, 51, lambda s: "\t".join([c if k == 0 or k > 9 else f"{1.1 * float(c):.6f}"
                                      for k, c in enumerate(s.split("\t"))]))
    with pytest.raises(InputError, match=r"line 51: T10 rotation matrix is not orthonormal"):
        read_sensor_export(p)


def test_reflection_is_rejected(tmp_path):
    p = tmp_path / "trial.exp"
    _write(p)
    _edit(p, 60, lambda s: "\t".join([c if k < 10 or k > 12 else f"{-float(c):.6f}"
                                      for k, c in enumerate(s.split("\t"))]))
    with pytest.raises(InputError, match=r"line 60: S1 rotation matrix is not orthonormal.*det = -1"):
        read_sensor_export(p)


def test_wrong_sampling_rate(tmp_path):
    p = tmp_path / "trial.exp"
    rng = np.random.default_rng(1)
    m = Rotation.random(100, random_state=rng).as_matrix()
    write_sensor_export(p, np.arange(100) / 60.0, m, m)  # 60 Hz, header says nothing
    with pytest.raises(InputError, match=r"sampled at 60 Hz, but the header has no "
                       r"sampling_rate_hz line and 100 Hz \(Chapter 3\) is assumed; give the "
                       r"rate \(trunkdyn trial --fs 60\)"):
        read_sensor_export(p)
    assert read_sensor_export(p, fs=60.0).attrs["sampling_rate_hz"] == 60.0
    with pytest.raises(InputError, match=r"sampling rate is 60 Hz, expected 120 Hz"):
        read_sensor_export(p, fs=120.0)


def test_gap_and_non_monotonic_time(tmp_path):
    p = tmp_path / "trial.exp"
    rng = np.random.default_rng(1)
    m = Rotation.random(200, random_state=rng).as_matrix()
    t = np.arange(200) / 100.0
    t[100:] += 0.05
    write_sensor_export(p, t, m, m)
    with pytest.raises(InputError, match=r"line 110: gap in the recording"):
        read_sensor_export(p)
    t = np.arange(200) / 100.0
    t[50] = t[49]
    write_sensor_export(p, t, m, m)
    with pytest.raises(InputError, match=r"line 60: time does not increase"):
        read_sensor_export(p)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_sensor_export(tmp_path / "nope.exp")


def test_read_series_formats(tmp_path):
    x = np.sin(np.arange(50.0))
    (tmp_path / "a.csv").write_text("x\n" + "\n".join(f"{v:.17g}" for v in x) + "\n")
    np.save(tmp_path / "a.npy", x)
    np.testing.assert_array_equal(read_series(tmp_path / "a.csv"), x)
    np.testing.assert_array_equal(read_series(tmp_path / "a.npy"), x)
    (tmp_path / "b.csv").write_text("1\n2\nx\n")
    with pytest.raises(InputError, match=r"line 3: is not a number"):
        read_series(tmp_path / "b.csv")
    (tmp_path / "c.csv").write_text("1,2\n3,4\n")
    with pytest.raises(InputError, match="expected one"):
        read_series(tmp_path / "c.csv")
