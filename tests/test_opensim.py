"""OpenSim Storage files (trunkdyn.io.opensim): written, read back, read by OpenSim itself,
and OpenSim's own files read by trunkdyn.

OpenSim runs in a child process: its wheel ships its own build of CasADi (for Moco), and
importing both OpenSim and the casadi package into one process breaks whichever comes
second (an undefined symbol of CasADi's library)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from trunkdyn.errors import InputError
from trunkdyn.io.opensim import read_storage, write_storage

needs_opensim = pytest.mark.skipif(importlib.util.find_spec("opensim") is None,
                                   reason="opensim is not installed")


def _in_opensim(code: str, *args) -> dict:
    """Run ``code`` (which prints one JSON object) in a child Python with opensim, in a
    temporary directory (OpenSim writes its ``opensim.log`` where it runs)."""
    import tempfile

    with tempfile.TemporaryDirectory() as where:
        proc = subprocess.run([sys.executable, "-c", "import json, sys\nimport opensim\n"
                               + textwrap.dedent(code), *map(str, args)],
                              capture_output=True, text=True, timeout=120, cwd=where)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _table():
    t = np.linspace(0.0, 2.0, 61)
    return t, {"ES_r": 0.1 + 0.5 * np.sin(t) ** 2, "RA_r": np.cos(3 * t) ** 2 / 3.0,
               "lumbar_extension": 30.0 * np.sin(np.pi * t)}


def test_a_round_trip_gives_the_same_floats_and_header(tmp_path):
    t, cols = _table()
    path = write_storage(tmp_path / "a.sto", t, cols, name="trunkdyn activations",
                         in_degrees=True, extra_header={"DataType": "double"})
    lines = path.read_text().splitlines()
    assert lines[:7] == ["trunkdyn activations", "version=1", "nRows=61", "nColumns=4",
                         "inDegrees=yes", "DataType=double", "endheader"]
    assert lines[7].split("\t") == ["time", "ES_r", "RA_r", "lumbar_extension"]
    back = read_storage(path)
    assert back.name == "trunkdyn activations" and back.in_degrees
    np.testing.assert_array_equal(back.time, t)
    assert list(back.columns) == list(cols)
    for k, v in cols.items():
        np.testing.assert_array_equal(back.columns[k], v)
    assert back.header["nRows"] == "61" and back.header["DataType"] == "double"


@needs_opensim
def test_opensim_reads_what_trunkdyn_writes(tmp_path):
    t, cols = _table()
    path = write_storage(tmp_path / "a.sto", t, cols, name="trunkdyn", in_degrees=True)
    got = _in_opensim("""
        table = opensim.TimeSeriesTable(sys.argv[1])
        n = table.getNumRows()
        storage = opensim.Storage(sys.argv[1])
        print(json.dumps({
            "rows": n, "labels": list(table.getColumnLabels()),
            "time": [table.getIndependentColumn()[i] for i in range(n)],
            "cols": {k: [table.getDependentColumn(k)[i] for i in range(n)]
                     for k in table.getColumnLabels()},
            "storage_rows": storage.getSize(), "in_degrees": bool(storage.isInDegrees())}))
    """, path)
    assert got["rows"] == t.size and got["labels"] == list(cols)
    np.testing.assert_array_equal(got["time"], t)
    for k, v in cols.items():
        np.testing.assert_array_equal(got["cols"][k], v)
    assert got["storage_rows"] == t.size and got["in_degrees"]


@needs_opensim
def test_trunkdyn_reads_what_opensim_writes(tmp_path):
    t, cols = _table()
    path = tmp_path / "ik.mot"
    spec = tmp_path / "table.json"
    spec.write_text(json.dumps({"time": t.tolist(), "cols": {k: v.tolist() for k, v in cols.items()}}))
    _in_opensim("""
        spec = json.load(open(sys.argv[1]))
        table = opensim.TimeSeriesTable()
        labels = list(spec["cols"])
        table.setColumnLabels(labels)
        for i, ti in enumerate(spec["time"]):
            table.appendRow(ti, opensim.RowVector([spec["cols"][k][i] for k in labels]))
        table.addTableMetaDataString("inDegrees", "yes")
        opensim.STOFileAdapter.write(table, sys.argv[2])
        print(json.dumps({"written": sys.argv[2]}))
    """, spec, path)
    back = read_storage(path)
    assert back.in_degrees and list(back.columns) == list(cols)
    np.testing.assert_allclose(back.time, t, rtol=0, atol=1e-12)
    for k, v in cols.items():
        np.testing.assert_allclose(back.columns[k], v, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("text, match", [
    ("name\nversion=1\ntime\ta\n0\t1\n", "no 'endheader'"),
    ("n\nnRows=3\nendheader\ntime\ta\n0\t1\n0.1\t2\n", "nRows=3, the table has 2"),
    ("n\nendheader\ntime\ta\n0\t1\n0.1\tx\n", "not a number"),
    ("n\nendheader\ntime\ta\n0\t1\n0.1\t2\t3\n", "3 values for 2 columns"),
    ("n\nendheader\ntime\ta\n0.1\t1\n0.1\t2\n", "do not increase"),
    ("n\nendheader\nframe\ta\n0\t1\n", "not 'time'"),
    ("n\nendheader\ntime\ta\ta\n0\t1\t2\n", "appears twice"),
    ("n\ninDegrees=maybe\nendheader\ntime\ta\n0\t1\n", "inDegrees"),
])
def test_a_malformed_file_is_an_input_error_naming_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.sto"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as err:
        read_storage(path)
    assert str(path) in str(err.value)


def test_what_cannot_be_written_is_refused_and_nothing_is_left(tmp_path):
    t, cols = _table()
    with pytest.raises(InputError, match="increase"):
        write_storage(tmp_path / "a.sto", t[::-1], cols, name="x", in_degrees=False)
    with pytest.raises(InputError, match="label"):
        write_storage(tmp_path / "a.sto", t, {"a\tb": t}, name="x", in_degrees=False)
    with pytest.raises(InputError, match="values for"):
        write_storage(tmp_path / "a.sto", t, {"a": t[:-1]}, name="x", in_degrees=False)
    assert not list(tmp_path.iterdir())


def test_a_solved_cycle_becomes_three_opensim_files(tmp_path):
    """A tiny cycle (8 steps) solved by the stage with ``sto``: activations and forces per
    muscle, coordinates in degrees and metres, as the Dataset holds them."""
    from trunkdyn.config import DEFAULTS
    from trunkdyn.stages.muscle_forces import muscle_forces

    config = DEFAULTS.updated({"model": {"subjects": [1]}, "muscle_forces": {"n_steps": 8}})
    ds, summ = muscle_forces(1, config, sto=tmp_path)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["sub1_activations.sto", "sub1_coordinates.mot", "sub1_forces.sto"]
    assert sorted(summ["sto_files"]) == sorted(str(tmp_path / f) for f in files)
    act = read_storage(tmp_path / "sub1_activations.sto")
    assert list(act.columns) == [str(m) for m in ds["muscle"].values]
    np.testing.assert_array_equal(act.time, ds["time"].values)
    np.testing.assert_array_equal(np.column_stack(list(act.columns.values())),
                                  ds["activation"].values)
    force = read_storage(tmp_path / "sub1_forces.sto")
    np.testing.assert_array_equal(np.column_stack(list(force.columns.values())),
                                  ds["tension_N"].values)
    coords = read_storage(tmp_path / "sub1_coordinates.mot")
    assert coords.in_degrees and len(coords.columns) == 18
    np.testing.assert_allclose(coords.columns["theta_thorax"],
                               np.rad2deg(ds["theta_rad"].sel(body="thorax").values), rtol=1e-15)
    np.testing.assert_array_equal(coords.columns["z_L5"], ds["z_m"].sel(body="L5").values)
    assert act.header["trunkdyn"] == "SYNTHETIC kinematics"
