"""From a measured movement to the trunk model's drive: pelvis, trunk, lumbar spine, hands.

The dissertation drives its model with two sagittal angles on a pelvis fixed in space
(Chapter 5, "Kinematics"). A movement of daily life or work — a lift — moves the pelvis
too, and may hold something in the hands. :func:`recording_drive` makes the model's drive
from a C3D file with anatomical markers, :func:`mot_drive` from OpenSim's inverse-kinematics
coordinates (a ``.mot`` file); both return the Dataset of :func:`trunkdyn.io.drive.drive_dataset`.

From a C3D recording
--------------------
The thorax and the pelvis are read as :func:`trunkdyn.segments.c3d_recording` reads them for
``trunkdyn angles`` (Plug-in Gait or ISB thorax, ASIS with the PSIS or SACR; ends trimmed,
gaps up to ``max_gap_s`` filled, frames in which a segment's markers are not rigid made
gaps), and the markers that locate the pelvis and the hands get the same treatment over the
same frames. Then, in the lab (z up, as Vicon's; checked):

- **Sagittal plane**: the vertical plane through the pelvis's mean forward direction (its
  anterior axis projected on the floor, averaged over the reference posture).
- **Pelvis angle**: the inclination of the pelvis's long axis from the vertical in that
  plane, forwards positive, minus its value in the reference posture.
- **Pelvis position**: the lumbar joint centre (L5/S1) of Dumas & Wojtusch (2018, from the
  ASIS and the PSIS in the ISB pelvis frame, :func:`trunkdyn.topdown.lumbar_joint_centre`),
  forwards in the sagittal plane from its first sample and upwards (its height in the lab).
- **Trunk and lumbar angles**: the flexion of the thorax relative to the pelvis
  (:func:`trunkdyn.kinematics.trunk_angles`, as ``trunkdyn angles``) minus its value in the
  reference posture. Apportioning (:data:`LUMBAR_RULE`): skin markers of Plug-in Gait or the
  ISB give the thorax against the pelvis and no lumbar level between them, so the lumbar
  angle is that whole flexion (L1 turns by it, the T12/L1 disc by none), and the model's
  eq. 5.1 shares of McGill & Norman (1986) distribute it over L1–L5 as they do the
  dissertation's sensor angle (Appendix B: L1 carries the cumulative share 1.0).
- **Hands**: the midpoint of the finger markers (LFIN, RFIN) or, without them, of the four
  wrist markers (LWRA, LWRB, RWRA, RWRB), in the pelvis position's coordinates; absent when
  the file has neither.
- **Head and arms**: where the file has the markers of the top-down estimate
  (:data:`trunkdyn.topdown.MARKERS`: C7, CLAV, the shoulders, elbows, wrists and fingers;
  the head markers give the head's axis where present), the centres of mass of the head,
  upper arms, forearms and hands (:func:`trunkdyn.topdown.segment_centres`, Dumas &
  Wojtusch 2018; the two sides' midpoint), in the same coordinates, so that the model can
  move them as bodies of prescribed motion (:func:`trunkdyn.model.motion.resample_drive`);
  absent otherwise (the model then joins them to the thorax in a documented posture,
  ``model.head_arms``).
- **Reference posture**: the mean of a standing trial of the same subject (``standing``),
  else the recording's first frame (said in the attributes).

Every series is smoothed by a zero-lag Butterworth low-pass (``cutoff_hz``, default 6 Hz:
Winter 2009, *Biomechanics and Motor Control of Human Movement*, §3.4) before the model
differentiates it twice.

From OpenSim's coordinates
--------------------------
OpenSim's gait models turn the pelvis about the ground's z axis (to the right; the
``ground_pelvis`` joint's ``pelvis_tilt``) and the torso about the pelvis's (``back``:
``lumbar_extension``), so a forward tilt and a flexion are the coordinates' negatives.
Lumbar models with a coordinate per level (``L5_S1_FE``, ``L4_L5_Flex_Ext``, …, as
MyoTorso's and Christophy et al.'s) give the lumbar angle as the negative sum of the L1–S1
levels and the trunk angle with the T12/L1 level added. The lumbar joint centre is the
pelvis origin (``pelvis_tx``, ``pelvis_ty``) plus the ``back`` joint's offset in the pelvis
frame, turned by the tilt (:data:`GAIT_BACK_OFFSET_M`; ``l5s1_offset_m`` for another model).
The reference posture is the model's default pose (all coordinates zero). ``inDegrees`` is
honoured.
"""

from __future__ import annotations

import json
import re

import numpy as np

from .config import DEFAULTS
from .errors import InputError
from .io.drive import SEGMENTS, drive_dataset
from .kinematics import lowpass, trunk_angles
from .segments.gaps import fill_gaps
from .segments.labels import label_key
from .segments.recording import c3d_recording
from .segments.rigidity import UNIT_MM, drop_outliers
from .topdown import HEAD_MARKERS, MARKERS as SEGMENT_MARKERS, lumbar_joint_centre, \
    segment_centres

__all__ = ["LUMBAR_RULE", "GAIT_BACK_OFFSET_M", "CUTOFF_HZ", "recording_drive", "mot_drive",
           "drive_of"]

#: How the lumbar angle is taken from skin markers (module docstring).
LUMBAR_RULE = ("lumbar angle = thorax flexion relative to the pelvis (no marker between "
               "them; T12/L1 takes none), distributed over L1-L5 by eq. 5.1's shares of "
               "McGill & Norman (1986)")
#: The ``back`` joint of OpenSim's gait10dof18musc model (opensim-core, Bindings/Python/
#: tutorials/resources/Tutorial 6/gait10dof18musc_simbody.osim: PinJoint ``back``,
#: ``location_in_parent`` -0.103175206 0.08350327 0), m, in the pelvis frame (x forwards,
#: y up).
GAIT_BACK_OFFSET_M: tuple[float, float] = (-0.103175206, 0.08350327)
#: Default low-pass cut-off of the drive's series, Hz (Winter 2009, §3.4).
CUTOFF_HZ = 6.0
#: Finger markers, else wrist markers, for the hands (Plug-in Gait names).
_FINGERS = ("LFIN", "RFIN")
_WRISTS = ("LWRA", "LWRB", "RWRA", "RWRB")
_UP = np.array([0.0, 0.0, 1.0])


def _smooth(x, fs, cutoff_hz):
    if cutoff_hz is None:
        return np.asarray(x, float)
    return lowpass(np.asarray(x, float), fs, cutoff_hz=cutoff_hz)


def _check_cutoff(cutoff_hz, fs, source):
    if cutoff_hz is None:
        return
    if not 0 < cutoff_hz < fs / 2:
        raise InputError(f"the low-pass cut-off must lie between 0 and half the sampling "
                         f"rate ({fs / 2:g} Hz), got {cutoff_hz:g} Hz", source=source)


def _forward(pelvis, source) -> np.ndarray:
    """The lab's forward direction (unit, horizontal) from the pelvis's anterior axes."""
    up_cos = pelvis[:, :, 0] @ _UP
    if not np.mean(up_cos) > 0.5:
        raise InputError(f"the pelvis's long axis is {np.degrees(np.arccos(np.clip(np.mean(up_cos), -1, 1))):.0f}° "
                         "from the lab's +z axis in the reference posture; a drive needs a "
                         "lab with z up (as Vicon's)", source=source)
    ant = pelvis[:, :, 1]
    horizontal = ant - np.outer(ant @ _UP, _UP)
    mean = horizontal.mean(axis=0)
    if not np.linalg.norm(mean) > 0.5:
        raise InputError("the pelvis does not face one direction in the reference posture "
                         "(its mean forward axis is short: turning?); a sagittal drive needs "
                         "a movement in one plane", source=source)
    return mean / np.linalg.norm(mean)


def _inclination(rot, forward) -> np.ndarray:
    """Sagittal inclination (rad) of a segment's long axis from the vertical, forwards
    positive."""
    u = rot[:, :, 0]
    return np.arctan2(u @ forward, u @ _UP)


def _reference(rec, forward):
    """(pelvis inclination, thorax-pelvis flexion) of a recording's mean posture, rad."""
    pelvis = rec["rotation"].sel(sensor="S1").values
    return (float(np.mean(_inclination(pelvis, forward))),
            float(np.mean(trunk_angles(rec)[:, 0])))


def _positions(content, rec, roles: dict, tolerance_mm, max_gap_s, cluster=None):
    """Marker positions (m) of ``roles`` (role → label) over the recording's frames, with
    the recording's rigidity check (``cluster``: the roles that form one segment) and gap
    filling."""
    unit = UNIT_MM[str(content.point_units).strip().lower()] * 1e-3
    idx = {r: content.point_labels.index(lab) for r, lab in roles.items()}
    channels = {r: content.points[:, i] for r, i in idx.items()}

    def number(k):
        return content.first_frame + int(k) + 1

    if cluster:
        channels, _ = drop_outliers(channels, {"pelvis": list(cluster)}, tolerance_mm,
                                    unit * 1e3, number)
    k0 = int(rec.attrs["frames_trimmed_start"])
    n = rec.sizes["time"]
    fs = float(rec.attrs["sampling_rate_hz"])
    out = {}
    for r, v in channels.items():
        name = f"marker {r} ({roles[r]})" if roles[r] != r else f"marker {r}"
        filled, _ = fill_gaps(v[k0:k0 + n], fs, max_gap_s, name=name, source=content.source,
                              frame_number=lambda k: number(k0 + k))
        out[r] = filled * unit
    return out


def _hand_roles(content) -> tuple[dict, str] | tuple[None, str]:
    keys = {}
    for lab in content.point_labels:
        keys.setdefault(label_key(lab), lab)
    for group, what in ((_FINGERS, "midpoint of LFIN and RFIN"),
                        (_WRISTS, "midpoint of the wrist markers LWRA, LWRB, RWRA, RWRB")):
        if all(label_key(m) in keys for m in group):
            return {m: keys[label_key(m)] for m in group}, what
    return None, "absent (no finger or wrist markers)"


def _segment_roles(content) -> dict | None:
    """The markers of the head and arms' centres (:func:`trunkdyn.topdown.segment_centres`)
    as role → label, or None when the file lacks one of them."""
    keys = {}
    for lab in content.point_labels:
        keys.setdefault(label_key(lab), lab)
    need = [m for m in SEGMENT_MARKERS if m not in ("LASI", "RASI", "LPSI", "RPSI")]
    if not all(label_key(m) in keys for m in need):
        return None
    if all(label_key(m) in keys for m in HEAD_MARKERS):
        need += list(HEAD_MARKERS)
    return {m: keys[label_key(m)] for m in need}



def _head_arms(content, rec, ljc, sagittal, rate, cutoff_hz, tolerance_mm, max_gap_s, sex):
    """The drive's centres of mass of head and arms (``com_<seg>_y_m``, ``_z_m``; the arms'
    the midpoint of both sides, whose out-of-plane and asymmetric motion the sagittal model
    leaves out) and what was done, or none and why: they are optional, so a file without
    their markers, or with a gap in one longer than ``max_gap_s``, still gives a drive."""
    roles = _segment_roles(content)
    if roles is None:
        return {}, "absent (not every marker of trunkdyn.topdown.MARKERS)"
    head = "the head's axis from LFHD, RFHD, LBHD, RBHD" if "LFHD" in roles else \
        "the head on the torso's axis"
    try:
        marks = _positions(content, rec, roles, tolerance_mm, max_gap_s)
    except InputError as err:
        if "LFHD" not in roles:
            return {}, f"absent ({err.problem})"
        roles = {r: lab for r, lab in roles.items() if r not in HEAD_MARKERS}
        head = f"the head on the torso's axis ({err.problem})"
        try:
            marks = _positions(content, rec, roles, tolerance_mm, max_gap_s)
        except InputError as err2:
            return {}, f"absent ({err2.problem})"
    com = segment_centres(marks, ljc, sex)
    centres = {}
    for seg, (ycol, zcol) in SEGMENTS.items():
        point = com[seg] if seg in com else 0.5 * (com[f"{seg}_L"] + com[f"{seg}_R"])
        centres[f"{ycol}_m"], centres[f"{zcol}_m"] = (_smooth(v, rate, cutoff_hz)
                                                      for v in sagittal(point))
    return centres, f"centres of mass from the markers (Dumas & Wojtusch 2018, {head})"


def recording_drive(content, *, standing=None, markers: dict | None = None,
                    fs: float | None = None,
                    max_gap_s: float = DEFAULTS.preprocess.max_gap_s,
                    rigid_tolerance_mm: float = DEFAULTS.preprocess.rigid_tolerance_mm,
                    cutoff_hz: float | None = CUTOFF_HZ, sex: str = "male"):
    """The drive of a C3D recording with anatomical markers (module docstring).

    Parameters
    ----------
    content : trunkdyn.io.c3d.C3DContent
        The movement (:func:`trunkdyn.io.read_c3d`).
    standing : trunkdyn.io.c3d.C3DContent, optional
        A standing trial of the same subject: the reference posture and the sagittal plane.
    markers : dict, optional
        An explicit ``{ROLE: label}`` map (:data:`trunkdyn.segments.labels.MAP_ROLES`).
    fs : float, optional
        Expected sampling rate, Hz.
    max_gap_s, rigid_tolerance_mm : float
        As :func:`trunkdyn.segments.c3d_recording`.
    cutoff_hz : float or None
        Low-pass cut-off of every series, Hz; None leaves them unfiltered.
    sex : {"male", "female"}
        Column of the lumbar joint centre's regression (Dumas & Wojtusch 2018).

    Returns
    -------
    xarray.Dataset
        :func:`trunkdyn.io.drive.drive_dataset`, attributes saying what was read.
    """
    rec = c3d_recording(content, markers=markers, fs=fs, max_gap_s=max_gap_s,
                        rigid_tolerance_mm=rigid_tolerance_mm)
    if rec.attrs["c3d_content"] != "anatomical markers":
        raise InputError(f"a drive needs the pelvis's position: anatomical pelvis markers "
                         f"(LASI, RASI and LPSI+RPSI or SACR); this file gives the thorax and "
                         f"pelvis as {rec.attrs['c3d_content']} only", source=content.source)
    rate = float(rec.attrs["sampling_rate_hz"])
    _check_cutoff(cutoff_hz, rate, content.source)
    labels = json.loads(rec.attrs["labels_used"])
    back = ["LPSI", "RPSI"] if "LPSI" in labels else ["SACR"]
    pel = _positions(content, rec, {r: labels[r] for r in ["LASI", "RASI", *back]},
                     rigid_tolerance_mm, max_gap_s, cluster=["LASI", "RASI", *back])
    rear = 0.5 * (pel["LPSI"] + pel["RPSI"]) if back != ["SACR"] else pel["SACR"]
    ljc, _ = lumbar_joint_centre(pel["LASI"], pel["RASI"], rear, sex=sex)

    if standing is not None:
        ref_rec = c3d_recording(standing, markers=markers, max_gap_s=max_gap_s,
                                rigid_tolerance_mm=rigid_tolerance_mm)
        forward = _forward(ref_rec["rotation"].sel(sensor="S1").values, standing.source)
        ref_pelvis, ref_flexion = _reference(ref_rec, forward)
        reference = f"standing trial {standing.source} (mean of {ref_rec.sizes['time']} frames)"
    else:
        forward = _forward(rec["rotation"].sel(sensor="S1").values, content.source)
        ref_pelvis, ref_flexion = _reference(rec.isel(time=[0]), forward)
        reference = "the recording's first frame (no standing trial given)"

    pelvis_angle = _inclination(rec["rotation"].sel(sensor="S1").values, forward) - ref_pelvis
    flexion = trunk_angles(rec)[:, 0] - ref_flexion
    origin = ljc[0]

    def sagittal(points):
        return (points - origin) @ forward, points @ _UP

    y, z = sagittal(ljc)
    hands, hand_what = _hand_roles(content)
    hy = hz = None
    if hands is not None:
        h = _positions(content, rec, hands, rigid_tolerance_mm, max_gap_s)
        mid = np.mean([h[m] for m in hands], axis=0)
        hy, hz = (_smooth(v, rate, cutoff_hz) for v in sagittal(mid))
    centres, head_arms_what = _head_arms(content, rec, ljc, sagittal, rate, cutoff_hz,
                                         rigid_tolerance_mm, max_gap_s, sex)
    keep = ("format", "c3d_content", "thorax_definition", "pelvis_definition", "labels_used",
            "frames_trimmed_start", "frames_trimmed_end", "gaps_filled", "gap_frames",
            "rigid_tolerance_mm", "rigid_outlier_frames", "sampling_rate_hz")
    attrs = {k: rec.attrs[k] for k in keep if k in rec.attrs}
    attrs |= {"reference_posture": reference, "lumbar_rule": LUMBAR_RULE,
              "sagittal_forward": json.dumps([round(float(c), 6) for c in forward]),
              "lumbar_joint_centre": f"Dumas & Wojtusch (2018), {sex}, from the ASIS and "
                                     + ("the PSIS" if back != ["SACR"] else "SACR"),
              "hands": hand_what, "head_arms": head_arms_what,
              "cutoff_hz": "none" if cutoff_hz is None else float(cutoff_hz)}
    flexion = _smooth(flexion, rate, cutoff_hz)        # trunk and lumbar angle (LUMBAR_RULE)
    return drive_dataset(rec["time"].values, pelvis_rad=_smooth(pelvis_angle, rate, cutoff_hz),
                         pelvis_y_m=_smooth(y, rate, cutoff_hz),
                         pelvis_z_m=_smooth(z, rate, cutoff_hz), trunk_rad=flexion,
                         lumbar_rad=flexion, hand_y_m=hy, hand_z_m=hz, **centres,
                         source=str(content.source), synthetic=int(content.synthetic), **attrs)


_LEVEL = re.compile(r"^(t12_l1|l1_t12|l[1-4]_l[2-5]|l5_s1)_(fe|flex_ext|flexion_extension)$")
_LUMPED = ("lumbar_extension", "flex_extension")


def _column(columns: dict, name: str, source):
    for k, v in columns.items():
        if k.lower() == name:
            v = np.asarray(v, float)
            if not np.isfinite(v).all():
                bad = np.flatnonzero(~np.isfinite(v))
                raise InputError(f"column {k!r} is not finite in rows {bad[0] + 1}-{bad[-1] + 1}",
                                 source=source)
            return v
    raise InputError(f"has no column {name!r} (OpenSim's pelvis coordinates pelvis_tilt, "
                     f"pelvis_tx, pelvis_ty are needed); columns: "
                     f"{', '.join(list(columns)[:20])}", source=source)


def mot_drive(storage, *, source: str = "", l5s1_offset_m=GAIT_BACK_OFFSET_M,
              cutoff_hz: float | None = CUTOFF_HZ):
    """The drive of OpenSim coordinates (a :class:`trunkdyn.io.opensim.Storage` of a
    ``.mot`` file; module docstring).

    Parameters
    ----------
    storage : trunkdyn.io.opensim.Storage
        Columns ``pelvis_tilt``, ``pelvis_tx``, ``pelvis_ty`` and ``lumbar_extension`` (or
        ``flex_extension``, or one flexion–extension coordinate per lumbar level).
    source : str
        The file's name, for messages and the attributes.
    l5s1_offset_m : (float, float)
        The lumbar joint's position in the pelvis frame, m (forwards, up).
    cutoff_hz : float or None
        Low-pass cut-off, Hz; None leaves the coordinates as they are.
    """
    from .io.angles import TIME_TOLERANCE

    src = source or storage.name
    t = np.asarray(storage.time, float)
    if t.size < 3 or not np.all(np.diff(t) > 0):
        raise InputError("time must increase, with at least 3 rows", source=src)
    dt = np.diff(t)
    if np.max(np.abs(dt - np.median(dt))) > TIME_TOLERANCE * np.median(dt):
        raise InputError("is not uniformly sampled (the drive is filtered and differentiated "
                         "on a uniform grid); resample it first", source=src)
    fs = 1.0 / float(np.median(dt))
    _check_cutoff(cutoff_hz, fs, src)
    rot = np.pi / 180.0 if storage.in_degrees else 1.0
    cols = storage.columns
    tilt = _column(cols, "pelvis_tilt", src) * rot
    tx, ty = _column(cols, "pelvis_tx", src), _column(cols, "pelvis_ty", src)
    lower = {k.lower(): k for k in cols}
    levels = {k: lower[k] for k in lower if _LEVEL.match(k)}
    lumped = [lower[k] for k in _LUMPED if k in lower]
    if levels:
        t12 = [v for k, v in levels.items() if k.startswith(("t12", "l1_t12"))]
        lumbar_cols = [v for k, v in levels.items() if not k.startswith(("t12", "l1_t12"))]
        if not lumbar_cols:
            raise InputError("has a T12/L1 coordinate but none of the lumbar levels L1_L2 ... "
                             "L5_S1", source=src)
        lumbar = -sum(_column(cols, c.lower(), src) for c in lumbar_cols) * rot
        trunk = lumbar - sum((_column(cols, c.lower(), src) for c in t12), 0.0) * rot
        rule = (f"lumbar angle = -(sum of {', '.join(lumbar_cols)}); trunk angle adds "
                + (", ".join(f"-{c}" for c in t12) if t12 else "nothing (no T12/L1 level)"))
    elif lumped:
        lumbar = -_column(cols, lumped[0].lower(), src) * rot
        trunk = lumbar
        rule = f"lumbar angle = trunk angle = -{lumped[0]}, distributed over L1-L5 by eq. 5.1"
    else:
        raise InputError("has no lumbar coordinate: lumbar_extension, flex_extension or one "
                         "per level (L5_S1_FE ... L1_L2_FE, or *_Flex_Ext)", source=src)
    dx, dy = l5s1_offset_m
    y = tx + dx * np.cos(tilt) - dy * np.sin(tilt)
    z = ty + dx * np.sin(tilt) + dy * np.cos(tilt)
    lumbar_s = _smooth(lumbar, fs, cutoff_hz)
    trunk_s = lumbar_s if trunk is lumbar else _smooth(trunk, fs, cutoff_hz)
    attrs = {"format": "OpenSim", "sampling_rate_hz": fs,
             "reference_posture": "the OpenSim model's default pose (coordinates zero)",
             "lumbar_rule": rule,
             "lumbar_joint_centre": f"pelvis origin + ({dx:g}, {dy:g}) m in the pelvis frame",
             "hands": "absent (OpenSim coordinates)",
             "cutoff_hz": "none" if cutoff_hz is None else float(cutoff_hz)}
    return drive_dataset(t, pelvis_rad=_smooth(-tilt, fs, cutoff_hz),
                         pelvis_y_m=_smooth(y - y[0], fs, cutoff_hz),
                         pelvis_z_m=_smooth(z, fs, cutoff_hz),
                         trunk_rad=trunk_s, lumbar_rad=lumbar_s, source=str(src), **attrs)


def drive_of(path, *, standing=None, markers=None, fs: float | None = None,
             max_gap_s: float = DEFAULTS.preprocess.max_gap_s,
             rigid_tolerance_mm: float = DEFAULTS.preprocess.rigid_tolerance_mm,
             cutoff_hz: float | None = CUTOFF_HZ, sex: str = "male", l5s1_offset_m=None):
    """The drive of a file: a ``.c3d`` recording (:func:`recording_drive`; ``standing`` a
    standing trial's path, ``markers`` a marker map's path or mapping) or OpenSim
    coordinates, ``.mot``/``.sto`` (:func:`mot_drive`). Options that do not apply to the
    file's kind are an :class:`InputError`."""
    import os

    suffix = os.path.splitext(str(path))[1].lower()
    if suffix == ".c3d":
        from .io import read_c3d
        from .segments import read_marker_map

        if l5s1_offset_m is not None:
            raise InputError("--l5s1-offset-m applies to OpenSim coordinates only (a C3D "
                             "file's lumbar joint centre comes from its pelvis markers)")
        if sex not in ("male", "female"):
            raise InputError(f"sex must be male or female, got {sex!r}")
        mapping = (read_marker_map(markers) if isinstance(markers, (str, os.PathLike))
                   else markers)
        return recording_drive(read_c3d(path),
                               standing=None if standing is None else read_c3d(standing),
                               markers=mapping, fs=fs, max_gap_s=max_gap_s,
                               rigid_tolerance_mm=rigid_tolerance_mm, cutoff_hz=cutoff_hz,
                               sex=sex)
    if suffix in (".mot", ".sto"):
        from .io.opensim import read_storage

        for given, what in ((standing, "--standing"), (markers, "--markers"), (fs, "--fs")):
            if given is not None:
                raise InputError(f"{what} applies to C3D recordings, not to OpenSim "
                                 "coordinates", source=str(path))
        offset = GAIT_BACK_OFFSET_M if l5s1_offset_m is None else tuple(l5s1_offset_m)
        return mot_drive(read_storage(path), source=str(path), l5s1_offset_m=offset,
                         cutoff_hz=cutoff_hz)
    raise InputError(f"a drive is made from a .c3d recording or OpenSim coordinates "
                     f"(.mot, .sto); got a {suffix or 'file without a suffix'}",
                     source=str(path))
