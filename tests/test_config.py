"""The typed configuration: params.yaml is the defaults; a corrupt or incomplete
params.yaml gives defaults for what is missing and a clear error naming the dotted key (and
its line) for what is wrong; every field feeds the keyword argument of the same name, whose
default is the field's; the CLI exits 2 with one line."""

from __future__ import annotations

import inspect
import re

import pytest

from trunkdyn import config as cf
from trunkdyn import kinematics as kin
from trunkdyn import segments
from trunkdyn import stability as st
from trunkdyn.config import BOUND_NAMES, DEFAULTS, load_config
from trunkdyn.errors import InputError

from .conftest import ROOT

TEXT = (ROOT / "params.yaml").read_text()
BOUND_KEYS = [f"{n}_{side}" for n in BOUND_NAMES for side in ("lower", "upper")]


def _line_of(pattern: str, text: str = TEXT) -> int:
    """1-based line of the one line of ``text`` matching ``pattern``."""
    hits = [k for k, line in enumerate(text.splitlines(), 1) if re.search(pattern, line)]
    assert len(hits) == 1, (pattern, hits)
    return hits[0]


def _edited(tmp_path, old: str, new: str) -> tuple:
    """params.yaml with the one line matching ``old`` replaced by ``new``."""
    line = _line_of(old)
    lines = TEXT.splitlines(keepends=True)
    lines[line - 1] = new
    path = tmp_path / "params.yaml"
    path.write_text("".join(lines))
    return path, line


def _error(path) -> InputError:
    with pytest.raises(InputError) as exc:
        load_config(path)
    return exc.value


def test_bound_lists_are_the_twelve_of_appendix_b():
    assert set(BOUND_KEYS) == set(cf.Bounds.model_fields)
    assert all(len(getattr(DEFAULTS.muscle_forces.bounds, k)) == 6 for k in BOUND_KEYS)


@pytest.mark.parametrize("old, new, message", [
    (r"^  dim: 6 ", "  dim: six\n", "parameter 'stability.dim' must be a whole number, got 'six'"),
    (r"^  dim: 6 ", "  dim: 6.5\n", "parameter 'stability.dim' must be a whole number"),
    (r"^  dim: 6 ", "  dim: .inf\n", "parameter 'stability.dim' must be a whole number"),
    (r"^  dim: 6 ", "  dim:\n", "parameter 'stability.dim' has no value"),
    (r"^  dim: 6 ", "  dim: null\n", "parameter 'stability.dim' has no value"),
    (r"^  dim: 6 ", "  dimm: 6\n", "unknown parameter 'stability.dimm'"),
    (r"^stability:", "stabilty:\n", "unknown parameter 'stabilty'"),
    (r"^  cutoff_hz:", "  cutoff_hz: true\n", "parameter 'preprocess.cutoff_hz' must be a number, got true"),
    (r"^  cutoff_hz:", "  cutoff_hz: -1.0\n", "parameter 'preprocess.cutoff_hz' must be greater than 0, got -1.0"),
    (r"^  dim: 6 ", "  dim: 0\n", "parameter 'stability.dim' must be at least 1, got 0"),
    (r"^    rtol:", "    rtol: fifteen\n", "parameter 'stability.fnn.rtol' must be a number, got 'fifteen'"),
    (r"^    k_axial_N_m: 200000\.0", "    k_axial_N_m: 0.0\n", "parameter 'model.discs.k_axial_N_m' must be greater than 0"),
    (r"^  fit_s:", "  fit_s: [1.5, 0.5]\n", "parameter 'stability.fit_s': the fit window must start before it ends"),
    (r"^  fit_s:", "  fit_s: [0.0, 5.0]\n", "parameter 'stability.fit_s': the fit window ends at 5 s, after horizon_s = 4 s"),
    (r"^    z_mm_lower:", "    z_mm_lower: [5.0, 6.0, 7.0, 6.5, 30.0, 5.5]\n",
     "parameter 'muscle_forces.bounds.z_mm_lower': for L4 the lower bound 30.0 is above the upper bound 20.0"),
    (r"^  fit_end_ms:", "  fit_end_ms: [500, 5000]\n",
     "parameter 'sensitivity.fit_end_ms': 5000 ms is outside (0 s, 4 s]"),
    (r"^  subjects: \[S01", "  subjects: [S01, subject2]\n",
     "parameter 'cohort.subjects' (item 2): 'subject2' is not of the form S01"),
    (r"^  subjects: \[1, 2", "  subjects: [1, 6]\n",
     "parameter 'model.subjects' (item 2) must be at most 5, got 6"),
    (r"^  look_ahead_steps:", "  look_ahead_steps: 0\n",
     "parameter 'muscle_forces.look_ahead_steps' must be greater than 0, got 0"),
    (r"^  fit_s:", "  fit_s: [0.0, 1.5, 3.0]\n",
     "parameter 'stability.fit_s' must be a list of 2 values, got 3 values"),
    (r"^  fit_s:", "  fit_s: [0.0, '1.5']\n", "parameter 'stability.fit_s' (item 2) must be a number, got '1.5'"),
    (r"^  theiler_samples:", "  theiler_samples: many\n",
     "parameter 'stability.theiler_samples' must be a whole number or null, got 'many'"),
    (r"^  scheduler_address:", "  scheduler_address: 8786\n",
     "parameter 'compute.scheduler_address' must be text or null, got 8786"),
    (r"^  workers:", "  workers: two\n", "parameter 'compute.workers' must be a whole number, got 'two'"),
    (r"^  subjects: \[S01", "  subjects: S01\n",
     "parameter 'cohort.subjects' must be a list, got 'S01'"),
    (r"^  subjects: \[S01", "  subjects: []\n",
     "parameter 'cohort.subjects' must be a non-empty list, got []"),
    (r"^  subjects: \[1, 2", "  subjects: [1, 2.5]\n",
     "parameter 'model.subjects' (item 2) must be a whole number, got 2.5"),
    (r"^  angles:", "  angles: absolute\n",
     "parameter 'preprocess.angles' must be one of relative, appendix_b, got 'absolute'"),
    (r"^  scheme:", "  scheme: sequential\n",
     "parameter 'muscle_forces.scheme' must be one of simultaneous, per-step"),
    (r"^  rest_posture:", "  rest_posture: sitting\n",
     "parameter 'model.rest_posture' must be one of standing, cycle_start, upright, mean, "
     "got 'sitting'"),
    (r"^  reserve_torque_N_m:", "  reserve_torque_N_m: 0\n",
     "parameter 'muscle_forces.reserve_torque_N_m' must be greater than 0, got 0"),
    (r"^  max_gap_s:", "  max_gap_s: -0.1\n",
     "parameter 'preprocess.max_gap_s' must be at least 0, got -0.1"),
    (r"^  cycle_period_s: null", "  cycle_period_s: 0\n",
     "parameter 'preprocess.cycle_period_s' must be greater than 0, got 0"),
    (r"^  neighbours:", "  neighbours: some\n",
     "parameter 'stability.neighbours' must be one of all, followable, got 'some'"),
    (r"^  horizons_s:", "  horizons_s: [1.0, 4.0]\n",
     "parameter 'sensitivity.horizons_s': 1 s ends before the default fit window"),
    (r"^  neighbour_pools:", "  neighbour_pools: [all, nearest]\n",
     "parameter 'sensitivity.neighbour_pools' (item 2) must be one of all, followable"),
])
def test_bad_value_names_key_and_line(tmp_path, old, new, message):
    path, line = _edited(tmp_path, old, new)
    err = _error(path)
    assert message in err.problem
    assert err.source == str(path)
    assert err.where == f"line {line}"
    assert str(err).startswith(f"{path}, line {line}: ")


@pytest.mark.parametrize("key", BOUND_KEYS)
def test_bound_list_of_wrong_length(tmp_path, key):
    path, line = _edited(tmp_path, rf"^    {key}:", f"    {key}: [1.0, 2.0, 3.0, 4.0, 5.0]\n")
    err = _error(path)
    assert err.problem == (f"parameter 'muscle_forces.bounds.{key}' must be a list of 6 "
                           f"values, got 5 values")
    assert err.where == f"line {line}"


def test_yaml_syntax_error_gives_the_line(tmp_path):
    path, line = _edited(tmp_path, r"^  dim: 6 ", "  dim: 6: 7\n")
    err = _error(path)
    assert "is not valid YAML" in err.problem and err.where == f"line {line}"
    # A file cut off inside a flow list: the error is at the end of the file.
    cut = TEXT.index("fit_s: [0.0,") + len("fit_s: [0.0,")
    path.write_text(TEXT[:cut])
    err = _error(path)
    assert "is not valid YAML" in err.problem
    assert err.where == f"line {TEXT[:cut].count(chr(10)) + 1}"


def test_missing_keys_and_sections_take_the_defaults(tmp_path):
    path = tmp_path / "params.yaml"
    lines = [ln for ln in TEXT.splitlines(keepends=True) if not re.match(r"  dim: 6 ", ln)]
    path.write_text("".join(lines))
    assert load_config(path) == DEFAULTS           # a key removed
    start = TEXT.index("\nmuscle_forces:")
    end = TEXT.index("\ncompute:")
    path.write_text(TEXT[:start] + TEXT[end:])
    assert load_config(path) == DEFAULTS           # a whole section removed
    path.write_text(TEXT[:TEXT.index("\npreprocess:")] + "\n")
    assert load_config(path) == DEFAULTS           # a file cut off between sections
    path.write_text("")
    assert load_config(path) == DEFAULTS           # an empty file
    path.write_text("# comments only\n")
    assert load_config(path) == DEFAULTS


def test_section_left_empty_or_not_a_mapping(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("preprocess:\nstability:\n  dim: 5\n")
    err = _error(path)
    assert "parameter 'preprocess' must be a mapping of keys (it is empty)" in err.problem
    assert err.where == "line 1"
    path.write_text("- preprocess\n- stability\n")
    assert "must hold a mapping of sections" in _error(path).problem
    path.write_text("stability:\n  theiler_samples: 40\ncompute:\n  scheduler_address: tcp://h:1\n")
    p = load_config(path)
    assert p.stability.theiler_samples == 40
    assert p.compute.scheduler_address == "tcp://h:1"


def test_cli_exits_2_with_one_line_naming_the_key(cli, tmp_path):
    path, line = _edited(tmp_path, r"^    y_mm_upper:", "    y_mm_upper: [6.0, 6.0]\n")
    res = cli("aggregate", "--trials", tmp_path / "none", "--out", tmp_path / "s.nc",
              "--params", path)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr == (f"trunkdyn aggregate: error: {path}, line {line}: parameter "
                          f"'muscle_forces.bounds.y_mm_upper' must be a list of 6 values, "
                          f"got 2 values\n")
    path, line = _edited(tmp_path, r"^  dim: 6 ", "  dim:\n")
    res = cli("cohort", tmp_path / "none", "--params", path, "--json")
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and "'stability.dim' has no value" in res.stderr
    assert not (tmp_path / "s.nc").exists()


def test_params_yaml_is_the_defaults_written_by_the_config():
    """The committed params.yaml is exactly `trunkdyn params` (defaults, units, sources)
    and reads back as the defaults."""
    assert TEXT == cf.defaults_yaml()
    assert load_config(ROOT / "params.yaml") == DEFAULTS


#: Each section (or subsection) and the library functions its fields feed.
FEEDS = {
    "preprocess": (DEFAULTS.preprocess, [kin.preprocess, segments.read_recording,
                                         segments.c3d_recording]),
    "stability": (DEFAULTS.stability, [st.max_lyapunov]),
    "stability.fnn": (DEFAULTS.stability.fnn, [st.fnn_dimension]),
    "stability.ami": (DEFAULTS.stability.ami, [st.ami_delay]),
}


def _feeds():
    from trunkdyn.model import motion
    from trunkdyn.model import reflex as rf
    from trunkdyn.model.muscles import myotorso_muscles
    from trunkdyn.optimize import schemes as sc
    from trunkdyn.optimize import assembly
    from trunkdyn.stages import reflex_stability as rs

    return {**FEEDS,
            "muscle_forces": (DEFAULTS.muscle_forces,
                              [sc.step_problem, sc.solve_per_step, motion.resample_cycle,
                               assembly.cycle_kinematics]),
            "model": (DEFAULTS.model, [assembly.setup_for, myotorso_muscles]),
            "reflex": (DEFAULTS.reflex, [rf.cycle_matrices, rs.floquet_summary])}


@pytest.mark.parametrize("name", ["preprocess", "stability", "stability.fnn", "stability.ami",
                                  "muscle_forces", "reflex"])
def test_fields_are_named_as_the_arguments_they_feed_with_the_same_defaults(name):
    """Every scalar field is a keyword argument of a function it feeds, and that
    argument's default is the field's default (a library call without a config uses the
    study's defaults)."""
    section, funcs = _feeds()[name]
    fed = set()
    for func in funcs:
        params = inspect.signature(func).parameters
        for field in type(section).model_fields:
            if field in params:
                fed.add(field)
                default = params[field].default
                if default is not inspect.Parameter.empty:
                    assert default == getattr(section, field), (func.__qualname__, field)
    scalars = {f for f in type(section).model_fields
               if not isinstance(getattr(section, f), cf.Section)}
    unfed = scalars - fed - {"scheme"}          # the scheme chooses the function itself
    assert not unfed, f"{name}: fields that feed no argument: {sorted(unfed)}"


def test_feed_passes_fields_and_refuses_unknown_overrides():
    x = [0.0] * 10
    kw = DEFAULTS.stability.kwargs_for(st.max_lyapunov, dim=4)
    assert kw["dim"] == 4 and kw["delay_samples"] == 30 and "fnn" not in kw
    with pytest.raises(TypeError, match="no parameter"):
        DEFAULTS.stability.kwargs_for(st.max_lyapunov, nonsense=1)
    with pytest.raises(InputError):
        DEFAULTS.stability.feed(st.max_lyapunov, x)          # constant series


def test_updated_checks_like_the_file_and_leaves_the_original():
    c = DEFAULTS.updated({"stability": {"dim": 5}, "model": {"discs": {"k_axial_N_m": 1e5}}})
    assert (c.stability.dim, c.model.discs.k_axial_N_m) == (5, 1e5)
    assert DEFAULTS.stability.dim == 6
    with pytest.raises(InputError, match="'stability.delay_samples' must be a whole number"):
        DEFAULTS.updated({"stability": {"delay_samples": 1.5}})
    with pytest.raises(Exception):
        c.stability.dim = 7                                  # frozen


def test_the_defaults_are_the_dissertations():
    """Spot checks against the text (Chapter 3, Chapter 6, Appendix B)."""
    s, p, m = DEFAULTS.stability, DEFAULTS.preprocess, DEFAULTS.model
    assert (s.dim, s.delay_samples, s.fit_s, s.horizon_s) == (6, 30, (0.0, 1.5), 4.0)
    assert s.delay_samples * s.dt_s == pytest.approx(0.200)       # Td = 200 ms
    assert (p.cutoff_hz, p.order, p.drop_first, p.keep, p.drop_last, p.n_samples) == \
        (10.0, 2, 5, 20, 5, 6000)
    assert (m.discs.k_axial_N_m, m.discs.k_shear_N_m, m.discs.k_rot_N_m_rad) == \
        (200e3, 150e3, 50.0)
    assert DEFAULTS.muscle_forces.n_steps == 60
    assert DEFAULTS.muscle_forces.cost.sin_coefficient_W_kg == 37.0
