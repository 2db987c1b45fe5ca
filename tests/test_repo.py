"""Compendium conventions: README ↔ CI, params.yaml ↔ library defaults, the DVC pipeline."""

from __future__ import annotations

import copy
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from trunkdyn.config import DEFAULTS, load_config
from trunkdyn.stages.pipelines import PIPELINES_DIR, write_pipelines

from .conftest import ROOT


def _readme_commands():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def test_ci_runs_the_readme_test_command():
    study, tests = _readme_commands()[:2]
    assert "dvc repro" in study
    assert "pytest" in tests
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert tests in ci


def _pipeline_stages() -> dict:
    """Every stage definition of the top-level dvc.yaml and of the per-trial pipeline
    files (pipelines/trials/<condition>/dvc.yaml), ``file:name`` for the latter."""
    stages = dict(yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"])
    for f in sorted((ROOT / PIPELINES_DIR).glob("*/dvc.yaml")):
        for name, stage in yaml.safe_load(f.read_text())["stages"].items():
            stages[f"{f.relative_to(ROOT)}:{name}"] = stage
    return stages


def test_every_stage_calls_the_cli():
    stages = _pipeline_stages()
    assert sum(":trials" in n for n in stages) == len(DEFAULTS.cohort.conditions)
    for name, stage in stages.items():
        stage = stage.get("do", stage)                      # foreach stages
        assert stage["cmd"].strip().startswith("trunkdyn "), name


def _report_modules(notebook: Path) -> set[str]:
    """The modules of trunkdyn.report a notebook's code cells import."""
    nb = json.loads(notebook.read_text())
    code = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    names = set(re.findall(r"trunkdyn\.report\.(\w+)", code))
    for group in re.findall(r"from trunkdyn\.report import ([\w, ]+)", code):
        names |= {part.split(" as ")[0].strip() for part in group.split(",")}
    return {n for n in names if (ROOT / "lib" / "trunkdyn" / "report" / f"{n}.py").exists()}


def _undeclared_report_modules(stages: dict) -> list[str]:
    missing = []
    for name, stage in stages.items():
        nbs = [d for d in stage.get("deps", []) if str(d).endswith(".ipynb")]
        for nb in nbs:
            for mod in sorted(_report_modules(ROOT / nb)):
                path = f"lib/trunkdyn/report/{mod}.py"
                if not any(d in (path, "lib/trunkdyn/report", "lib/trunkdyn") for d in stage["deps"]):
                    missing.append(f"{name}: {path}")
    return missing


def test_a_notebook_stage_depends_on_the_report_modules_it_imports():
    """The library side of a chapter notebook (trunkdyn.report) is among its stage's deps,
    so that changing it reruns the notebook; the check finds a dependency taken away."""
    stages = {n: s for n, s in _pipeline_stages().items() if n.startswith("notebook_")}
    assert _undeclared_report_modules(stages) == []
    cut = copy.deepcopy(stages)
    cut["notebook_06"]["deps"].remove("lib/trunkdyn/report/cycle_explore.py")
    assert _undeclared_report_modules(cut) == ["notebook_06: lib/trunkdyn/report/cycle_explore.py"]


def test_per_trial_pipeline_files_follow_the_conditions(tmp_path, cli):
    """The committed pipelines/trials files are what `trunkdyn pipelines` writes from
    params.yaml; a condition dropped from the parameters removes its directory (lock
    included), a hand edit is reported by --check (exit 2) and undone by a rewrite."""
    write_pipelines(load_config(ROOT / "params.yaml"), ROOT, check=True)
    (tmp_path / "dvc.yaml").write_text("stages: {}\n")
    assert len(write_pipelines(DEFAULTS, tmp_path)["written"]) == 8
    first = tmp_path / PIPELINES_DIR / DEFAULTS.cohort.conditions[0]
    (first / "dvc.lock").write_text("schema: '2.0'\n")
    (tmp_path / PIPELINES_DIR / "mine").mkdir()               # not generated: kept
    (tmp_path / PIPELINES_DIR / "mine" / "dvc.yaml").write_text("stages: {}\n")
    fewer = DEFAULTS.model_copy(update={"cohort": DEFAULTS.cohort.model_copy(
        update={"conditions": DEFAULTS.cohort.conditions[1:]})})
    done = write_pipelines(fewer, tmp_path)
    assert done["written"] == [] and done["removed"] == [str(first.relative_to(tmp_path))]
    assert not first.exists() and (tmp_path / PIPELINES_DIR / "mine").exists()
    edited = tmp_path / PIPELINES_DIR / DEFAULTS.cohort.conditions[1] / "dvc.yaml"
    edited.write_text(edited.read_text().replace("_r2", "_r3"))
    bad = cli("pipelines", "--root", tmp_path, "--check")
    assert bad.returncode == 2 and DEFAULTS.cohort.conditions[1] in bad.stderr
    assert "trunkdyn pipelines" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    ok = cli("pipelines", "--root", tmp_path, "--json")
    assert ok.returncode == 0 and len(json.loads(ok.stdout)["written"]) == 2   # edit + first
    assert cli("pipelines", "--root", tmp_path / "nowhere").returncode == 2


def _copy_repo(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                           cwd=ROOT, capture_output=True, check=True).stdout.split(b"\0")
    for f in filter(None, files):
        src = ROOT / f.decode()
        if src.is_file():
            (dst / f.decode()).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / f.decode())


#: How DVC names the per-trial stage of S01 before fatigue, symmetric, pelvis constrained.
TRIAL_STAGE = f"{PIPELINES_DIR}/before_symmetric_constrained/dvc.yaml:trials@S01"

#: The study's results (not the notebooks, the book and verify, which read them).
INPUT_STAGES = ("trial_inputs", "model_inputs", "cycle_inputs", "spine_inputs")
STUDY_TARGETS = ("stats_synthetic", "stats_published", "sensitivity", "tables_6")


def _reduced_study(params: dict, short_trials: bool = True) -> None:
    """Two SYNTHETIC subjects, model subject 1 over an 8-step cycle (its reflex analysis
    on 10-ms steps), a 2-setting sensitivity grid; with ``short_trials`` 30-s trials
    analysed over 10 cycles."""
    params["cohort"]["subjects"] = ["S01", "S02"]
    params["model"]["subjects"] = [1]
    params["muscle_forces"]["n_steps"] = 8
    # 8 steps over the 2-s cycle: 25 sub-steps make h = 10 ms, a divisor of every delay
    params["reflex"]["sub_steps"] = 25
    if short_trials:
        params["synth"]["duration_s"] = 30.0
        params["preprocess"].update(drop_first=2, keep=10, drop_last=1, n_samples=3000)
        params["sensitivity"].update(dims=[6], delays_samples=[30], fit_start_ms=[0],
                                     fit_end_ms=[1000, 1500], horizons_s=[4.0],
                                     neighbour_pools=["all"], grid=False)


def _check_reruns(repo, dvc, run, targets, rerun: bool = True) -> None:
    """A second `dvc repro` runs nothing; a stability parameter reruns the trials but not
    the synthetic cohort nor the muscle forces; a model parameter reruns the muscle forces
    and no trial. With ``rerun`` False the stages that would rerun are read from
    `dvc status` (what `dvc repro` starts from) after the fingerprint stages (`trial_inputs`, …) have
    run, instead of running them."""
    params = yaml.safe_load((repo / "params.yaml").read_text())
    again = run(str(dvc), "repro", *targets)
    assert again.returncode == 0
    assert "Running stage" not in again.stdout, again.stdout
    results = ("stats_synthetic", "stats_published", "tables_6")

    def started(change):
        edited = params if rerun else copy.deepcopy(params)   # status: one change at a time
        change(edited)
        (repo / "params.yaml").write_text(yaml.safe_dump(edited, sort_keys=False))
        if rerun:
            res = run(str(dvc), "repro", *results)
            assert res.returncode == 0, res.stderr[-2000:]
            return set(re.findall(r"Running stage '([^']+)'", res.stdout))
        # the small fingerprint stages: their outputs are the trials' and model stages' input
        inputs = run(str(dvc), "repro", *INPUT_STAGES)
        assert inputs.returncode == 0, inputs.stderr[-2000:]
        res = run(str(dvc), "status", "--json", "--with-deps", *results)
        assert res.returncode == 0, res.stderr[-2000:]
        return set(json.loads(res.stdout))

    third = started(lambda p: p["stability"].update(fit_s=[0.0, 1.0]))
    assert TRIAL_STAGE in third
    assert not {"synth", "stats_published", "muscle_forces@1"} & third, third
    fourth = started(lambda p: p["model"]["hill"].update(stiffness_gain=8.0))
    assert "muscle_forces@1" in fourth
    assert TRIAL_STAGE not in fourth


def test_dvc_pipeline_reduced(tmp_path):
    """`dvc repro` of the study's results on two subjects with short trials and one model
    subject over an 8-step cycle, interrupted and run again: every stage they need runs,
    and the reruns are the ones the parameters ask for (the notebook, book and verify stages read these results; each
    is tested on its own in test_notebook, test_report and test_book, and all of them in
    the slow test below)."""
    repo, dvc, env, run = _dvc_repo(tmp_path, _reduced_study)
    # Killed in its first trials stage and run again (_interrupt_and_rerun: rc 0, sound
    # outputs, `dvc status` clean); the rerun runs every stage the kill left undone.
    again = _interrupt_and_rerun(repo, dvc, env, run, list(STUDY_TARGETS))
    stages = set(re.findall(r"Running stage '([^']+)'", again.stdout))
    assert {"aggregate", "synth_cycles", "muscle_forces@1", *STUDY_TARGETS} <= stages
    # the stage killed after writing its outputs had not been recorded: it runs again
    assert 2 * 8 - 1 <= sum(":trials@" in s for s in stages) <= 2 * 8
    assert len(list((repo / "results/trials").glob("*/*.nc"))) == 2 * 8 * 2
    assert (repo / "results/stability.nc").exists()
    assert (repo / "results/muscles/sub1.nc").exists()
    _check_reruns(repo, dvc, run, STUDY_TARGETS, rerun=False)


def _check_verify(repo, first) -> None:
    """The last stage checked the reduced run against the full committed reference: the
    trials and quantities it shares, not what its reduced params.yaml changes."""
    assert first.stdout.rstrip().rfind("Running stage 'verify'") > first.stdout.rfind(
        "Running stage 'book'")
    checked = json.loads((repo / "results/verify.json").read_text())
    assert checked["ok"] is True
    q = checked["quantities"]
    from trunkdyn.config import load_config
    from trunkdyn.stages.verify import params_hashes

    # The reference is refreshed after a full `dvc repro` (`trunkdyn verify --update`);
    # until then a changed trial section is reported, not compared (and the digest test
    # of tests/test_verify.py fails).
    ref = json.loads((ROOT / "results/reference.json").read_text())["params_sha256"]
    here = params_hashes(load_config(repo / "params.yaml"))
    stale = [s for s in ("synth", "preprocess", "stability") if ref[s] != here[s]]
    if stale:
        assert all(s in q["trials.lambda_max"]["not_compared"] for s in stale)
    else:
        assert q["trials.lambda_max"]["compared"] == 32 and q["trials.delay"]["compared"] == 32
    assert q["stats_published.F"]["compared"] == 7
    assert q["rest_lengths.rest_length_mm"]["compared"] == 6
    assert "cohort" in q["stats_synthetic.F"]["not_compared"]
    assert "muscle_forces" in q["muscle_forces.objective_W"]["not_compared"]
    # the 8-step cycles' stability and reflex figures: not the reference's 60-step ones
    assert "muscle_forces" in q["spine_stability.min_index_N_m_rad"]["not_compared"]
    assert "reflex" in q["reflex_stability.exponent_per_s"]["not_compared"]


@pytest.mark.slow
def test_dvc_pipeline_every_stage(tmp_path):
    """`dvc repro` of the whole pipeline, notebooks and book included, on two subjects
    (full-length trials) and one model subject over an 8-step cycle; then the reruns."""
    repo, dvc, env, run = _dvc_repo(tmp_path, lambda p: _reduced_study(p, short_trials=False))
    first = run(str(dvc), "repro")
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert (repo / "results/html/03_fatigue_stability.html").exists()
    assert (repo / "results/html/06_muscle_forces.html").exists()
    assert (repo / "results/book/index.html").exists()
    _check_verify(repo, first)
    _check_reruns(repo, dvc, run, ())


# ---- an interrupted `dvc repro`; no pickle files among the outputs ----------------------

def _dvc_repo(tmp_path: Path, edit) -> tuple:
    """A git-initialised copy of the repository with ``edit(params)`` applied to its
    params.yaml; returns (repo, dvc executable, environment, run)."""
    dvc = Path(sys.executable).with_name("dvc")
    if not dvc.exists():
        pytest.skip("dvc is not installed in this environment")
    repo = tmp_path / "repo"
    repo.mkdir()
    _copy_repo(repo)
    params = yaml.safe_load((repo / "params.yaml").read_text())
    edit(params)
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    env = dict(os.environ, PATH=str(dvc.parent) + os.pathsep + os.environ.get("PATH", ""))
    env.pop("TRUNKDYN_SCHEDULER", None)
    run = lambda *a: _run_bounded(a, repo, env)  # noqa: E731
    for cmd in (["git", "init", "-q"], ["git", "add", "-A"],
                ["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "t"]):
        assert run(*cmd).returncode == 0
    return repo, dvc, env, run


#: Longest a command of the pipeline tests may run, s (a reduced `dvc repro` takes 3-5 min).
COMMAND_TIMEOUT_S = 1200


def _run_bounded(args, cwd: Path, env: dict, timeout: float = COMMAND_TIMEOUT_S):
    """Run ``args`` in its own session with its output in files (so a process left behind
    cannot keep a pipe open); past ``timeout`` fail with the processes still running and
    the end of the output, after killing them."""
    import signal
    import tempfile

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(args, cwd=cwd, env=env, stdout=out, stderr=err, text=True,
                                start_new_session=True)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            ps = subprocess.run(["ps", "-o", "pid,ppid,etimes,args", "-s", str(proc.pid)],
                                capture_output=True, text=True).stdout
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            out.seek(0)
            err.seek(0)
            pytest.fail(f"{' '.join(map(str, args))} did not finish in {timeout} s\n"
                        f"still running:\n{ps}\nend of stdout:\n{out.read()[-3000:]}\n"
                        f"end of stderr:\n{err.read()[-3000:]}")
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(args, proc.returncode, out.read(), err.read())


def _output_files(repo: Path) -> list[Path]:
    """Every file the pipeline wrote: results/, data/ but the git files, DVC's cache."""
    tracked = set(subprocess.run(["git", "ls-files"], cwd=repo, capture_output=True, text=True,
                                 check=True).stdout.splitlines())
    out = []
    for top in ("results", "data", ".dvc/cache"):
        for p in sorted((repo / top).rglob("*")):
            if p.is_file() and str(p.relative_to(repo)) not in tracked:
                out.append(p)
    return out


def _is_pickle(path: Path) -> bool:
    """Pickle by name or by content (protocol 2-5 opcodes: PROTO n ... STOP)."""
    if path.suffix.lower() in (".pkl", ".pickle", ".joblib", ".pck"):
        return True
    with open(path, "rb") as fh:
        head = fh.read(2)
        fh.seek(max(0, path.stat().st_size - 1))
        tail = fh.read(1)
    return len(head) == 2 and head[0] == 0x80 and 2 <= head[1] <= 5 and tail == b"."


def _check_outputs_sound(repo: Path) -> None:
    """Every netCDF opens, every JSON parses, no temporary or pickle file anywhere."""
    import json

    import xarray as xr

    files = _output_files(repo)
    assert not [p for p in files if p.name.endswith(".tmp")]
    assert not [p for p in files if _is_pickle(p)]
    results = [p for p in files if p.parts[len(repo.parts)] == "results"]
    nc = [p for p in results if p.suffix == ".nc"]
    assert nc
    for p in nc:
        with xr.open_dataset(p, engine="scipy") as ds:
            ds.load()
    for p in results:
        if p.suffix == ".json":
            json.loads(p.read_text())


def _interrupt_and_rerun(repo, dvc, env, run, targets: list[str]) -> None:
    """Start `dvc repro`, SIGKILL its process group once the first per-trial result is
    written, then `dvc repro` again: rc 0, sound outputs, `dvc status` clean."""
    import signal
    import time

    log = (repo.parent / "killed.log").open("w")
    proc = subprocess.Popen([str(dvc), "repro", *targets], cwd=repo, env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    trials = repo / "results" / "trials"
    deadline = time.monotonic() + 600
    while proc.poll() is None and time.monotonic() < deadline:
        if list(trials.glob("*/*.nc")):
            break
        time.sleep(0.02)
    assert proc.poll() is None, "dvc repro ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    log.close()
    assert proc.returncode == -signal.SIGKILL
    cohort = yaml.safe_load((repo / "params.yaml").read_text())["cohort"]
    expected = len(cohort["subjects"]) * len(cohort["conditions"]) * 2
    assert len(list(trials.glob("*/*.nc"))) < expected        # interrupted mid-pipeline
    left = sorted(str(p.relative_to(repo)) for p in (repo / "results").rglob("*"))
    again = run(str(dvc), "repro", *targets)
    assert again.returncode == 0, (left, again.stdout[-3000:] + again.stderr[-3000:])
    assert "Running stage 'synth'" not in again.stdout        # finished stages are kept
    _check_outputs_sound(repo)
    # the whole study is `verify` and what it depends on (pipelines/experiments is not run)
    status = run(str(dvc), "status", "--with-deps", *(targets or ["verify"]))
    assert status.returncode == 0, status.stderr
    assert "up to date" in status.stdout, status.stdout
    return again


@pytest.mark.slow
def test_interrupted_dvc_repro_reruns_cleanly_full(tmp_path):
    """The whole pipeline (as in test_dvc_pipeline_every_stage: 2 subjects, model subject
    1 over 8 steps), killed in the first trials stage and run again."""
    repo, dvc, env, run = _dvc_repo(tmp_path, lambda p: _reduced_study(p, short_trials=False))
    _interrupt_and_rerun(repo, dvc, env, run, [])
    assert (repo / "results/html/06_muscle_forces.html").exists()


def test_pickle_detector(tmp_path):
    """_is_pickle finds a pickle by content whatever its name, and not a netCDF or JSON."""
    import pickle

    import xarray as xr

    (tmp_path / "a.bin").write_bytes(pickle.dumps({"x": [1.0, 2.0]}, protocol=4))
    (tmp_path / "b.dat").write_bytes(pickle.dumps("y", protocol=2))
    xr.Dataset({"v": ("t", [1.0, 2.0])}).to_netcdf(tmp_path / "c.nc", engine="scipy",
                                                   format="NETCDF3_64BIT")
    (tmp_path / "d.json").write_text('{"a": 1}\n')
    (tmp_path / "e.pkl").write_text("")
    assert [_is_pickle(tmp_path / n) for n in ("a.bin", "b.dat", "c.nc", "d.json", "e.pkl")] \
        == [True, True, False, False, True]


def test_results_readme_is_tracked_and_names_every_stage_output():
    """results/ is git-ignored except results/README.md, which names every output path of
    dvc.yaml under results/ and the stage that writes it, and results/reference.json
    (verify's reference of the key figures); no stage has results/ itself as
    an output (a tracked file inside a DVC output directory would clash with it)."""
    text = (ROOT / "results" / "README.md").read_text(encoding="utf-8")
    stages = {n.rsplit(":", 1)[-1]: s.get("do", s) for n, s in _pipeline_stages().items()}
    outs = {n: [o.rstrip("/") for o in s.get("outs", [])] for n, s in stages.items()}
    assert all(o != "results" for os_ in outs.values() for o in os_)
    writers = {n: os_ for n, os_ in outs.items() if any(o.startswith("results/") for o in os_)}
    assert len(writers) >= 10
    notebooks = sorted(n for n in writers if re.fullmatch(r"notebook_\d\d", n))
    for name, paths in writers.items():
        if name in notebooks:
            assert f"`{notebooks[0]}` … `{notebooks[-1]}`" in text, name
        else:
            assert f"`{name}`" in text, name
        for path in paths:
            assert f"`{path.split('/')[1].split('$')[0]}" in text, path     # trials, stats, …
    assert "SYNTHETIC" in text
    git = shutil.which("git")
    if git is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")

    def ignored(path):
        return subprocess.run([git, "check-ignore", "-q", path], cwd=ROOT).returncode == 0

    assert not ignored("results/README.md") and not ignored("results/reference.json")
    assert ignored("results/stability.nc") and ignored("results/book/index.html")
    tracked = subprocess.run([git, "ls-files", "results"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.split()
    assert tracked == ["results/README.md", "results/reference.json"]
