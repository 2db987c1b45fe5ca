"""Subject files: a subject's anthropometry for the trunk model, as YAML.

.. code-block:: yaml

    # subject.yaml
    mass_kg: 81.7          # body mass, kg
    height_m: 1.73         # stature, m (or torso_length_m: C7 to the mid-hip joint centre)
    sex: male              # male or female (de Leva's trunk-to-stature ratio)

:func:`read_subject_file` validates the keys and types and returns the keyword arguments of
:func:`trunkdyn.model.anthropometry.scaled_subject`, which checks the ranges.
"""

from __future__ import annotations

import yaml

from ..errors import InputError

__all__ = ["FIELDS", "read_subject_file"]

#: The keys of a subject file and their types.
FIELDS = {"mass_kg": float, "height_m": float, "torso_length_m": float, "sex": str}


def read_subject_file(path) -> dict:
    """The ``scaled_subject`` keyword arguments of a subject file (module docstring)."""
    from .validate import read_text_file

    src = str(path)
    try:
        data = yaml.safe_load(read_text_file(path, "a subject file"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise InputError(f"is not valid YAML ({getattr(exc, 'problem', exc)})", source=src,
                         where=where) from None
    if not isinstance(data, dict):
        raise InputError("must be a mapping of mass_kg, height_m (or torso_length_m), sex",
                         source=src)
    unknown = sorted(set(data) - set(FIELDS))
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(map(str, unknown))}; a subject file has "
                         f"{', '.join(FIELDS)}", source=src)
    if "mass_kg" not in data:
        raise InputError("has no mass_kg", source=src)
    out = {}
    for key, value in data.items():
        kind = FIELDS[key]
        if kind is float and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise InputError(f"{key} must be a number, got {value!r}", source=src)
        if kind is str and not isinstance(value, str):
            raise InputError(f"{key} must be text, got {value!r}", source=src)
        out[key] = kind(value)
    return out
