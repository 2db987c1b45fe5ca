"""The package's shape (ARCHITECTURE.md): its layers, no import cycle, small modules.

The layers are import-linter contracts in pyproject.toml (`lint-imports`); the cycle and
size checks read the package's own sources.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

LIB = ROOT / "lib" / "trunkdyn"
#: Longest module and function (lines) the package allows (compiled numba kernels aside).
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 100


def _lint_imports(pythonpath: Path) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():
        pytest.fail("lint-imports (import-linter) is missing: bash tools/setup.sh")
    env = dict(os.environ, PYTHONPATH=str(pythonpath))
    return subprocess.run([str(exe), "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def test_import_contracts_are_kept():
    res = _lint_imports(ROOT / "lib")
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    assert "1 kept, 0 broken" in res.stdout


def test_an_upward_import_breaks_the_contract(tmp_path):
    """The check can fail: a science module importing the command line is reported."""
    copy = tmp_path / "lib" / "trunkdyn"
    shutil.copytree(LIB, copy, ignore=shutil.ignore_patterns("__pycache__"))
    delay = copy / "stability" / "delay.py"
    delay.write_text(delay.read_text() + "\n\ndef _bad():\n    from .. import cli  # noqa\n")
    res = _lint_imports(tmp_path / "lib")
    assert res.returncode != 0
    assert "trunkdyn.stability.delay -> trunkdyn.cli" in res.stdout


def _imports(path: Path, module: str) -> set[str]:
    """trunkdyn modules imported by one source file (absolute names, any depth)."""
    tree = ast.parse(path.read_text())
    pkg = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("trunkdyn")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.startswith("trunkdyn"):
                out.add(name)
                out |= {f"{name}.{a.name}" for a in node.names}
    return out


def _modules() -> dict[str, Path]:
    out = {}
    for p in LIB.rglob("*.py"):
        rel = p.relative_to(LIB.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def test_no_import_cycle_between_modules():
    """No module reaches itself through imports (a package importing its own submodules
    is not a cycle unless a submodule imports the package back through another)."""
    import networkx as nx

    mods = _modules()
    g = nx.DiGraph()
    for name, path in mods.items():
        g.add_node(name)
        for target in _imports(path, name):
            while target not in mods and "." in target:
                target = target.rsplit(".", 1)[0]          # `from pkg import name`
            if target in mods and target != name and not name.startswith(target + "."):
                g.add_edge(name, target)
    cycles = list(nx.simple_cycles(g))
    assert not cycles, f"import cycles: {cycles[:5]}"


def _is_kernel(node: ast.FunctionDef) -> bool:
    """A numba kernel: decorated with njit/_lazy_njit or named *_kernel."""
    names = {getattr(d, "id", getattr(d, "attr", "")) for d in node.decorator_list}
    names |= {getattr(getattr(d, "func", None), "id", "") for d in node.decorator_list}
    return node.name.endswith("_kernel") or bool(names & {"njit", "jit", "numba_kernel"})


def test_modules_and_functions_are_small():
    too_long = []
    for name, path in sorted(_modules().items()):
        text = path.read_text()
        if text.count("\n") > MAX_MODULE_LINES:
            too_long.append(f"module {name}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _is_kernel(node):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    too_long.append(f"function {name}.{node.name}: {n} lines")
    assert not too_long, "\n".join(too_long)


def _stage_imports(lib: Path) -> list[str]:
    """``stage -> stage`` for every import of one stage of ``trunkdyn.stages`` by another.
    A stage is a module of the package or a subpackage (``stages/verify/``), whose own
    modules it may import; the package's ``__init__`` imports none."""
    stages = {p.stem: p for p in (lib / "stages").glob("*.py") if p.name != "__init__.py"}
    stages |= {p.parent.name: p.parent for p in (lib / "stages").glob("*/__init__.py")}
    found = []
    for stage, where in sorted(stages.items()):
        files = sorted(where.rglob("*.py")) if where.is_dir() else [where]
        for path in files:
            rel = path.relative_to(lib).with_suffix("").parts
            name = ".".join(("trunkdyn",) + (rel[:-1] if rel[-1] == "__init__" else rel))
            for target in _imports(path, name):
                parts = target.split(".")
                if len(parts) >= 3 and parts[:2] == ["trunkdyn", "stages"] and \
                        parts[2] in stages and parts[2] != stage:
                    found.append(f"trunkdyn.stages.{stage} -> trunkdyn.stages.{parts[2]}")
    return sorted(set(found))


def test_every_stage_is_a_leaf():
    """No stage imports another: what two stages share (the model and problem assembly,
    the per-trial analysis, the tidy ANOVA table) lives in the library below them
    (ARCHITECTURE.md, "Layers")."""
    assert _stage_imports(LIB) == []


def test_a_stage_importing_a_stage_breaks_the_leaf_rule(tmp_path):
    copy = tmp_path / "trunkdyn"
    shutil.copytree(LIB, copy, ignore=shutil.ignore_patterns("__pycache__"))
    tables = copy / "stages" / "tables.py"
    tables.write_text(tables.read_text() + "\n\ndef _bad():\n    from .muscle_forces import muscle_forces  # noqa\n")
    assert _stage_imports(copy) == ["trunkdyn.stages.tables -> trunkdyn.stages.muscle_forces"]


def _cli_writes(lib: Path) -> list[str]:
    """Where a module of the command line writes a file itself: imports a writer of
    ``trunkdyn.io`` (``write_*``, ``atomic_path``) or calls ``open``, ``write_text`` or
    ``write_bytes`` (``os.open`` of the null device, for a closed pipe, is not a file
    written)."""
    found = []
    for path in sorted((lib / "cli").glob("*.py")):
        if path.name == "warmup.py":      # the warm server's start-up: a temporary directory
            continue
        name = f"trunkdyn.cli.{path.stem}"
        for target in _imports(path, name):
            leaf = target.rsplit(".", 1)[-1]
            if target.startswith("trunkdyn.io") and (leaf.startswith("write_") or
                                                      leaf == "atomic_path"):
                found.append(f"{name} imports {target}")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call):
                fn = node.func
                if isinstance(fn, ast.Name) and fn.id == "open" or \
                        isinstance(fn, ast.Attribute) and fn.attr in ("write_text", "write_bytes"):
                    called = fn.id if isinstance(fn, ast.Name) else fn.attr
                    found.append(f"{name} calls {called} (line {node.lineno})")
    return found


def test_commands_leave_writing_to_the_stages():
    """A command parses, calls a stage and prints; the stage writes its outputs (through
    ``trunkdyn.io``, atomically), so the command line and the notebooks get the same files."""
    assert _cli_writes(LIB) == []


def test_a_command_writing_a_file_breaks_the_rule(tmp_path):
    copy = tmp_path / "trunkdyn"
    shutil.copytree(LIB, copy, ignore=shutil.ignore_patterns("__pycache__"))
    model = copy / "cli" / "model.py"
    model.write_text(model.read_text() + "\n\ndef _bad(path, ds):\n"
                     "    from ..io import write_netcdf\n    write_netcdf(ds, path)\n"
                     "    open(path, 'w')\n")
    assert _cli_writes(copy) == ["trunkdyn.cli.model imports trunkdyn.io.write_netcdf",
                                 "trunkdyn.cli.model calls open (line "
                                 f"{model.read_text().count(chr(10))})"]
