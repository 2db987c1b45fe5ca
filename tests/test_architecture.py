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
    return node.name.endswith("_kernel") or bool(names & {"njit", "jit", "_lazy_njit"})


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
