"""Stage ``trial_inputs``: one small file that changes exactly when the code or the
parameters of the per-trial stages change.

The 80 ``trials`` stages (one per subject × condition) share their code (``io``,
``segments``, ``kinematics``, ``stability``, ``stages/trials.py``) and their parameters
(``preprocess``, ``stability``). Listed in every one of them, DVC hashes the five code
paths and reads ``params.yaml`` 80 times on every ``dvc status``, and writes the 25
parameter values and five code hashes 80 times into ``dvc.lock``, which it parses and
rewrites in full after every stage (benchmarks/README.md, "The pipeline"). This stage
lists them once; each ``trials`` stage depends on its output instead: the SHA-256 of each
code file's content and the parameter values, as JSON. Its bytes change if and only if a
code file's content or a listed parameter value changes, so the trials rerun exactly
when they did before, and a ``dvc status`` names this stage as the changed one.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..config import Config
from ..errors import InputError
from ..io import write_text_atomic

__all__ = ["code_files", "fingerprint", "write_fingerprint"]


def code_files(paths) -> list[Path]:
    """The files of ``paths`` (a file, or a directory's ``*.py`` files, recursively),
    sorted; a missing path is an :class:`~trunkdyn.errors.InputError`."""
    files: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            files.extend(sorted(f for f in p.rglob("*.py") if "__pycache__" not in f.parts))
        elif p.is_file():
            files.append(p)
        else:
            raise InputError(f"no such file or directory: {p}", source=str(p))
    return sorted(set(files), key=lambda f: f.as_posix())


def fingerprint(paths, sections, config: Config) -> dict:
    """``{"code": {path: sha256 of its content}, "params": {section: values}}`` of the code
    ``paths`` and the configuration's ``sections`` (names of its sections)."""
    dumped = config.model_dump(mode="json")
    unknown = [s for s in sections if s not in dumped]
    if unknown:
        raise InputError(f"unknown parameter section(s) {', '.join(unknown)}; "
                         f"known: {', '.join(dumped)}")
    code = {f.as_posix(): hashlib.sha256(f.read_bytes()).hexdigest() for f in code_files(paths)}
    return {"code": code, "params": {s: dumped[s] for s in sections}}


def write_fingerprint(paths, sections, config: Config, out) -> dict:
    """Write :func:`fingerprint` to ``out`` (JSON, atomically); return it."""
    fp = fingerprint(paths, sections, config)
    write_text_atomic(out, json.dumps(fp, indent=1, sort_keys=True) + "\n")
    return fp
