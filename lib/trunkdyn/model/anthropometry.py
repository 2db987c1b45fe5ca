"""Bodies of the sagittal trunk model and their physical properties (Chapters 5–6).

Six rigid bodies stand on a fixed pelvis: the five lumbar vertebrae L5…L1 and the thorax
(T12–C1 as one body), Chapter 5, Figure 5.1. Each body's origin is the centre of its lower
end plate; its local z axis points up along the body, y anterior, x to the right.
Masses and lengths come from Table 6.1 (``data/published/table_6_1.csv``); the five lumbar
vertebrae share the lumbar mass and have one height (Chapter 6, "Physical properties").

All quantities are SI (kg, m, kg·m²).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..config import DEFAULTS
from ..errors import InputError

__all__ = [
    "BODIES", "DISCS", "DISC_STANDING_HEIGHT_M", "GRAVITY_M_S2", "SEMI_AXES_M",
    "Subject", "load_subjects", "subject", "SUBJECT_IDS", "TABLE_6_1", "DE_LEVA_1996",
    "head_arms_mass", "combined_body", "with_head_arms", "CUSTOM_ID",
    "DE_LEVA_TRUNK_STATURE_M", "table_proportions", "scaled_subject", "preset_id",
]

#: Bodies, top to bottom, in the order of the dissertation's state vector
#: q = {θ0, y0, z0, θ1, y1, z1, …, θ5, y5, z5} (Chapter 5, "States"): 0 = thorax, 1…5 = L1…L5.
BODIES: tuple[str, ...] = ("thorax", "L1", "L2", "L3", "L4", "L5")

#: The disc below each body of :data:`BODIES` (the issue's and Appendix C's names).
DISCS: tuple[str, ...] = ("T12-L1", "L1-L2", "L2-L3", "L3-L4", "L4-L5", "L5-S1")

#: Mid-height of each disc in the standing posture, m (Chapter 6, "Physical properties":
#: S1–L5 9, L5–L4 11, L4–L3 11, L3–L2 11, L2–L1 9, L1–T12 8 mm; Shin et al. 2007,
#: Zhou et al. 2000). Also Appendix C, column "St. Eq. L".
DISC_STANDING_HEIGHT_M: dict[str, float] = {
    "T12-L1": 8e-3, "L1-L2": 9e-3, "L2-L3": 11e-3, "L3-L4": 11e-3, "L4-L5": 11e-3,
    "L5-S1": 9e-3,
}

#: Gravity, m/s²: ``model.gravity_m_s2`` of the study (:class:`trunkdyn.config.Model`; the
#: dissertation's standing S1 compression in Appendix C equals the Table 6.1 trunk weight
#: at g = 9.81 m/s² to the printed precision).
GRAVITY_M_S2 = DEFAULTS.model.gravity_m_s2

#: Semi-axes (a lateral, b antero-posterior) of the elliptical cross-section of eq. 5.17, m.
#: The dissertation does not print them. Lumbar vertebrae: end-plate width ≈ 48 mm and
#: depth ≈ 35 mm (Zhou et al. 2000, L1–L5 means, rounded). Thorax: chest breadth ≈ 0.30 m
#: and depth ≈ 0.20 m (Pheasant 1986, adult 50th percentile, rounded). Only the sagittal
#: moment I_xx = m b²/4 + m h²/12 enters the planar model; for the thorax the b term is
#: 25 % of I_xx, for a vertebra 50 % of a quantity that is itself negligible.
SEMI_AXES_M: dict[str, tuple[float, float]] = {
    "thorax": (0.15, 0.10),
    "lumbar": (0.024, 0.0175),
}

TABLE_6_1 = Path(__file__).resolve().parents[3] / "data" / "published" / "table_6_1.csv"

#: The dissertation's five modelled subjects (Chapter 6).
SUBJECT_IDS: tuple[int, ...] = (1, 2, 3, 4, 5)


def _inertia_xx(mass: float, height: float, b: float) -> float:
    """Sagittal moment of inertia of an elliptical disc about its centre (eq. 5.17, I_xx)."""
    return mass * b ** 2 / 4.0 + mass * height ** 2 / 12.0


@dataclass(frozen=True)
class Subject:
    """One modelled subject: masses, heights and inertias of the six bodies.

    Attributes
    ----------
    id : int
        Subject number of Table 6.1.
    total_mass_kg, torso_length_m, lumbar_length_m : float
        As printed in Table 6.1 (in SI).
    mass : ndarray, shape (6,)
        Mass of each body of :data:`BODIES`, kg (thorax mass; lumbar mass / 5).
    height : ndarray, shape (6,)
        Height h_i of each body (lower to upper end plate), m: thorax length and the
        vertebral height of Table 6.1.
    inertia : ndarray, shape (6,)
        Sagittal moment of inertia about the centre of mass, kg·m² (eq. 5.17).
    disc_height : ndarray, shape (6,)
        Standing mid-height of the disc below each body, m.
    thorax_com_m : float or None
        Height of the thorax's centre of mass above its origin, m, when it differs from
        h_0/2 (head and arms added, :func:`with_head_arms`); ``None``: h_0/2 (eq. 5.7).
    sex : {"male", "female"} or None
        The sex a subject made from its anthropometry was scaled for (:func:`scaled_subject`;
        de Leva's and Dumas's segment tables differ by sex); ``None`` for Table 6.1's.
    """

    id: int
    total_mass_kg: float
    torso_length_m: float
    lumbar_length_m: float
    mass: np.ndarray
    height: np.ndarray
    inertia: np.ndarray
    disc_height: np.ndarray = field(
        default_factory=lambda: np.array([DISC_STANDING_HEIGHT_M[d] for d in DISCS]))
    thorax_com_m: float | None = None
    sex: str | None = None

    @property
    def com(self) -> np.ndarray:
        """Height of each body's centre of mass above its origin, m: h_i/2 (eq. 5.7), the
        thorax's ``thorax_com_m`` where head and arms are added (:func:`with_head_arms`)."""
        com = self.height / 2.0
        if self.thorax_com_m is not None:
            com = com.copy()
            com[0] = self.thorax_com_m
        return com

    @property
    def trunk_weight_N(self) -> float:
        """Weight of the six bodies above S1, N."""
        return float(self.mass.sum() * GRAVITY_M_S2)

    def as_dict(self) -> dict:
        return {
            "subject": self.id,
            "mass_kg": dict(zip(BODIES, map(float, self.mass))),
            "height_m": dict(zip(BODIES, map(float, self.height))),
            "inertia_kg_m2": dict(zip(BODIES, map(float, self.inertia))),
            "disc_height_m": dict(zip(DISCS, map(float, self.disc_height))),
            "sex": self.sex,
        }


def _subject_from_row(row: dict, source: str) -> Subject:
    try:
        sid = int(row["subject"])
        vals = {k: float(v) for k, v in row.items() if k != "subject"}
    except (KeyError, ValueError) as exc:
        raise InputError(f"bad anthropometry row {row!r}: {exc}", source=source) from None
    for k, v in vals.items():
        if not np.isfinite(v) or v <= 0:
            raise InputError(f"{k} must be positive, got {v}", source=source,
                             where=f"subject {sid}")
    m_thorax, m_lumbar = vals["thorax_mass_kg"], vals["lumbar_mass_kg"] / 5.0
    h_thorax = vals["thorax_length_cm"] / 100.0
    h_vert = vals["vertebral_height_cm"] / 100.0
    mass = np.array([m_thorax] + [m_lumbar] * 5)
    height = np.array([h_thorax] + [h_vert] * 5)
    b_t = SEMI_AXES_M["thorax"][1]
    b_l = SEMI_AXES_M["lumbar"][1]
    inertia = np.array([_inertia_xx(m_thorax, h_thorax, b_t)]
                       + [_inertia_xx(m_lumbar, h_vert, b_l)] * 5)
    return Subject(id=sid, total_mass_kg=vals["total_mass_kg"],
                   torso_length_m=vals["torso_length_cm"] / 100.0,
                   lumbar_length_m=vals["lumbar_length_cm"] / 100.0,
                   mass=mass, height=height, inertia=inertia)


def load_subjects(path: str | Path = TABLE_6_1) -> dict[int, Subject]:
    """Read a Table 6.1-format CSV (``#`` comment lines allowed) into subjects by id."""
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    except OSError as exc:
        raise InputError(f"cannot read anthropometry table: {exc.strerror}",
                         source=str(path)) from None
    rows = list(csv.DictReader(lines))
    return {s.id: s for s in (_subject_from_row(r, str(path)) for r in rows)}


def subject(sid: int, path: str | Path = TABLE_6_1) -> Subject:
    """The model subject ``sid`` (1–5) of Table 6.1; unknown ids are an :class:`InputError`."""
    subjects = load_subjects(path)
    try:
        return subjects[int(sid)]
    except (KeyError, ValueError, TypeError):
        known = ", ".join(str(k) for k in sorted(subjects))
        raise InputError(f"unknown subject {sid!r}; the model has subjects {known}",
                         source=str(path)) from None


# ------------------------------------------------------ a subject from its anthropometry

#: ``Subject.id`` of a subject made from its anthropometry (:func:`scaled_subject`), not one
#: of Table 6.1's.
CUSTOM_ID = 0

#: de Leva (1996, *J Biomech* 29:1223–1230, Table 4; as transcribed by R. Gurchiek 2018):
#: the trunk's length from the cervicale (C7) to the mid-hip joint centre and the stature of
#: the reference body, m, by sex — the "trunk height" from which Table 6.1's lengths come.
DE_LEVA_TRUNK_STATURE_M: dict[str, tuple[float, float]] = {
    "male": (0.6033, 1.741), "female": (0.6148, 1.735)}

#: Plausible body mass (kg) and stature (m) of an adult; outside them an input is taken for
#: a unit error (project choice).
_MASS_RANGE_KG = (30.0, 250.0)
_HEIGHT_RANGE_M = (1.2, 2.3)


def table_proportions(path: str | Path = TABLE_6_1) -> dict[str, float]:
    """The proportions Table 6.1's subjects follow, as medians over its rows.

    ``thorax_mass`` and ``lumbar_mass`` (fractions of body mass: 0.279 and 0.139 for every
    subject to the table's rounding, the table's "masses from total body mass (Winter
    2005)"), ``thorax_length`` and ``lumbar_length`` (fractions of the torso length: 0.535
    and 0.306 for four of the five, subject 4 0.577 and 0.312) and ``vertebral_height``
    (fraction of the lumbar length, 0.139–0.149)."""
    path = Path(path)
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    rows = [{k: float(v) for k, v in r.items() if k != "subject"} for r in csv.DictReader(lines)]

    def median(num, den):
        return float(np.median([r[num] / r[den] for r in rows]))

    return {"thorax_mass": median("thorax_mass_kg", "total_mass_kg"),
            "lumbar_mass": median("lumbar_mass_kg", "total_mass_kg"),
            "thorax_length": median("thorax_length_cm", "torso_length_cm"),
            "lumbar_length": median("lumbar_length_cm", "torso_length_cm"),
            "vertebral_height": median("vertebral_height_cm", "lumbar_length_cm")}


def scaled_subject(mass_kg: float, height_m: float | None = None, *,
                   torso_length_m: float | None = None, sex: str = "male",
                   path: str | Path = TABLE_6_1) -> Subject:
    """A model subject from body mass and stature (or a measured torso length), scaled by
    the rules Table 6.1's subjects follow (:func:`table_proportions`).

    The torso length (C7 to the mid-hip joint centre) is the measured one where given, else
    the stature times de Leva's trunk-to-stature ratio for the sex
    (:data:`DE_LEVA_TRUNK_STATURE_M`: 0.3465 male, 0.3543 female); the thorax, lumbar and
    vertebral lengths and the two masses follow from it and the body mass by the table's
    proportions; inertias, disc heights and the muscles' geometry then follow as for a
    Table 6.1 subject (eq. 5.17, :func:`subject`, :mod:`.muscles`). The result has
    ``id`` :data:`CUSTOM_ID`.
    """
    if sex not in DE_LEVA_TRUNK_STATURE_M:
        raise InputError(f"sex must be male or female, got {sex!r}")
    lo, hi = _MASS_RANGE_KG
    if not (isinstance(mass_kg, (int, float)) and lo <= mass_kg <= hi):
        raise InputError(f"body mass must be {lo:g}-{hi:g} kg, got {mass_kg!r}")
    if torso_length_m is None:
        lo, hi = _HEIGHT_RANGE_M
        if height_m is None:
            raise InputError("a subject's anthropometry needs its height (m) or its torso "
                             "length (m, C7 to the mid-hip joint centre)")
        if not (isinstance(height_m, (int, float)) and lo <= height_m <= hi):
            raise InputError(f"height must be {lo:g}-{hi:g} m, got {height_m!r}")
        trunk, stature = DE_LEVA_TRUNK_STATURE_M[sex]
        torso_length_m = float(height_m) * trunk / stature
    elif not (isinstance(torso_length_m, (int, float)) and 0.3 <= torso_length_m <= 0.9):
        raise InputError(f"torso length must be 0.3-0.9 m, got {torso_length_m!r}")
    r = table_proportions(path)
    torso_cm = 100.0 * float(torso_length_m)
    lumbar_cm = r["lumbar_length"] * torso_cm
    row = {"subject": str(CUSTOM_ID), "total_mass_kg": str(float(mass_kg)),
           "thorax_mass_kg": str(r["thorax_mass"] * mass_kg),
           "lumbar_mass_kg": str(r["lumbar_mass"] * mass_kg), "torso_length_cm": str(torso_cm),
           "thorax_length_cm": str(r["thorax_length"] * torso_cm),
           "lumbar_length_cm": str(lumbar_cm),
           "vertebral_height_cm": str(r["vertebral_height"] * lumbar_cm)}
    return replace(_subject_from_row(row, "anthropometry"), sex=sex)


def preset_id(s: "int | Subject") -> int | None:
    """The Table 6.1 number of a subject given by number (not checked here) or as a
    :class:`Subject`; None for a Subject made from its anthropometry."""
    if isinstance(s, Subject):
        return None if s.id == CUSTOM_ID else s.id
    return int(s)


# ----------------------------------------------------------------- head and arms (option)

#: Segment parameters of de Leva (1996, *J Biomech* 29:1223–1230, Table 4, males), the
#: adjustment of Zatsiorsky–Seluyanov's data: mass as a fraction of body mass; the head's
#: longitudinal length from the vertex to the cervicale (C7 spinous process) and its
#: centre of mass as a fraction of that length from the vertex, and the sagittal radius
#: of gyration as a fraction of it; the trunk's length cervicale–mid-hip joint centres
#: (upper 242.1 + middle 215.5 + lower 145.7 mm), used to scale the head to a subject's
#: torso length (Table 6.1's torso length, which the dissertation takes from de Leva).
#: ASSUMPTION: the values are quoted as commonly reproduced from de Leva's Table 4; the
#: table itself is not in this repository.
DE_LEVA_1996: dict[str, float] = {
    "head_mass_fraction": 0.0694, "upper_arm_mass_fraction": 0.0271,
    "forearm_mass_fraction": 0.0162, "hand_mass_fraction": 0.0061,
    "head_length_m": 0.2429, "head_com_from_vertex": 0.5002,
    "head_radius_gyration_sagittal": 0.303, "trunk_length_m": 0.6033,
}


def head_arms_mass(total_mass_kg: float, table: dict = DE_LEVA_1996) -> tuple[float, float]:
    """(head-and-neck mass, mass of both arms) of a body mass, kg (de Leva 1996)."""
    arm = table["upper_arm_mass_fraction"] + table["forearm_mass_fraction"] \
        + table["hand_mass_fraction"]
    return table["head_mass_fraction"] * total_mass_kg, 2.0 * arm * total_mass_kg


def combined_body(masses, com_heights, inertias) -> tuple[float, float, float]:
    """Mass, centre-of-mass height and sagittal inertia about that centre of rigidly
    joined parts on one axis (parallel-axis theorem): m = Σm_i, c = Σm_i c_i / m,
    I = Σ [I_i + m_i (c_i − c)²]; kg, m, kg·m²."""
    m = np.asarray(masses, float)
    c_i = np.asarray(com_heights, float)
    total = float(m.sum())
    c = float(m @ c_i / total)
    return total, c, float(np.sum(np.asarray(inertias, float) + m * (c_i - c) ** 2))


def with_head_arms(s: Subject, table: dict = DE_LEVA_1996) -> Subject:
    """The subject with head-and-neck and both arms joined rigidly to the thorax
    (``model.head_arms``, an option beyond the dissertation, whose thorax of Table 6.1
    ends at T1).

    - Head and neck: mass 6.94 % of body mass, its centre of mass on the thorax axis,
      (1 − 0.5002) × 242.9 mm above the thorax top (≈ the cervicale), the head length
      scaled by torso length / 603.3 mm; inertia m (0.303 ℓ)² (de Leva 1996). The neck's
      flexion is not modelled: the head turns with the thorax.
    - Arms: 2 × (2.71 + 1.62 + 0.61) % of body mass, as point masses at the shoulder
      joints. Arms that hang vertically put their weight on the line through the
      shoulder whatever the trunk angle, so a point mass there has their gravitational
      moment exactly; their own rotational inertia is left out. ASSUMPTION: the shoulder
      joint centres are taken at the thorax top on its axis (their sagittal offset from
      it, a few cm down and forward, is not in Table 6.1).

    The thorax keeps its height h_0 (the muscles' attachments scale with it); its centre of
    mass moves to ``thorax_com_m``. The equations of motion see h_0 only through the
    thorax's centre of mass (no body lies above it), so :func:`~.eom.parameter_vector`
    passes 2 × ``thorax_com_m`` in its place.
    """
    import dataclasses

    m_head, m_arms = head_arms_mass(s.total_mass_kg, table)
    ell = table["head_length_m"] * s.torso_length_m / table["trunk_length_m"]
    h0 = float(s.height[0])
    z_head = h0 + (1.0 - table["head_com_from_vertex"]) * ell
    i_head = m_head * (table["head_radius_gyration_sagittal"] * ell) ** 2
    m, c, inertia = combined_body([s.mass[0], m_head, m_arms], [h0 / 2, z_head, h0],
                                  [s.inertia[0], i_head, 0.0])
    mass, inert = s.mass.copy(), s.inertia.copy()
    mass[0], inert[0] = m, inertia
    return dataclasses.replace(s, mass=mass, inertia=inert, thorax_com_m=c)
