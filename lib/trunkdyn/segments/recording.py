"""A C3D file's trunk and pelvis as the two-segment recording of the stability pipeline.

:func:`c3d_recording` finds the thorax and the pelvis in a :class:`~trunkdyn.io.c3d.C3DContent`,
in this order:

1. **ROTATION segments**: the pair named in the marker map (roles ``THORAX`` and
   ``PELVIS``), else the first of the pairs of :data:`SEGMENT_PAIRS` in the file (labels
   matched up to case, subject prefix and a ``_4X4`` suffix): ``T10``/``S1`` (the
   dissertation's sensors, in their own axes), ``torso``/``pelvis`` and ``thorax``/``pelvis``
   (Visual3D's segment axes, :mod:`trunkdyn.segments.frames`).
2. **Sensors as markers** ``T10_O/_X/_Y`` and ``S1_O/_X/_Y`` (:func:`trunkdyn.io.c3d.write_c3d`).
3. **Anatomical markers**: the thorax of Plug-in Gait (C7, T10, CLAV, STRN) or, without
   T10, of the ISB (C7, T8, IJ = CLAV, PX = STRN); the pelvis of LASI, RASI and LPSI + RPSI
   (or SACR). Labels are matched by :mod:`trunkdyn.segments.labels` (aliases, subject
   prefixes) or named in the marker map.

Missing samples are handled by :mod:`trunkdyn.segments.gaps`: the frames before the first
and after the last in which everything needed is present are trimmed, gaps inside up to
``max_gap_s`` are filled (marker trajectories, or segment orientation angles), a longer
gap is an error naming the frames. The result is the Dataset of
:func:`trunkdyn.io.validate.sensor_dataset` (sensor ``T10`` = thorax, ``S1`` = pelvis)
with attributes saying what was read: ``c3d_content``, ``thorax_definition``,
``pelvis_definition``, ``labels_used`` (JSON ``{role: label}``), ``frames_trimmed_start``,
``frames_trimmed_end``, ``gaps_filled`` (count), ``gap_frames`` (JSON list of
``[first, last]`` C3D frame numbers), ``frame_count_basis``; for markers also
``rigid_tolerance_mm`` and ``rigid_outlier_frames`` (JSON ``[[cluster, first, last], ...]``:
the frames in which a segment's markers were not rigid, :mod:`trunkdyn.segments.rigidity`,
made gaps).
"""

from __future__ import annotations

import json

import numpy as np

from ..config import DEFAULTS
from ..errors import InputError
from ..io.c3d import MARKER_SUFFIXES, C3DContent
from ..io.validate import RATE_TOL, sensor_dataset
from . import frames as fr
from .gaps import common_span, fill_gaps, fill_rotation_gaps
from .labels import MARKER_ROLES, find_role, find_roles, label_key
from .rigidity import UNIT_MM, drop_outliers

__all__ = ["SEGMENT_PAIRS", "c3d_recording"]

#: ROTATION segment pairs looked for, (thorax, pelvis, axis convention), in this order.
SEGMENT_PAIRS = (("T10", "S1", "sensor"), ("torso", "pelvis", "visual3d"),
                 ("thorax", "pelvis", "visual3d"))

_PIG = ("C7", "T10", "CLAV", "STRN")
_ISB = ("C7", "T8", "CLAV", "STRN")
#: How the ISB's landmark names appear in messages.
_ISB_NAMES = {"CLAV": "IJ (CLAV)", "STRN": "PX (STRN)"}


def _segment_key(label: str) -> str:
    key = label_key(label)
    return key[:-3] if key.endswith("4x4") else key


def _rotation_source(content: C3DContent, mapping: dict):
    """(indices, labels, axis conventions) of the thorax and pelvis segments, or None."""
    labels = content.rotation_labels
    if not labels or content.rotations.shape[0] == 0:
        if mapping and ("THORAX" in mapping or "PELVIS" in mapping):
            raise InputError("the marker map names ROTATION segments (THORAX/PELVIS) but the "
                             "file has no ROTATION data", source=content.source)
        return None
    if mapping and ("THORAX" in mapping or "PELVIS" in mapping):
        missing = [r for r in ("THORAX", "PELVIS") if r not in mapping]
        if missing:
            raise InputError(f"the marker map names one ROTATION segment; add {missing[0]}",
                             source=content.source)
        idx = [find_role(labels, r, mapping=mapping, source=content.source, what="segment")
               for r in ("THORAX", "PELVIS")]
        pair = tuple(labels[i] for i in idx)
        return idx, pair, tuple(_convention(p) for p in pair)
    keys = [_segment_key(lab) for lab in labels]
    for thorax, pelvis, convention in SEGMENT_PAIRS:
        hits = [[i for i, k in enumerate(keys) if k == name.lower()] for name in (thorax, pelvis)]
        if not all(hits):
            continue
        for name, h in zip((thorax, pelvis), hits):
            if len(h) > 1:
                raise InputError(f"ROTATION segment {name!r} appears {len(h)} times; it is "
                                 "ambiguous (name one in a marker map: THORAX/PELVIS)",
                                 source=content.source)
        idx = [h[0] for h in hits]
        return idx, tuple(labels[i] for i in idx), (convention, convention)
    return None


def _convention(label: str) -> str:
    """Axis convention of a ROTATION segment: the dissertation's sensors (``T10``, ``S1``)
    in their own axes, any other segment in Visual3D's."""
    return "sensor" if _segment_key(label) in ("t10", "s1") else "visual3d"


def _marker_roles(content: C3DContent, mapping: dict) -> dict[str, int]:
    """``{role: index}`` of the anatomical marker roles found in the file."""
    return find_roles(content.point_labels, MARKER_ROLES, mapping=mapping,
                      source=content.source)


def _anatomical_plan(found: dict) -> tuple[str, str] | None:
    """(thorax definition, pelvis back point) the roles found allow, or None."""
    if "LASI" not in found or "RASI" not in found:
        return None
    back = ("LPSI+RPSI" if {"LPSI", "RPSI"} <= found.keys()
            else "SACR" if "SACR" in found else None)
    thorax = ("Plug-in Gait" if set(_PIG) <= found.keys()
              else "ISB" if set(_ISB) <= found.keys() else None)
    return None if back is None or thorax is None else (thorax, back)


def _missing_message(content: C3DContent, found: dict) -> str:
    """Which roles are missing for the thorax and the pelvis, and the labels present."""
    thorax_pig = [r for r in _PIG if r not in found]
    thorax_isb = [_ISB_NAMES.get(r, r) for r in _ISB if r not in found]
    back = "LPSI+RPSI" if ("LPSI" in found or "RPSI" in found) else "SACR (or LPSI+RPSI)"
    pelvis = [r for r in ("LASI", "RASI") if r not in found]
    if not ({"LPSI", "RPSI"} <= found.keys() or "SACR" in found):
        pelvis.append("RPSI" if "LPSI" in found else "LPSI" if "RPSI" in found else back)
    parts = []
    if thorax_pig and thorax_isb:
        parts.append(f"thorax: missing {', '.join(thorax_pig)} (Plug-in Gait: C7 T10 CLAV STRN)"
                     f" or {', '.join(thorax_isb)} (ISB: C7 T8 IJ PX)")
    if pelvis:
        parts.append(f"pelvis: missing {', '.join(pelvis)} (LASI RASI and LPSI+RPSI or SACR)")
    labels = [lab for lab in content.point_labels if lab]
    shown = ", ".join(labels[:30]) + (f", ... ({len(labels)} in all)" if len(labels) > 30 else "")
    segs = ", ".join(lab for lab in content.rotation_labels if lab) or "none"
    return ("found no trunk and pelvis: no ROTATION segments T10/S1, torso/pelvis or "
            f"thorax/pelvis, no sensor markers T10_O/_X/_Y and S1_O/_X/_Y, and markers "
            f"{'; '.join(parts)}. Markers present: {shown or 'none'}; ROTATION: {segs}. "
            "Name the labels in a marker map (--markers, ROLE: label lines)")


def _sensor_marker_index(content: C3DContent) -> dict | None:
    labels = content.point_labels
    out = {}
    for name in ("T10", "S1"):
        for suffix in MARKER_SUFFIXES:
            hits = [i for i, lab in enumerate(labels) if lab == name + suffix]
            if len(hits) > 1:
                raise InputError(f"POINT label {name + suffix!r} appears {len(hits)} times; "
                                 "it is ambiguous", source=content.source)
            if not hits:
                return None
            out[name + suffix] = hits[0]
    return out


def _rate(content: C3DContent, fs: float | None, *, rotation: bool) -> float:
    rate = content.rotation_rate if rotation else content.rate
    what = "the rotation rate (POINT:RATE × ROTATION:RATIO)" if rotation else "POINT:RATE"
    if rate is None:
        if fs is None:
            raise InputError(f"gives no sampling rate ({what} is missing or 0); give it "
                             "(trunkdyn trial/angles --fs HZ)", source=content.source)
        return float(fs)
    if fs is not None and abs(rate - float(fs)) > RATE_TOL * float(fs):
        raise InputError(f"sampling rate is {rate:g} Hz ({what}), expected {float(fs):g} Hz",
                         source=content.source)
    return float(rate)


def _rigid(channels: dict, clusters: dict, content: C3DContent, tolerance_mm: float):
    """The channels with each cluster's non-rigid frames made gaps, and their report."""
    unit = UNIT_MM.get(str(content.point_units).strip().lower())
    if unit is None:
        raise InputError(f"POINT:UNITS is {content.point_units!r}; expected mm, cm or m",
                         source=content.source)
    return drop_outliers(channels, clusters, tolerance_mm, unit,
                         lambda k: content.first_frame + int(k) + 1)


def _fill_rigid(channels, names, content, rate, max_gap_s, clusters, tolerance_mm):
    """:func:`_fill` of marker channels after :func:`_rigid`; a gap too long to fill that
    holds non-rigid frames says so."""
    channels, rigid = _rigid(channels, clusters, content, tolerance_mm)
    try:
        return (*_fill(channels, names, content, rate, max_gap_s, rotation=False), rigid)
    except InputError as exc:
        if not rigid:
            raise
        where = "; ".join(f"{c} frames {a}-{b}" for c, a, b in rigid)
        raise InputError(f"{exc.problem}; the markers of a segment were not rigid in {where} "
                         f"(a distance more than preprocess.rigid_tolerance_mm = "
                         f"{tolerance_mm:g} mm from its median), which made them gaps",
                         source=content.source) from None


def _fill(channels: dict, names: dict, content: C3DContent, rate: float, max_gap_s: float,
          *, rotation: bool):
    """Trim the ends and fill the gaps of every channel (:mod:`trunkdyn.segments.gaps`).

    Returns the filled channels, the first kept sample, the frames trimmed at the start
    and end, the gaps ``[[name, first frame, last frame], ...]`` and the frame numbering."""
    n_all = next(iter(channels.values())).shape[0]
    if n_all == 0:
        raise InputError("holds no frames", source=content.source)
    ok = np.stack([np.isfinite(v.reshape(n_all, -1)).all(axis=1) for v in channels.values()],
                  axis=1)
    k0, k1 = common_span(ok, names=[names[c] for c in channels], source=content.source)
    first = content.rotation_first_frame if rotation else content.first_frame

    def number(k):
        return first + k0 + int(k) + 1

    out, gaps = {}, []
    fill = fill_rotation_gaps if rotation else fill_gaps
    for key, values in channels.items():
        out[key], runs = fill(values[k0:k1 + 1], rate, max_gap_s, name=names[key],
                              source=content.source, frame_number=number)
        gaps += [[names[key], number(a), number(b)] for a, b in runs]
    return out, k0, (k0, n_all - 1 - k1), gaps, number


def _dataset(content, thorax, pelvis, rate, k0, trimmed, gaps, number, attrs):
    first = content.rotation_first_frame if attrs["c3d_content"] == "ROTATION section" \
        else content.first_frame
    time = (first + k0 + np.arange(thorax.shape[0])) / rate
    attrs = {"format": "C3D", **attrs, "synthetic": int(content.synthetic),
             "frames_trimmed_start": int(trimmed[0]), "frames_trimmed_end": int(trimmed[1]),
             "gaps_filled": len(gaps), "gap_frames": json.dumps(gaps),
             "frame_count_basis": content.frames.basis if content.frames else "ezc3d"}
    return sensor_dataset(time, thorax, pelvis, fs=rate, source=content.source,
                          frame_label=lambda k: f"frame {number(k)}", attrs=attrs)


def _from_rotations(content, source, fs, max_gap_s):
    (it, ip), (lt, lp), (ct, cp) = source
    rate = _rate(content, fs, rotation=True)
    channels = {"thorax": content.rotations[:, it], "pelvis": content.rotations[:, ip]}
    names = {"thorax": f"ROTATION segment {lt}", "pelvis": f"ROTATION segment {lp}"}
    mats, k0, trimmed, gaps, number = _fill(channels, names, content, rate, max_gap_s,
                                            rotation=True)
    attrs = {"c3d_content": "ROTATION section",
             "axis_convention": ct if ct == cp else f"{ct} (thorax), {cp} (pelvis)",
             "thorax_definition": f"ROTATION segment {lt}",
             "pelvis_definition": f"ROTATION segment {lp}",
             "labels_used": json.dumps({"THORAX": lt, "PELVIS": lp})}
    return _dataset(content, fr.to_trunk_axes(mats["thorax"], ct),
                    fr.to_trunk_axes(mats["pelvis"], cp), rate, k0, trimmed, gaps, number, attrs)


def _from_sensor_markers(content, index, fs, max_gap_s, tolerance_mm):
    rate = _rate(content, fs, rotation=False)
    channels = {m: content.points[:, i] for m, i in index.items()}
    names = {m: f"marker {m}" for m in index}
    clusters = {s: [s + x for x in MARKER_SUFFIXES] for s in ("T10", "S1")}
    xyz, k0, trimmed, gaps, number, rigid = _fill_rigid(channels, names, content, rate,
                                                        max_gap_s, clusters, tolerance_mm)
    mats = [fr.sensor_frame(*(xyz[s + x] for x in MARKER_SUFFIXES), name=s,
                            source=content.source, frame_number=number) for s in ("T10", "S1")]
    attrs = {"c3d_content": "markers", "axis_convention": "sensor",
             "thorax_definition": "sensor T10 (markers T10_O, T10_X, T10_Y)",
             "pelvis_definition": "sensor S1 (markers S1_O, S1_X, S1_Y)",
             "labels_used": json.dumps({m: m for m in index}),
             "rigid_tolerance_mm": float(tolerance_mm), "rigid_outlier_frames": json.dumps(rigid)}
    return _dataset(content, mats[0], mats[1], rate, k0, trimmed, gaps, number, attrs)


def _from_markers(content, found, plan, fs, max_gap_s, tolerance_mm):
    thorax_kind, back = plan
    roles = (_PIG if thorax_kind == "Plug-in Gait" else _ISB) + ("LASI", "RASI") + (
        ("LPSI", "RPSI") if back == "LPSI+RPSI" else ("SACR",))
    labels = {r: content.point_labels[found[r]] for r in roles}
    rate = _rate(content, fs, rotation=False)
    channels = {r: content.points[:, found[r]] for r in roles}
    names = {r: f"marker {r} ({labels[r]})" if labels[r] != r else f"marker {r}" for r in roles}
    clusters = {"thorax": list(roles[:4]), "pelvis": list(roles[4:])}
    xyz, k0, trimmed, gaps, number, rigid = _fill_rigid(channels, names, content, rate,
                                                        max_gap_s, clusters, tolerance_mm)
    kw = {"source": content.source, "frame_number": number}
    if thorax_kind == "Plug-in Gait":
        thorax = fr.thorax_pig(xyz["C7"], xyz["T10"], xyz["CLAV"], xyz["STRN"], **kw)
    else:
        thorax = fr.thorax_isb(xyz["C7"], xyz["T8"], xyz["CLAV"], xyz["STRN"], **kw)
    rear = (0.5 * (xyz["LPSI"] + xyz["RPSI"]) if back == "LPSI+RPSI" else xyz["SACR"])
    pelvis = fr.pelvis_frame(xyz["LASI"], xyz["RASI"], rear, **kw)
    attrs = {"c3d_content": "anatomical markers", "axis_convention": "markers",
             "thorax_definition": f"{thorax_kind} ({', '.join(labels[r] for r in roles[:4])})",
             "pelvis_definition": f"ASIS {labels['LASI']}, {labels['RASI']} and "
                                  + (f"mid-PSIS {labels['LPSI']}, {labels['RPSI']}"
                                     if back == "LPSI+RPSI" else labels["SACR"]),
             "labels_used": json.dumps(labels),
             "rigid_tolerance_mm": float(tolerance_mm), "rigid_outlier_frames": json.dumps(rigid)}
    return _dataset(content, thorax, pelvis, rate, k0, trimmed, gaps, number, attrs)


def c3d_recording(content: C3DContent, *, markers: dict | None = None, fs: float | None = None,
                  max_gap_s: float = DEFAULTS.preprocess.max_gap_s,
                  rigid_tolerance_mm: float = DEFAULTS.preprocess.rigid_tolerance_mm):
    """The thorax and pelvis of a C3D file as a two-segment recording (module docstring).

    Parameters
    ----------
    content : trunkdyn.io.c3d.C3DContent
        From :func:`trunkdyn.io.c3d.read_c3d`.
    markers : dict, optional
        An explicit ``{ROLE: label}`` map (:data:`trunkdyn.segments.labels.MAP_ROLES`).
    fs : float, optional
        Expected sampling rate, Hz; needed when the file gives none.
    max_gap_s : float
        Longest gap filled, s.
    rigid_tolerance_mm : float
        Largest change of a distance within a segment's markers from its median, mm;
        frames beyond it are gaps (:mod:`trunkdyn.segments.rigidity`).

    Returns
    -------
    xarray.Dataset
        As :func:`trunkdyn.io.validate.sensor_dataset`, sensor ``T10`` the thorax and
        ``S1`` the pelvis, with the attributes of the module docstring.
    """
    mapping = dict(markers or {})
    rot = _rotation_source(content, mapping)
    if rot is not None:
        return _from_rotations(content, rot, fs, max_gap_s)
    if not any(r in mapping for r in MARKER_ROLES):
        index = _sensor_marker_index(content)
        if index is not None:
            return _from_sensor_markers(content, index, fs, max_gap_s, rigid_tolerance_mm)
    found = _marker_roles(content, mapping)
    plan = _anatomical_plan(found)
    if plan is None:
        raise InputError(_missing_message(content, found), source=content.source)
    return _from_markers(content, found, plan, fs, max_gap_s, rigid_tolerance_mm)
