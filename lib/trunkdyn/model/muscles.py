"""Muscle geometry and strength of the sagittal trunk model (Chapter 5 "Muscle Model").

Each muscle is a bilateral pair driven by one activation: a path through an origin, via
points and an insertion, each point fixed on one body (Chapter 5: "along with the origin
and insertion points, the muscles are assigned via points on the vertebral structure"),
and a physiological cross-sectional area (PCSA, both sides together). Its maximal force is
f_o = σ·PCSA with σ = 46 N/cm² (eq. 5.10, Gardner-Morse et al. 1995) and its mass
m = ρ·PCSA·L_rest with ρ = 1000 kg/m³ (Appendix B: ``m = 1000*csa*ml/10^6`` with csa in
cm² and ml in cm).

Bodies and frames
-----------------
Bodies are named ``thorax, L1, L2, L3, L4, L5, pelvis`` (:data:`BODY_NAMES`; index 6 is the
fixed pelvis, :data:`trunkdyn.model.geometry.PELVIS`). A point's (y, z) are in its body's
frame: origin at the centre of the body's lower end plate (the pelvis: the centre of the
S1 upper end plate), y anterior, z up, axes those of the standing posture (all bodies
upright, θ = 0). In standing, L5's origin is the pelvis origin + (0, d_L5S1) and each body's
origin is the one below + (0, h_below + d), as in :func:`trunkdyn.model.geometry.origins`.

Muscle-table file format (CSV)
------------------------------
A table from another geometry (e.g. Cholewicki & McGill 1996) can be supplied in this
format; :func:`read_muscle_table` checks it and :func:`write_muscle_table` writes it.

- UTF-8 text; lines starting with ``#`` and blank lines are ignored anywhere.
- The first other line is the header; the columns, in any order, are exactly::

      muscle,group,point,body,y_m,z_m,pcsa_m2

- One row per path point, long format:

  ``muscle``  name of the bilateral pair (non-empty, no commas); all rows of a muscle are
              contiguous;
  ``group``   its muscle group, e.g. ``RA``, ``EO1``, ``ES``, ``MF`` (same on every row of
              the muscle);
  ``point``   1, 2, 3 … along the path from origin to insertion, consecutive;
  ``body``    one of :data:`BODY_NAMES`;
  ``y_m``, ``z_m``  coordinates in that body's frame, m (finite);
  ``pcsa_m2``  PCSA of the pair (both sides), m², > 0, the same on every row of the muscle.

- A muscle has at least two points, and its points are not all on one body (it would
  exert no force between bodies).

Example::

    # muscle table: bilateral pairs, body-frame coordinates in m
    muscle,group,point,body,y_m,z_m,pcsa_m2
    rect_abd,RA,1,pelvis,0.0564,-0.114,0.00129
    rect_abd,RA,2,thorax,0.102,0.1008,0.00129

Every problem is an :class:`~trunkdyn.errors.InputError` naming the file and the line.

The built-in geometry is MyoTorso (:mod:`.myotorso`), scaled to a subject by
:func:`myotorso_muscles`. Latissimus dorsi is absent from it (:data:`ABSENT_GROUPS`).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import DEFAULTS
from ..errors import InputError
from ..io.atomic import atomic_path
from .anthropometry import BODIES, DISCS

__all__ = [
    "BODY_NAMES", "PELVIS_INDEX", "COLUMNS", "MUSCLE_DENSITY_KG_M3",
    "GROUPS", "ABSENT_GROUPS", "MuscleSet", "read_muscle_table", "write_muscle_table",
    "myotorso_muscles", "scale_factors", "standing_origins", "standing_points",
    "path_length", "standing_lengths",
]

#: Bodies a muscle point can be fixed on; index 6 is the fixed pelvis.
BODY_NAMES: tuple[str, ...] = BODIES + ("pelvis",)
PELVIS_INDEX = len(BODIES)

#: Columns of the muscle-table CSV (module docstring).
COLUMNS: tuple[str, ...] = ("muscle", "group", "point", "body", "y_m", "z_m", "pcsa_m2")


#: Muscle density, kg/m³ (Appendix B, ``m(i) = 1000*(csa(i))*ml(i)/1000000``, csa in cm²,
#: ml in cm, m in kg).
MUSCLE_DENSITY_KG_M3: float = 1000.0

#: Muscle groups of the dissertation (Table 6.4, Figures 6.2–6.11, Chapter 6 text).
GROUPS: dict[str, str] = {
    "RA": "rectus abdominis",
    "EO1": "external oblique, anterior fibres (rib cage → aponeurosis/pelvis)",
    "EO2": "external oblique, lateral fibres (rib cage → iliac crest)",
    "IO1": "internal oblique, anterior fibres (iliac crest → aponeurosis/rib cage)",
    "IO2": "internal oblique, lateral fibres (iliac crest → ribs 10-12)",
    "ES": "thoracic erector spinae: longissimus (LTpT) and iliocostalis (ILpT) pars thoracis",
    "LTpL": "longissimus thoracis pars lumborum",
    "ILpL": "iliocostalis lumborum pars lumborum",
    "MF": "multifidus",
    "PS": "psoas major",
    "QL": "quadratus lumborum",
    "LD": "latissimus dorsi",
}

#: Groups of the dissertation that the built-in (MyoTorso) geometry does not have.
ABSENT_GROUPS: dict[str, str] = {
    "LD": ("latissimus dorsi is not in MyoTorso: myo-sim converts Christophy et al.'s "
           "(2012) 210-muscle 'Constrained Lumbar Spine' model, the variant without the "
           "28 latissimus dorsi fascicles (Bogduk et al. 1998 geometry) of their 238-muscle "
           "model, and no coordinates of a lumbar latissimus with a verifiable source were "
           "available to add it. The dissertation's LD row (Table 6.4) cannot be reproduced "
           "with this geometry; supply LD rows in a muscle table to include it."),
}

_SOURCE_MEM = "muscle set"


def _frozen(a, dtype) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class MuscleSet:
    """Muscle pairs of the planar model (arrays read-only).

    Attributes
    ----------
    names : tuple of str, length n
        Pair names.
    groups : tuple of str, length n
        Muscle group of each pair (:data:`GROUPS`).
    pcsa_m2 : ndarray, shape (n,)
        PCSA of each pair (both sides), m².
    point_body : tuple of ndarray of int, length n
        Body index (into :data:`BODY_NAMES`) of each path point.
    point_local : tuple of ndarray, each shape (k, 2)
        (y, z) of each path point in its body's frame, m.
    """

    names: tuple[str, ...]
    groups: tuple[str, ...]
    pcsa_m2: np.ndarray
    point_body: tuple[np.ndarray, ...]
    point_local: tuple[np.ndarray, ...]

    def __post_init__(self):
        object.__setattr__(self, "names", tuple(str(s) for s in self.names))
        object.__setattr__(self, "groups", tuple(str(s) for s in self.groups))
        object.__setattr__(self, "pcsa_m2", _frozen(self.pcsa_m2, float))
        object.__setattr__(self, "point_body",
                           tuple(_frozen(b, int) for b in self.point_body))
        object.__setattr__(self, "point_local",
                           tuple(_frozen(p, float).reshape(-1, 2) for p in self.point_local))
        n = len(self.names)
        for label, seq in (("groups", self.groups), ("pcsa_m2", self.pcsa_m2),
                           ("point_body", self.point_body), ("point_local", self.point_local)):
            if len(seq) != n:
                raise InputError(f"{label} has {len(seq)} entries for {n} muscles",
                                 source=_SOURCE_MEM)
        if len(set(self.names)) != n:
            raise InputError("muscle names are not unique", source=_SOURCE_MEM)
        for name, pcsa, bodies, pts in zip(self.names, self.pcsa_m2, self.point_body,
                                           self.point_local):
            where = f"muscle {name}"
            if not (np.isfinite(pcsa) and pcsa > 0):
                raise InputError(f"PCSA must be positive, got {pcsa}", source=_SOURCE_MEM,
                                 where=where)
            if len(bodies) != len(pts) or len(pts) < 2:
                raise InputError(f"needs >= 2 points with one body each (has {len(pts)} "
                                 f"points, {len(bodies)} bodies)", source=_SOURCE_MEM,
                                 where=where)
            if np.any((bodies < 0) | (bodies >= len(BODY_NAMES))):
                raise InputError("body index out of range", source=_SOURCE_MEM, where=where)
            if len(set(bodies.tolist())) < 2:
                raise InputError(f"all points are on {BODY_NAMES[bodies[0]]}",
                                 source=_SOURCE_MEM, where=where)
            if not np.all(np.isfinite(pts)):
                raise InputError("non-finite coordinates", source=_SOURCE_MEM, where=where)

    def __len__(self) -> int:
        return len(self.names)

    def __eq__(self, other) -> bool:
        if not isinstance(other, MuscleSet):
            return NotImplemented
        return (self.names == other.names and self.groups == other.groups
                and np.array_equal(self.pcsa_m2, other.pcsa_m2)
                and all(np.array_equal(a, b) for a, b in zip(self.point_body, other.point_body))
                and all(np.array_equal(a, b) for a, b in zip(self.point_local,
                                                             other.point_local)))

    __hash__ = None  # type: ignore[assignment]

    def f_max(self, stress_Pa: float = DEFAULTS.model.hill.stress_Pa) -> np.ndarray:
        """Maximal force of each pair, N: f_o = σ·PCSA (eq. 5.10; σ = 46 N/cm² by default,
        ``model.hill.stress_Pa``)."""
        return stress_Pa * self.pcsa_m2

    def mass_kg(self, rest_length_m) -> np.ndarray:
        """Mass of each pair, kg: ρ·PCSA·L_rest (Appendix B), ``rest_length_m`` shape (n,)."""
        rest = np.asarray(rest_length_m, dtype=float)
        if rest.shape != self.pcsa_m2.shape:
            raise InputError(f"rest lengths have shape {rest.shape}, expected "
                             f"{self.pcsa_m2.shape}", source=_SOURCE_MEM)
        return MUSCLE_DENSITY_KG_M3 * self.pcsa_m2 * rest

    def group_index(self, group: str) -> np.ndarray:
        """Indices of the pairs of ``group``."""
        return np.array([i for i, g in enumerate(self.groups) if g == group], dtype=int)

    def group_names(self) -> tuple[str, ...]:
        """Groups present, in first-appearance order."""
        return tuple(dict.fromkeys(self.groups))

    def point_body_names(self, i: int) -> tuple[str, ...]:
        """Body names of the path points of pair ``i``."""
        return tuple(BODY_NAMES[b] for b in self.point_body[i])


# --------------------------------------------------------------------------- CSV format

def _parse_float(text: str, column: str, source: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{column} is not a number: {text[:30]!r}", source=source,
                         where=where) from None
    if not np.isfinite(v):
        raise InputError(f"{column} must be finite, got {text!r}", source=source, where=where)
    return v


def _header(cells: list[str], source: str, where: str) -> dict[str, int]:
    names = [c.strip() for c in cells]
    missing = [c for c in COLUMNS if c not in names]
    extra = [c for c in names if c not in COLUMNS] + sorted(
        {c for c in names if c in COLUMNS and names.count(c) > 1})
    if missing or extra:
        raise InputError(f"header must have exactly the columns {','.join(COLUMNS)} "
                         f"(missing: {', '.join(missing) or 'none'}; unknown or repeated: "
                         f"{', '.join(extra) or 'none'})", source=source, where=where)
    return {c: names.index(c) for c in COLUMNS}


class _Muscle:
    """A muscle being read: its rows so far."""

    def __init__(self, name: str, group: str, pcsa: float, line: int):
        self.name, self.group, self.pcsa, self.line = name, group, pcsa, line
        self.bodies: list[int] = []
        self.points: list[tuple[float, float]] = []


def _finish(m: _Muscle, source: str) -> None:
    where = f"line {m.line}"
    if len(m.points) < 2:
        raise InputError(f"muscle {m.name!r} has only {len(m.points)} point; a path needs "
                         "an origin and an insertion", source=source, where=where)
    if len(set(m.bodies)) < 2:
        raise InputError(f"all {len(m.points)} points of muscle {m.name!r} are on body "
                         f"{BODY_NAMES[m.bodies[0]]}; a muscle must span at least two "
                         "bodies", source=source, where=where)


def read_muscle_table(path: str | os.PathLike) -> MuscleSet:
    """Read and check a muscle-table CSV (module docstring).

    Raises
    ------
    InputError
        Naming the file and the line of the first problem.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", source=source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read muscle table: {exc}", source=source) from None

    col: dict[str, int] | None = None
    done: list[_Muscle] = []
    seen: dict[str, int] = {}
    cur: _Muscle | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"line {lineno}"
        cells = next(csv.reader([line]))
        if col is None:
            col = _header(cells, source, where)
            continue
        if len(cells) != len(COLUMNS):
            raise InputError(f"has {len(cells)} fields, expected {len(COLUMNS)}",
                             source=source, where=where)
        cells = [c.strip() for c in cells]
        name, group, body = cells[col["muscle"]], cells[col["group"]], cells[col["body"]]
        if not name:
            raise InputError("muscle name is empty", source=source, where=where)
        if not group:
            raise InputError(f"muscle {name!r} has an empty group", source=source, where=where)
        if body not in BODY_NAMES:
            raise InputError(f"unknown body {body!r}; bodies are {', '.join(BODY_NAMES)}",
                             source=source, where=where)
        try:
            point = int(cells[col["point"]])
        except ValueError:
            raise InputError(f"point is not an integer: {cells[col['point']][:30]!r}",
                             source=source, where=where) from None
        y = _parse_float(cells[col["y_m"]], "y_m", source, where)
        z = _parse_float(cells[col["z_m"]], "z_m", source, where)
        pcsa = _parse_float(cells[col["pcsa_m2"]], "pcsa_m2", source, where)
        if pcsa <= 0:
            raise InputError(f"pcsa_m2 must be positive, got {pcsa:g}", source=source,
                             where=where)
        if cur is None or name != cur.name:
            if cur is not None:
                _finish(cur, source)
                done.append(cur)
            if name in seen:
                raise InputError(f"rows of muscle {name!r} are not contiguous (it first "
                                 f"appears at line {seen[name]})", source=source, where=where)
            seen[name] = lineno
            cur = _Muscle(name, group, pcsa, lineno)
        if group != cur.group:
            raise InputError(f"muscle {name!r} has group {group!r}, but {cur.group!r} on "
                             f"line {cur.line}", source=source, where=where)
        if pcsa != cur.pcsa:
            raise InputError(f"muscle {name!r} has pcsa_m2 {pcsa!r}, but {cur.pcsa!r} on "
                             f"line {cur.line}", source=source, where=where)
        expected = len(cur.points) + 1
        if point != expected:
            raise InputError(f"point {point} of muscle {name!r} out of sequence: expected "
                             f"{expected} (points are numbered 1, 2, … along the path)",
                             source=source, where=where)
        cur.bodies.append(BODY_NAMES.index(body))
        cur.points.append((y, z))
    if col is None:
        raise InputError("no header line (the file is empty or all comments)", source=source)
    if cur is None:
        raise InputError("the table has no muscles", source=source)
    _finish(cur, source)
    done.append(cur)
    return MuscleSet(names=[m.name for m in done], groups=[m.group for m in done],
                     pcsa_m2=[m.pcsa for m in done], point_body=[m.bodies for m in done],
                     point_local=[m.points for m in done])


def write_muscle_table(table: MuscleSet, path: str | os.PathLike, *,
                       comment: str | None = None) -> None:
    """Write ``table`` as a muscle-table CSV, atomically (floats round-trip exactly).

    Parameters
    ----------
    comment : str, optional
        Extra ``#`` lines (one per line of ``comment``) after the standard ones.
    """
    lines = ["# trunkdyn muscle table: one row per path point of a bilateral muscle pair",
             "# y_m, z_m: body frame (origin at the lower end plate, y anterior, z up), m;"
             " pcsa_m2: both sides, m^2"]
    if comment:
        lines += [f"# {c}" for c in comment.splitlines()]
    lines.append(",".join(COLUMNS))
    for name, group, pcsa, bodies, pts in zip(table.names, table.groups, table.pcsa_m2,
                                              table.point_body, table.point_local):
        if "," in name or "," in group:
            raise InputError(f"muscle {name!r}: names and groups may not contain commas",
                             source=str(path))
        for k, (b, (y, z)) in enumerate(zip(bodies, pts), start=1):
            lines.append(f"{name},{group},{k},{BODY_NAMES[b]},{float(y)!r},{float(z)!r},"
                         f"{float(pcsa)!r}")
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")


# --------------------------------------------------------------------- standing geometry

def standing_origins(subject) -> np.ndarray:
    """Global (y, z) of each body's origin in the standing posture, shape (7, 2), m.

    Bodies upright and stacked (:data:`BODY_NAMES` order, pelvis last at (0, 0)):
    L5 = (0, d_L5S1), then origin_i = origin_{i+1} + (0, h_{i+1} + d_i).

    Parameters
    ----------
    subject : :class:`~.anthropometry.Subject` or any object with ``height`` and
        ``disc_height`` arrays of shape (6,) in :data:`~.anthropometry.BODIES` order
        (e.g. :func:`.myotorso.reference`).
    """
    h = np.asarray(subject.height, dtype=float)
    d = np.asarray(subject.disc_height, dtype=float)
    if h.shape != (len(BODIES),) or d.shape != (len(DISCS),):
        raise InputError("subject heights and disc heights must have 6 entries each",
                         source=_SOURCE_MEM)
    z = np.zeros(len(BODY_NAMES))
    z[len(BODIES) - 1] = d[-1]
    for i in range(len(BODIES) - 2, -1, -1):
        z[i] = z[i + 1] + h[i + 1] + d[i]
    return np.column_stack([np.zeros_like(z), z])


def standing_points(muscles: MuscleSet, subject) -> list[np.ndarray]:
    """Global (y, z) of every path point in the standing posture, one (k, 2) array a pair."""
    org = standing_origins(subject)
    return [org[b] + p for b, p in zip(muscles.point_body, muscles.point_local)]


def path_length(points) -> float:
    """Length of the polyline through ``points`` (shape (k, 2)), m."""
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def standing_lengths(muscles: MuscleSet, subject) -> np.ndarray:
    """Path length of each pair in the standing posture (the rest lengths L_o of eq. 5.10),
    m: the chain geometry of :mod:`.actuation` at the standing posture, the code path of
    the optimisation (equal to the polylines of :func:`standing_points` to rounding)."""
    from . import actuation as act
    from .geometry import standing_q

    q0 = standing_q(subject.disc_height)
    return np.array([act.path_length(act.path_points(q0, subject.height, b, p))
                     for b, p in zip(muscles.point_body, muscles.point_local)])


# ------------------------------------------------------------------------ MyoTorso, scaled

def scale_factors(subject, ref=None) -> tuple[np.ndarray, float]:
    """Scale factors from MyoTorso to ``subject``: (vertical per body (7,), antero-posterior).

    - Vertical, body i of :data:`~.anthropometry.BODIES`: s_i = h_i(subject) / h_i(MyoTorso)
      (heights as in :class:`.myotorso.MyoTorsoReference`), so that every body has the
      subject's height and, the disc heights being the same standing values for both, the
      stacked standing geometry is the subject's.
    - Pelvis (no height in Table 6.1): scaled isotropically by the antero-posterior factor.
    - Antero-posterior, all bodies: s_y = lumbar length(subject) / lumbar length(MyoTorso)
      (Table 6.1's lumbar length; MyoTorso's: S1 to L1 upper end plates, 0.1585 m).
    """
    if ref is None:
        from .myotorso import reference
        ref = reference()
    s_y = float(subject.lumbar_length_m) / float(ref.lumbar_length_m)
    s_z = np.append(np.asarray(subject.height, dtype=float) / ref.height, s_y)
    return s_z, s_y


def myotorso_muscles(subject=None, *, project_force: bool = False,
                     abdominal_wall: str = DEFAULTS.model.abdominal_wall) -> MuscleSet:
    """The MyoTorso muscle pairs (:mod:`.myotorso`) in the frames of ``subject``.

    A point (y, z) on body i becomes (s_y·y, s_i·z) with the factors of
    :func:`scale_factors`. ``subject=None`` gives MyoTorso's own (unscaled) geometry, whose
    standing stack is that of :func:`.myotorso.reference`.

    PCSAs are MyoTorso's (F_max of both sides / 46 N/cm²), not scaled with the subject.
    With ``project_force=True`` each PCSA is multiplied by the pair's
    :attr:`~.myotorso.MyoTorsoMuscle.sagittal_fraction`, so that the planar model's force
    along the projected path equals the sagittal component of the 3-D fibre force (the
    lateral components of the two sides cancel). The default keeps the full force,
    f_o = σ·PCSA along the projected path, as the planar model of Chapter 5 does.

    ``abdominal_wall`` (``model.abdominal_wall``): ``straight`` (default) runs the oblique
    fibres straight from rib cage to pelvis (:func:`.myotorso.straight_abdominal_wall`);
    ``myotorso`` fixes each aponeurosis point on one body (:func:`.myotorso.abdomen_body`),
    which turns EO1 and IO1 into extensors in flexion.
    """
    from .myotorso import ABDOMINAL_WALLS, reference, straight_abdominal_wall

    ref = reference()
    if abdominal_wall not in ABDOMINAL_WALLS:
        raise InputError(f"abdominal_wall must be one of {', '.join(ABDOMINAL_WALLS)}, got "
                         f"{abdominal_wall!r}", source=_SOURCE_MEM)
    pairs = straight_abdominal_wall(ref.muscles) if abdominal_wall == "straight" \
        else ref.muscles
    if subject is None:
        s_z, s_y = np.ones(len(BODY_NAMES)), 1.0
    else:
        s_z, s_y = scale_factors(subject, ref)
    bodies, local = [], []
    for m in pairs:
        b = np.array([BODY_NAMES.index(x) for x in m.bodies])
        bodies.append(b)
        local.append(m.local_yz_m * np.column_stack([np.full(len(b), s_y), s_z[b]]))
    return MuscleSet(names=[m.name for m in pairs], groups=[m.group for m in pairs],
                     pcsa_m2=[m.pcsa_m2 * (m.sagittal_fraction if project_force else 1.0)
                              for m in pairs], point_body=bodies,
                     point_local=local)
