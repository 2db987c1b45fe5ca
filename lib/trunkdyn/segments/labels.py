"""Anatomical roles of markers and segments, and how a file's labels are matched to them.

Roles
-----
=========  ==============================================================================
role       landmark (marker sets that use it)
=========  ==============================================================================
C7         spinous process of the 7th cervical vertebra (Plug-in Gait, ISB)
T10        spinous process of the 10th thoracic vertebra (Plug-in Gait)
T8         spinous process of the 8th thoracic vertebra (ISB thorax, Wu et al. 2005)
CLAV       jugular (suprasternal) notch (Plug-in Gait CLAV; ISB IJ)
STRN       xiphoid process (Plug-in Gait STRN; ISB PX)
LASI/RASI  left/right anterior superior iliac spine
LPSI/RPSI  left/right posterior superior iliac spine
SACR       sacrum (Plug-in Gait, instead of the two PSIS)
THORAX     a ROTATION segment of the thorax (T10 sensor, Visual3D ``torso``/``thorax``)
PELVIS     a ROTATION segment of the pelvis (S1 sensor, Visual3D ``pelvis``)
=========  ==============================================================================

Matching
--------
A label matches a role when its *key* is one of the role's aliases. The key is the label
without a subject prefix (``Name:LASI`` → ``LASI``), in lower case, with everything but
letters and digits removed (``l asis``, ``L_ASIS``, ``L.ASIS`` → ``lasis``). The aliases
of the sided roles are every combination of a side (``l``/``left`` or ``r``/``right``, as
prefix or suffix) with a base (``asi``, ``asis``, ``ias`` for the ASIS; ``psi``, ``psis``,
``ips`` for the PSIS), so ``LASI``, ``LASIS``, ``ASISl``, ``L_IAS`` (Qualisys), ``l asis``
(BTS) and ``LeftASIS`` are all LASI. The other aliases are in :data:`ALIASES`. When several
labels match a role, one whose key is the role's own name wins (``LASI`` over ``LASIS``);
otherwise the role is ambiguous and an explicit map is needed (``--markers``).

An explicit map (:func:`trunkdyn.io.marker_map.read_marker_map`) names the label of any
role; its label must be in the file, exactly or up to case and the subject prefix.
"""

from __future__ import annotations

import re

from ..errors import InputError

__all__ = ["MARKER_ROLES", "SEGMENT_ROLES", "MAP_ROLES", "ALIASES", "label_key",
           "find_role", "find_roles"]

#: Marker roles (see the module docstring).
MARKER_ROLES = ("C7", "T10", "T8", "CLAV", "STRN", "LASI", "RASI", "LPSI", "RPSI", "SACR")
#: ROTATION-segment roles.
SEGMENT_ROLES = ("THORAX", "PELVIS")
#: Every role a marker map may name.
MAP_ROLES = MARKER_ROLES + SEGMENT_ROLES


def _sided(side: str, bases: tuple[str, ...]) -> frozenset[str]:
    sides = ("l", "left") if side == "l" else ("r", "right")
    return frozenset([s + b for s in sides for b in bases] + [b + s for s in sides for b in bases])


#: Keys (lower case, letters and digits) that match each marker role.
ALIASES: dict[str, frozenset[str]] = {
    "C7": frozenset({"c7", "cv7", "vc7", "c7sp"}),
    "T10": frozenset({"t10", "th10", "tv10", "t10sp"}),
    "T8": frozenset({"t8", "th8", "tv8", "t8sp"}),
    "CLAV": frozenset({"clav", "ij", "jn", "sjn", "snj", "ster", "jugularnotch",
                       "suprasternalnotch", "incisurajugularis"}),
    "STRN": frozenset({"strn", "px", "xp", "xiph", "xiphoid", "sxs", "sternum"}),
    "LASI": _sided("l", ("asi", "asis", "ias")),
    "RASI": _sided("r", ("asi", "asis", "ias")),
    "LPSI": _sided("l", ("psi", "psis", "ips")),
    "RPSI": _sided("r", ("psi", "psis", "ips")),
    "SACR": frozenset({"sacr", "sacrum", "sacral", "sac"}),
}


def label_key(label: str) -> str:
    """The matching key of a label: no subject prefix, lower case, letters and digits."""
    name = str(label).strip().rsplit(":", 1)[-1]
    return re.sub(r"[^0-9a-z]", "", name.lower())


def _matches(labels, wanted: str) -> list[int]:
    """Indices of ``labels`` equal to ``wanted`` exactly, else up to case and prefix."""
    exact = [i for i, lab in enumerate(labels) if lab.strip() == wanted.strip()]
    if exact:
        return exact
    w = wanted.strip().lower()
    loose = [i for i, lab in enumerate(labels) if lab.strip().lower() == w]
    if loose:
        return loose
    bare = w.rsplit(":", 1)[-1]
    return [i for i, lab in enumerate(labels) if lab.strip().lower().rsplit(":", 1)[-1] == bare]


def find_role(labels, role: str, *, mapping: dict | None = None, aliases=None,
              source: str | None = None, what: str = "marker") -> int | None:
    """Index of the label of ``role`` in ``labels``, or None if none matches.

    ``mapping`` (an explicit ``{ROLE: label}``) wins over the aliases (``aliases``:
    a set of keys, default :data:`ALIASES` of the role).

    Raises
    ------
    InputError
        A mapped label that is not in the file, or a role matched by several labels.
    """
    labels = list(labels)
    if mapping and role in mapping:
        hits = _matches(labels, mapping[role])
        if not hits:
            raise InputError(f"the marker map names {mapping[role]!r} for {role}, but the "
                             f"file has no {what} of that label", source=source)
        if len(hits) > 1:
            raise InputError(f"the marker map's {role} label {mapping[role]!r} appears "
                             f"{len(hits)} times in the file; it is ambiguous", source=source)
        return hits[0]
    keys = ALIASES[role] if aliases is None else aliases
    hits = [i for i, lab in enumerate(labels) if lab and label_key(lab) in keys]
    if len(hits) > 1:
        own = [i for i in hits if label_key(labels[i]) == role.lower()]
        if len(own) == 1:
            return own[0]
        shown = ", ".join(repr(labels[i]) for i in hits[:6])
        raise InputError(f"{len(hits)} {what}s could be {role} ({shown}); name the one to "
                         f"use in a marker map (--markers, a line '{role}: <label>')",
                         source=source)
    return hits[0] if hits else None


def find_roles(labels, roles, *, mapping=None, source=None) -> dict[str, int]:
    """``{role: index}`` of the roles of ``roles`` found in ``labels`` (absent ones left out)."""
    out = {}
    for role in roles:
        i = find_role(labels, role, mapping=mapping, source=source)
        if i is not None:
            out[role] = i
    return out
