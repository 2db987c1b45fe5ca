"""Checking a mapping against a section and saying what is wrong: the dotted key, the value
given, what it must be, and the line of ``params.yaml`` it is on."""

from __future__ import annotations

import json
import re
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import InputError

__all__ = ["validate", "key_line"]


def _loc_default(root: BaseModel, loc: tuple) -> Any:
    """The default value at a location below ``root`` (None if not a field)."""
    node: Any = root
    for part in loc:
        if isinstance(node, BaseModel) and isinstance(part, str) and part in type(node).model_fields:
            node = getattr(node, part)
        elif isinstance(node, tuple) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            return None
    return node


def _given(data, loc: tuple):
    """The value at ``loc`` in the input ``data`` (None if absent)."""
    node = data
    for part in loc:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def _describe(error: dict, data, root: BaseModel, prefix: str = "") -> tuple[str, str]:
    """(dotted key, problem) of one pydantic error on the input ``data`` of a model whose
    defaults are ``root``; keys are named below ``prefix`` (a section's dotted name)."""
    loc = tuple(error["loc"])
    keys = [p for p in loc if isinstance(p, str)]
    where = ".".join([prefix, *keys] if prefix else keys)
    index = next((p for p in loc if isinstance(p, int)), None)
    got = error.get("input")
    kind = error["type"]
    default = _loc_default(root, tuple(p for p in loc if isinstance(p, str)))
    item = "" if index is None else f" (item {index + 1})"
    shown = json.dumps(got, ensure_ascii=False) if not isinstance(got, str) else repr(got)
    if kind == "extra_forbidden":
        parent = _loc_default(root, tuple(keys[:-1]))
        known = ", ".join(type(parent).model_fields) if isinstance(parent, BaseModel) else ""
        return where, f"unknown parameter {where!r}; known: {known}"
    if kind == "value_error" and not where:
        msg = str(error.get("ctx", {}).get("error", error["msg"]))
        key, _, rest = msg.partition(": ")
        return key, f"parameter {key!r}: {rest}"
    if kind == "value_error":
        msg = str(error.get("ctx", {}).get("error", error["msg"]))
        sub, _, rest = msg.partition(": ")
        full = f"{where}.{sub}" if rest and re.fullmatch(r"[a-z_0-9]+", sub) else where
        return full, f"parameter {full!r}: {rest or msg}"
    if kind == "missing" and index is not None and isinstance(default, tuple):
        given = _given(data, tuple(keys))
        count = len(given) if isinstance(given, list) else "?"
        return where, f"parameter {where!r} must be a list of {len(default)} values, got {count} values"
    if got is None and index is None:
        if isinstance(default, BaseModel):
            return where, (f"parameter {where!r} must be a mapping of keys (it is empty); "
                           f"remove it to use the defaults")
        return where, (f"parameter {where!r} has no value; give one or remove the line to "
                       f"use the default ({json.dumps(default)})")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return where, f"parameter {where!r} must be a mapping of keys, got {shown}"
    if kind in ("int_type", "int_from_float", "int_parsing"):
        want = "a whole number" + (" or null" if default is None and index is None else "")
        return where, f"parameter {where!r}{item} must be {want}, got {shown}"
    if kind in ("float_type", "float_parsing", "finite_number"):
        finite = " finite" if kind == "finite_number" else ""
        return where, f"parameter {where!r}{item} must be a{finite} number, got {shown}"
    if kind in ("bool_type", "bool_parsing"):
        return where, f"parameter {where!r} must be true or false, got {shown}"
    if kind in ("string_type",):
        want = "text" + (" or null" if default is None else "")
        return where, f"parameter {where!r}{item} must be {want}, got {shown}"
    if kind == "literal_error":
        allowed = ", ".join(re.findall(r"'([^']*)'", error["ctx"]["expected"]))
        return where, f"parameter {where!r}{item} must be one of {allowed}, got {shown}"
    if kind in ("tuple_type", "list_type"):
        return where, f"parameter {where!r} must be a list, got {shown}"
    if kind in ("too_long", "too_short"):
        ctx = error.get("ctx", {})
        if kind == "too_short" and ctx.get("min_length") == 1 and got == []:
            return where, f"parameter {where!r} must be a non-empty list, got []"
        n = len(default) if isinstance(default, tuple) else None
        if n is not None and n == ctx.get("max_length", ctx.get("min_length")):
            count = len(got) if isinstance(got, list) else shown
            return where, f"parameter {where!r} must be a list of {n} values, got {count} values"
        return where, f"parameter {where!r} has the wrong number of values ({error['msg']})"
    if kind == "string_pattern_mismatch":
        return where, f"parameter {where!r}{item}: {shown} is not of the form S01"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        bound = {"greater_than": "greater than", "greater_than_equal": "at least",
                 "less_than": "less than", "less_than_equal": "at most"}[kind]
        limit = next(iter(error["ctx"].values()))
        limit = f"{limit:g}" if isinstance(limit, (int, float)) else limit
        return where, f"parameter {where!r}{item} must be {bound} {limit}, got {shown}"
    return where, f"parameter {where!r}{item}: {error['msg']}"


def _as_json(data) -> str:
    try:
        return json.dumps(data, allow_nan=True)
    except TypeError:                                    # e.g. a YAML date
        return json.dumps(data, default=str, allow_nan=True)


def validate(cls, data: dict, *, text: str | None = None, source: str | None = None,
             prefix: str = ""):
    """``cls`` (a :class:`Section`) from a mapping, checked; errors as InputError naming
    the dotted key (``prefix`` + key) and, with ``text``, its line in ``source``."""
    if not isinstance(data, dict):
        raise InputError("must hold a mapping of sections", source=source)
    try:
        return cls.model_validate_json(_as_json(data))
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        key, problem = _describe(first, data, cls(), prefix)
        line = None if text is None or not key else key_line(text, key)
        raise InputError(problem, source=source,
                         where=None if line is None else f"line {line}") from None


def key_line(text: str, dotted: str) -> int | None:
    """1-based line of the key ``section.key`` in the YAML ``text`` (None if absent)."""
    try:
        node = yaml.compose(text)
    except yaml.YAMLError:  # pragma: no cover - text was parsed before
        return None
    line = None
    for part in dotted.split("."):
        if not isinstance(node, yaml.MappingNode):
            return line
        for k, v in node.value:
            if k.value == part:
                line, node = k.start_mark.line + 1, v
                break
        else:
            return line
    return line
