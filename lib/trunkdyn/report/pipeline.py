"""The pipeline's stage families and the edges between them, parsed from ``dvc.yaml``.

``foreach`` and ``matrix`` values given as ``${...}`` are resolved in ``params.yaml`` and the
file's ``vars`` to count each family's stages; an edge joins two families when an output of
one lies inside (or is) a dependency of the other.
"""

from __future__ import annotations

import fnmatch
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..errors import InputError

__all__ = ["Stage", "read_stages", "stage_edges"]


@dataclass(frozen=True)
class Stage:
    """One DVC stage, or one family of a ``foreach``/``matrix`` stage.

    Paths and the command keep the family's placeholders as ``{name}`` (``${item.subject}``
    → ``{subject}``, ``${item}`` → ``{item}``).
    """

    name: str
    count: int
    cmd: str
    deps: tuple[str, ...]
    outs: tuple[str, ...]
    params: tuple[str, ...]

    @property
    def notebook(self) -> str | None:
        """The notebook a ``trunkdyn notebook`` stage runs (its stem), else None."""
        words = self.cmd.split()
        if len(words) > 2 and words[:2] == ["trunkdyn", "notebook"]:
            return Path(words[2]).stem
        return None

    @property
    def data_deps(self) -> tuple[str, ...]:
        """The deps that are data (under ``data/`` or ``results/``)."""
        return tuple(d for d in self.deps if d.split("/", 1)[0] in ("data", "results"))


_VAR = re.compile(r"\$\{\s*([^}]+?)\s*\}")


def _lookup(name: str, variables: dict, source: str):
    value = variables
    for key in name.split("."):
        if not isinstance(value, dict) or key not in value:
            raise InputError(f"cannot resolve ${{{name}}} (not in params.yaml or vars)",
                             source=source)
        value = value[key]
    return value


def _resolve(value, variables: dict, source: str):
    """A ``foreach``/``matrix`` value: a literal list/dict or a whole ``${...}`` reference."""
    if isinstance(value, str):
        m = _VAR.fullmatch(value.strip())
        if not m:
            raise InputError(f"cannot expand {value!r}", source=source)
        return _lookup(m.group(1), variables, source)
    return value


def _template(text: str) -> str:
    return _VAR.sub(lambda m: "{" + m.group(1).removeprefix("item.") + "}", text)


def _paths(entries) -> tuple[str, ...]:
    out = []
    for e in entries or ():
        out.append(_template(next(iter(e)) if isinstance(e, dict) else str(e)))
    return tuple(out)


def _params_keys(entries) -> tuple[str, ...]:
    out = []
    for e in entries or ():
        if isinstance(e, dict):                       # {file: [keys]}
            for keys in e.values():
                out += [str(k) for k in (keys or [])]
        else:
            out.append(str(e))
    return tuple(out)


def read_stages(dvc_yaml="dvc.yaml", params_yaml="params.yaml") -> list[Stage]:
    """The stages of ``dvc_yaml``, one per stage family, in file order.

    ``foreach`` and ``matrix`` values given as ``${...}`` are resolved in ``params_yaml``
    (DVC's default variables) and the file's own ``vars`` mappings, to count the stages of
    each family.
    """
    src, path = str(dvc_yaml), Path(dvc_yaml)
    if not path.is_file():
        raise InputError("no such pipeline file", source=src)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise InputError(f"is not valid YAML ({exc})", source=src) from None
    stages = doc.get("stages")
    if not isinstance(stages, dict):
        raise InputError("has no 'stages' mapping", source=src)
    variables = {}
    if Path(params_yaml).exists():
        variables.update(yaml.safe_load(Path(params_yaml).read_text(encoding="utf-8")) or {})
    for v in doc.get("vars", []) or []:
        if isinstance(v, dict):
            variables.update(v)
    out = []
    for name, spec in stages.items():
        where = f"{src}, stage {name}"
        if "foreach" in spec:
            items = _resolve(spec["foreach"], variables, where)
            count, body = len(items), spec.get("do", {})
        elif "matrix" in spec:
            axes = [_resolve(v, variables, where) for v in spec["matrix"].values()]
            count, body = math.prod(len(a) for a in axes), spec
        else:
            count, body = 1, spec
        cmd = body.get("cmd", "")
        cmd = " ".join(cmd) if isinstance(cmd, list) else str(cmd)
        out.append(Stage(name=name, count=count, cmd=" ".join(_template(cmd).split()),
                         deps=_paths(body.get("deps")), outs=_paths(body.get("outs")),
                         params=_params_keys(body.get("params"))))
    return out


def _pattern(part: str) -> str:
    return re.sub(r"\{[^}]*\}", "*", part)


def _related(a: str, b: str) -> bool:
    """Whether one path lies inside (or is) the other; ``{placeholders}`` match anything."""
    pa, pb = a.strip("/").split("/"), b.strip("/").split("/")
    for x, y in zip(pa, pb):
        if not (fnmatch.fnmatchcase(x, _pattern(y)) or fnmatch.fnmatchcase(y, _pattern(x))):
            return False
    return True


def stage_edges(stages) -> list[tuple[str, str]]:
    """Edges (producer, consumer) between stage families: an out of one is a dep of the other."""
    edges = []
    for a, b in itertools.product(stages, repeat=2):
        if a.name != b.name and any(_related(o, d) for o in a.outs for d in b.deps):
            edges.append((a.name, b.name))
    return edges
