"""A corrupt or incomplete params.yaml: defaults for what is missing, a clear error naming
the dotted key (and its line) for what is wrong; the CLI exits 2 with one line."""

from __future__ import annotations

import re

import pytest

from trunkdyn.errors import InputError
from trunkdyn.params import DEFAULTS, load_params

from .conftest import ROOT

TEXT = (ROOT / "params.yaml").read_text()
BOUND_KEYS = [k for k in DEFAULTS["muscle_forces"] if k.endswith(("_lower", "_upper"))]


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
        load_params(path)
    return exc.value


def test_bound_lists_are_the_twelve_of_appendix_b():
    assert len(BOUND_KEYS) == 12
    assert all(len(DEFAULTS["muscle_forces"][k]) == 6 for k in BOUND_KEYS)


@pytest.mark.parametrize("old, new, message", [
    (r"^  dim: 6 ", "  dim: six\n", "parameter 'stability.dim' must be a number, got 'six'"),
    (r"^  dim: 6 ", "  dim: 6.5\n", "parameter 'stability.dim' must be a whole number"),
    (r"^  dim: 6 ", "  dim: .inf\n", "parameter 'stability.dim' must be a whole number"),
    (r"^  dim: 6 ", "  dim:\n", "parameter 'stability.dim' has no value"),
    (r"^  dim: 6 ", "  dim: null\n", "parameter 'stability.dim' has no value"),
    (r"^  dim: 6 ", "  dimm: 6\n", "unknown parameter 'stability.dimm'"),
    (r"^stability:", "stabilty:\n", "unknown parameter 'stabilty'"),
    (r"^  cutoff_hz:", "  cutoff_hz: true\n", "parameter 'preprocess.cutoff_hz' must be float"),
    (r"^  fit_s:", "  fit_s: [0.0, 1.5, 3.0]\n",
     "parameter 'stability.fit_s' must be a list of 2 values, got 3 values"),
    (r"^  fit_s:", "  fit_s: [0.0, '1.5']\n", "parameter 'stability.fit_s' must hold numbers"),
    (r"^  theiler_samples:", "  theiler_samples: many\n",
     "parameter 'stability.theiler_samples' must be a whole number or null, got 'many'"),
    (r"^  scheduler_address:", "  scheduler_address: 8786\n",
     "parameter 'compute.scheduler_address' must be text or null, got 8786"),
    (r"^  workers:", "  workers: two\n", "parameter 'compute.workers' must be a number"),
    (r"^  subjects: \[S01", "  subjects: S01\n",
     "parameter 'cohort.subjects' must be a non-empty list of names"),
    (r"^  subjects: \[1, 2", "  subjects: [1, 2.5]\n",
     "parameter 'model.subjects' must be a non-empty list of whole numbers"),
    (r"^  angles:", "  angles: absolute\n",
     "parameter 'preprocess.angles' must be one of relative, appendix_b, got 'absolute'"),
    (r"^  scheme:", "  scheme: sequential\n",
     "parameter 'muscle_forces.scheme' must be one of simultaneous, per-step"),
    (r"^  rest_posture:", "  rest_posture: [cycle_start, upright, sitting, mean, mean]\n",
     "parameter 'model.rest_posture' must be one of cycle_start, upright, mean, got 'sitting'"),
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
    path, line = _edited(tmp_path, rf"^  {key}:", f"  {key}: [1.0, 2.0, 3.0, 4.0, 5.0]\n")
    err = _error(path)
    assert err.problem == (f"parameter 'muscle_forces.{key}' must be a list of 6 values, "
                           f"got 5 values")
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
    assert load_params(path) == DEFAULTS           # a key removed
    start = TEXT.index("\nmuscle_forces:")
    end = TEXT.index("\ncompute:")
    path.write_text(TEXT[:start] + TEXT[end:])
    assert load_params(path) == DEFAULTS           # a whole section removed
    path.write_text(TEXT[:TEXT.index("\npreprocess:")] + "\n")
    assert load_params(path) == DEFAULTS           # a file cut off between sections
    path.write_text("")
    assert load_params(path) == DEFAULTS           # an empty file
    path.write_text("# comments only\n")
    assert load_params(path) == DEFAULTS


def test_section_left_empty_or_not_a_mapping(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("preprocess:\nstability:\n  dim: 5\n")
    err = _error(path)
    assert "parameter 'preprocess' must be a mapping of keys (it is empty)" in err.problem
    assert err.where == "line 1"
    path.write_text("- preprocess\n- stability\n")
    assert "must hold a mapping of sections" in _error(path).problem
    path.write_text("stability:\n  theiler_samples: 40\ncompute:\n  scheduler_address: tcp://h:1\n")
    p = load_params(path)
    assert p["stability"]["theiler_samples"] == 40
    assert p["compute"]["scheduler_address"] == "tcp://h:1"


def test_cli_exits_2_with_one_line_naming_the_key(cli, tmp_path):
    path, line = _edited(tmp_path, r"^  y_mm_upper:", "  y_mm_upper: [6.0, 6.0]\n")
    res = cli("aggregate", "--trials", tmp_path / "none", "--out", tmp_path / "s.nc",
              "--params", path)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr == (f"trunkdyn aggregate: error: {path}, line {line}: parameter "
                          f"'muscle_forces.y_mm_upper' must be a list of 6 values, got 2 "
                          f"values\n")
    path, line = _edited(tmp_path, r"^  dim: 6 ", "  dim:\n")
    res = cli("cohort", tmp_path / "none", "--params", path, "--json")
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and "'stability.dim' has no value" in res.stderr
    assert not (tmp_path / "s.nc").exists()
