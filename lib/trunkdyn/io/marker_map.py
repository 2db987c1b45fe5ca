"""The marker map of ``--markers map.yaml``: a flat ``ROLE: label`` mapping.

Each line names the label in the file of one anatomical role, e.g.::

    # the S2M shoulder marker set (Vicon.c3d of ezc3d's test files)
    C7: Daphnee:T1
    CLAV: Daphnee:STER
    STRN: Daphnee:XIPH
    LASI: Daphnee:ASISl

The roles themselves (which exist, what each means) are :mod:`trunkdyn.segments`'; this
module only reads the file and checks its shape, naming the line of a problem.
"""

from __future__ import annotations

import os

from ..errors import InputError
from .validate import read_text_file

__all__ = ["read_marker_map"]


def _keys(text: str) -> list[tuple[str, int]]:
    """(key in upper case, 1-based line) of every ``key: value`` line."""
    out = []
    for k, line in enumerate(text.splitlines(), 1):
        body = line.split("#", 1)[0]
        if ":" in body and body.strip():
            out.append((body.split(":", 1)[0].strip().strip("'\"").upper(), k))
    return out


def read_marker_map(path: str | os.PathLike, *, roles=None) -> dict[str, str]:
    """``{ROLE: label}`` from a YAML file of ``ROLE: label`` lines.

    Parameters
    ----------
    path : path-like
        The map file.
    roles : iterable of str, optional
        The roles allowed (upper case); another key is an error naming its line.

    Raises
    ------
    InputError
        The file is missing, not YAML, not a flat mapping of text to text, names a role
        twice (YAML keeps the last; it is refused here) or names an unknown role.
    """
    import yaml

    source = str(path)
    text = read_text_file(path, "a marker map (ROLE: label lines)")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise InputError("is not valid YAML", source=source,
                         where=None if mark is None else f"line {mark.line + 1}") from None
    if data is None:
        raise InputError("is empty: a marker map needs ROLE: label lines", source=source)
    if not isinstance(data, dict):
        raise InputError("must be a mapping of ROLE: label lines", source=source)
    allowed = None if roles is None else {str(r).upper() for r in roles}
    lines = _keys(text)
    for role, _ in lines:
        hits = [k for r, k in lines if r == role]
        if len(hits) > 1:
            raise InputError(f"role {role} is named twice", source=source,
                             where=f"line {hits[1]}")
    out: dict[str, str] = {}
    for key, value in data.items():
        role = str(key).strip().upper()
        where = next((f"line {k}" for r, k in lines if r == role), None)
        if allowed is not None and role not in allowed:
            raise InputError(f"unknown role {key!r}; the roles are "
                             f"{', '.join(sorted(allowed))}", source=source, where=where)
        if not isinstance(value, str) or not value.strip():
            raise InputError(f"role {role} needs a marker or segment label (text), got "
                             f"{value!r}", source=source, where=where)
        if role in out:
            raise InputError(f"role {role} is named twice", source=source, where=where)
        out[role] = value.strip()
    return out
