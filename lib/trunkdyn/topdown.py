"""Top-down inverse dynamics of the body above L5/S1 from Plug-in Gait markers.

An estimate of the net moment at L5/S1 that is independent of the trunk model's equations
of motion: the segments above the joint — the torso from the cervical to the lumbar joint
centre, the head, both upper arms, forearms and hands — and a load held in the hands are
located from the markers, and the joint's moment is what their weights and accelerations
require (Newton–Euler for the free body above the joint):

    M = Σ_i (r_i − r_L5S1) × m_i (a_i − g),

projected on the pelvis's medio-lateral axis, extension positive.

Segment parameters (masses as fractions of body mass, centres of mass as fractions of a
segment's length in its frame, joint centres from markers) are those of Dumas & Wojtusch
(2018, Handbook of Human Motion, Tables 1–7, after Dumas, Chèze & Verriest 2007a, J Biomech
40:543, Table 2, for the torso); the lumbar joint centre from the ISB pelvis frame (Wu et
al. 2002) scaled by pelvis width. The load is a point mass at the midpoint of the finger
markers, held for the whole recording (there is no grasp or release: for a lift from the
floor, the moments before the pick-up include a load not yet held). ASSUMPTION: the elbow
joint centre is the lateral elbow marker (Plug-in Gait has no medial one), the hand's
distal end the finger marker, the head's axis from the cervical joint centre to the centroid
of the four head markers (LFHD, RFHD, LBHD, RBHD, where all four are in every frame; the
torso's axis otherwise); the
segments' rotational inertia is left out (for the torso at most about 6 N·m at 10 rad/s², with a radius of gyration of
30 % of its length).

Marker positions are smoothed (zero-lag Butterworth, ``cutoff_hz``, default 6 Hz: Winter
2009, *Biomechanics and Motor Control of Human Movement*, 4th ed., §3.4, for gross
whole-body movement) before the accelerations are taken by central differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .kinematics import lowpass
from .segments.labels import label_key
from .segments.rigidity import UNIT_MM

__all__ = ["SEGMENTS", "JOINTS", "MARKERS", "HEAD_MARKERS", "TopDown", "top_down",
           "lumbar_joint_centre", "segment_centres"]

#: Dumas & Wojtusch (2018): mass fraction; centre of mass (forwards, upwards, rightwards)
#: as a fraction of the segment's length from its proximal joint centre; reference length,
#: m. Torso: Dumas et al. (2007a), cervical to lumbar joint centre.
SEGMENTS = {
    "male": {"torso": (0.333, (-0.036, -0.420, -0.002), 0.477),
             "head": (0.067, (0.020, 0.534, 0.001), 0.278),
             "upper_arm": (0.024, (0.018, -0.482, -0.031), None),
             "forearm": (0.017, (-0.013, -0.417, 0.011), None),
             "hand": (0.006, (0.082, -0.839, 0.075), None)},
    "female": {"torso": (0.304, (-0.016, -0.436, -0.006), 0.429),
               "head": (0.067, (0.008, 0.559, -0.001), 0.243),
               "upper_arm": (0.023, (-0.055, -0.500, -0.033), None),
               "forearm": (0.014, (0.021, -0.411, 0.019), None),
               "hand": (0.005, (0.077, -0.768, 0.048), None)},
}
#: Dumas & Wojtusch (2018): the lumbar joint centre from the mid-ASIS in the ISB pelvis
#: frame, as fractions of pelvis width (forwards, upwards, rightwards); the cervical and
#: shoulder joint centres from C7 and the acromion markers, as fractions of the thorax
#: width (C7 to the suprasternal notch) at an angle (rad) from C7 → notch towards up.
JOINTS = {
    "male": {"lumbar": (-0.335, -0.032, 0.0), "cervical": (0.55, np.deg2rad(8.0)),
             "shoulder": (0.33, np.deg2rad(-11.0))},
    "female": {"lumbar": (-0.34, 0.049, 0.0), "cervical": (0.53, np.deg2rad(14.0)),
               "shoulder": (0.36, np.deg2rad(-5.0))},
}
#: The markers needed (Plug-in Gait names); each side's arm needs its four.
MARKERS = ("C7", "CLAV", "LASI", "RASI", "LPSI", "RPSI", "LSHO", "RSHO", "LELB", "RELB",
           "LWRA", "LWRB", "RWRA", "RWRB", "LFIN", "RFIN")
#: The head markers (Plug-in Gait), which give the head's axis where a file has them.
HEAD_MARKERS = ("LFHD", "RFHD", "LBHD", "RBHD")
_G = np.array([0.0, 0.0, -9.80665])     # m/s², the lab's z up (C3D of Vicon)


@dataclass(frozen=True)
class TopDown:
    """What :func:`top_down` returns (arrays over the recording's frames)."""

    time_s: np.ndarray
    moment_N_m: np.ndarray            # net L5/S1 moment, extension positive, with the load
    moment_without_load_N_m: np.ndarray
    lumbar_joint_m: np.ndarray        # (n, 3) the L5/S1 joint centre, lab frame (filtered)
    segment_mass_kg: dict             # segment → mass (both sides together for the arms)
    load_kg: float
    centres_m: dict                   # segment (arms per side, e.g. "hand_L") → (n, 3)
    #                                   centre of mass, and "cervical" the joint centre

    @property
    def peak_N_m(self) -> float:
        return float(self.moment_N_m.max())


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _median_distance(a, b) -> float:
    return float(np.median(np.linalg.norm(a - b, axis=-1)))


def _markers(content) -> dict:
    keys = {label_key(lab): i for i, lab in enumerate(content.point_labels)}
    missing = [m for m in MARKERS if label_key(m) not in keys]
    wanted = MARKERS
    if missing:
        raise InputError(f"the top-down estimate needs the Plug-in Gait markers "
                         f"{', '.join(missing)}, which the file does not have",
                         source=content.source)
    unit_mm = UNIT_MM.get(str(content.point_units).strip().lower())
    if unit_mm is None:
        raise InputError(f"POINT:UNITS is {content.point_units!r}; expected mm, cm or m",
                         source=content.source)
    out = {}
    for m in wanted:
        xyz = content.points[:, keys[label_key(m)]] * (1e-3 * unit_mm)
        if not np.isfinite(xyz).all():
            bad = np.flatnonzero(~np.isfinite(xyz).all(axis=1)) + content.first_frame + 1
            raise InputError(f"marker {m} is missing in frames {bad[0]}-{bad[-1]} (fill "
                             "the gaps first)", source=content.source)
        out[m] = xyz
    # the head markers are optional: used where all four are present in every frame
    if all(label_key(m) in keys for m in HEAD_MARKERS):
        head = {m: content.points[:, keys[label_key(m)]] * (1e-3 * unit_mm) for m in HEAD_MARKERS}
        if all(np.isfinite(v).all() for v in head.values()):
            out.update(head)
    return out


def lumbar_joint_centre(lasi, rasi, back, *, sex: str = "male"):
    """The L5/S1 joint centre (n, 3) and the pelvis's medio-lateral axis (n, 3, to the
    right) from the ASIS and the back of the pelvis (mid-PSIS or SACR): the ISB pelvis
    frame (Wu et al. 2002) and the offset of :data:`JOINTS` scaled by the median ASIS
    distance (Dumas & Wojtusch 2018); positions in any one length unit."""
    z = _unit(rasi - lasi)
    mid_asi = 0.5 * (lasi + rasi)
    y = _unit(np.cross(z, mid_asi - back))
    x = np.cross(y, z)
    w = _median_distance(lasi, rasi)
    fx, fy, fz = JOINTS[sex]["lumbar"]
    return mid_asi + w * (fx * x + fy * y + fz * z), z


def _lumbar_joint(p, sex):
    """:func:`lumbar_joint_centre` of the Plug-in Gait pelvis markers ``p``."""
    return lumbar_joint_centre(p["LASI"], p["RASI"], 0.5 * (p["LPSI"] + p["RPSI"]), sex=sex)


def segment_centres(p, ljc, sex: str = "male") -> dict:
    """Centre of mass of every segment above L5/S1 (module docstring), from the markers
    ``p`` (name → (n, 3), :data:`MARKERS`, and :data:`HEAD_MARKERS` where present) and the
    lumbar joint centre ``ljc``, in their frame and unit; the arms' per side (``hand_L``),
    and ``cervical``, the cervical joint centre."""
    seg, jt = SEGMENTS[sex], JOINTS[sex]
    width = _median_distance(p["C7"], p["CLAV"])
    xc = _unit(p["CLAV"] - p["C7"])
    zc = _unit(np.cross(xc, p["C7"] - ljc))
    yc = np.cross(zc, xc)

    def off(frac_angle, origin):
        frac, ang = frac_angle
        return origin + width * frac * (np.cos(ang) * xc + np.sin(ang) * yc)

    cjc = off(jt["cervical"], p["C7"])
    y = _unit(cjc - ljc)
    x = np.cross(y, zc)
    length = _median_distance(cjc, ljc)

    def along(origin, frac, ell, axes):
        ax, ay, az = axes
        return origin + ell * (frac[0] * ax + frac[1] * ay + frac[2] * az)

    head_axes = (x, y, zc)
    if all(m in p for m in HEAD_MARKERS):
        yh = _unit(np.mean([p[m] for m in HEAD_MARKERS], axis=0) - cjc)
        xh = _unit(np.cross(yh, zc))
        head_axes = (xh, yh, np.cross(xh, yh))                 # orthonormal, right-handed
    com = {"cervical": cjc,
           "torso": along(cjc, seg["torso"][1], length, (x, y, zc)),
           "head": along(cjc, seg["head"][1], length * seg["head"][2] / seg["torso"][2],
                         head_axes)}
    for side in "LR":
        sjc = off(jt["shoulder"], p[f"{side}SHO"])
        ejc = p[f"{side}ELB"]
        wjc = 0.5 * (p[f"{side}WRA"] + p[f"{side}WRB"])
        for name, prox, dist in (("upper_arm", sjc, ejc), ("forearm", ejc, wjc),
                                 ("hand", wjc, p[f"{side}FIN"])):
            # the segment's axis points from its distal to its proximal end ("upwards"):
            # only the longitudinal fraction is used (no segment frame from these markers)
            ell = np.linalg.norm(prox - dist, axis=-1, keepdims=True)
            com[f"{name}_{side}"] = prox + seg[name][1][1] * ell * _unit(prox - dist)
    return com


def _segment(name: str) -> str:
    """The table's segment of a centre's name (``hand_L`` → ``hand``)."""
    return name[:-2] if name[-2:] in ("_L", "_R") else name


def _moment(points, masses, ljc, axis, fs, cutoff_hz) -> np.ndarray:
    total = np.zeros(ljc.shape[0])
    for name, r in points.items():
        r = lowpass(r, fs, cutoff_hz=cutoff_hz)
        acc = np.gradient(np.gradient(r, 1 / fs, axis=0), 1 / fs, axis=0)
        force = masses[name] * (acc - _G)
        total += np.einsum("ij,ij->i", np.cross(r - ljc, force), axis)
    return total


def top_down(content, *, mass_kg: float, load_kg: float = 0.0,
             load_from_s: float | None = None, sex: str = "male",
             cutoff_hz: float = 6.0) -> TopDown:
    """The net L5/S1 moment of a recording (module docstring).

    Parameters
    ----------
    content : trunkdyn.io.c3d.C3DContent
        A C3D file with the Plug-in Gait markers :data:`MARKERS`, lab z up.
    mass_kg : float
        Body mass.
    load_kg : float
        Mass held in the hands (a point mass at the midpoint of LFIN and RFIN).
    load_from_s : float, optional
        Time (s, the file's clock) from which the hands hold it; before it the load adds
        nothing (a box still on the floor). None: the whole recording.
    sex : {"male", "female"}
        Which of the tables' columns.
    cutoff_hz : float
        Low-pass cut-off of the marker trajectories, Hz.
    """
    if sex not in SEGMENTS:
        raise InputError(f"sex must be male or female, got {sex!r}")
    if not mass_kg > 0 or load_kg < 0:
        raise InputError(f"body mass must be positive and the load not negative, got "
                         f"{mass_kg!r} and {load_kg!r} kg")
    if content.rate is None:
        raise InputError("gives no sampling rate (POINT:RATE)", source=content.source)
    fs = float(content.rate)
    p = _markers(content)
    ljc, axis = _lumbar_joint(p, sex)
    ljc_f = lowpass(ljc, fs, cutoff_hz=cutoff_hz)
    centres = segment_centres(p, ljc, sex)
    com = {k: v for k, v in centres.items() if k != "cervical"}
    masses = {name: SEGMENTS[sex][_segment(name)][0] * mass_kg for name in com}
    # M is the moment of the lower body on the upper body. The pelvis's medio-lateral axis
    # points to the right, and a turn about +right takes forward to up: the upper body's
    # extension. So the projection on it is the extension moment (a forward lean's weight
    # makes it positive).
    body = _moment(com, masses, ljc_f, axis, fs, cutoff_hz)
    load_pos = {"load": 0.5 * (p["LFIN"] + p["RFIN"])}
    load = _moment(load_pos, {"load": load_kg}, ljc_f, axis, fs, cutoff_hz) if load_kg else 0.0
    t = (content.first_frame + np.arange(ljc.shape[0])) / fs
    if load_from_s is not None:
        if not load_kg > 0 or not t[0] <= load_from_s <= t[-1]:
            raise InputError(f"a time to take the load needs a load and a time within the "
                             f"recording ({t[0]:g}-{t[-1]:g} s), got {load_kg:g} kg at "
                             f"{load_from_s!r} s", source=content.source)
        load = np.where(t >= load_from_s, load, 0.0)
    per_segment = {}
    for name, m in masses.items():
        per_segment[_segment(name)] = per_segment.get(_segment(name), 0.0) + m
    return TopDown(t, body + load, body, ljc_f, per_segment, float(load_kg), centres)
