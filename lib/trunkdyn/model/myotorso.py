"""Muscle geometry of MyoTorso (PyPI ``myo-sim``), reduced to the sagittal trunk model.

MyoTorso (Walia et al. 2025, IROS, "MyoBack") is the MuJoCo conversion of the
"Constrained Lumbar Spine model – 210" of Christophy et al. (2012, *Biomech Model
Mechanobiol* 11:19–34): bodies ``sacrum``, ``lumbar5`` … ``lumbar1``, ``torso`` and a light
``Abdomen``; 210 muscles (105 a side), each a MuJoCo muscle actuator on a spatial tendon
through sites. The package ships no top-level ``torso/myotorso.xml``: the model is composed
from ``myo_sim/models/torso/assets/myotorso_*.xml`` with ``mujoco.MjSpec`` by
``myo_sim.load_model("myotorso")``, which :func:`load_model` calls.

What is taken from MyoTorso, and how
------------------------------------
Only the geometry of the **neutral (reference) pose** ``qpos0`` is used (all joint angles
zero; the coupling constraints hold there with zero offsets). MyoTorso distributes lumbar
flexion over the levels with its own fixed ratios (equality constraints ``L4_L5_FE_con`` …,
e.g. 0.185 × ``flex_extension`` at L4–L5) and moves the abdomen with 0.6429 × flexion; the
dissertation prescribes its own distribution (Chapter 6, ``T5 = 0.236·A1`` …), so MyoTorso's
kinematics are not used, only where the attachments are in the neutral pose. Force–length
curves, fibre and tendon lengths, passive forces and wrapping surfaces are not used either:
in the neutral pose no tendon except LTpT_T1…T5 touches a wrapping surface (the longest
detour, reported as :attr:`MyoTorsoReference.max_wrap_excess_m`, is ≈ 2 mm), so the path
through the sites is the MyoTorso path.

1. **Sagittal projection.** Site positions are expressed in the frame of the ``sacrum``
   body, which is Christophy's (OpenSim) pelvis frame: x anterior, y up, z to the right.
   Our global coordinates are y (anterior) = X_sacrum and z (up) = Y_sacrum; the lateral
   coordinate is dropped.
2. **Bodies.** Each site is assigned to the MyoTorso body it is fixed on, mapped by
   :data:`BODY_MAP` (sacrum → pelvis, lumbar5 → L5, …, lumbar1 → L1, torso → thorax).
   Sites on the ``Abdomen`` body (the aponeurotic insertions of EO1–EO4 and IO1–IO3) are
   assigned by :func:`abdomen_body` (see there): an abdominal aponeurosis point takes the
   skeletal body at the *other* end of the abdominal wall from the muscle's bony attachment
   — the pelvis for the external oblique, the rib cage (thorax) for the internal oblique.
3. **Disc centres.** MyoTorso's joints have ``pos = 0``: the origin of ``lumbar5`` … ``lumbar1``
   is the centre of the L5–S1 … L1–L2 joint. Christophy placed these at the discs (the
   psoas ``*_IVD`` attachments lie 3–6 mm above them), so they are taken as the disc
   mid-height centres. MyoTorso welds ``torso`` to ``lumbar1`` (no T12–L1 joint), so the
   T12–L1 centre is extrapolated one segment up with the L2 segment's vector:
   c(T12–L1) = 2 c(L1–L2) − c(L2–L3). (Check: the T12 transverse-process attachments,
   ``QL_ant_I.2-T12`` and ``LTpT_T12``, lie 1.2–1.4 cm above it, as L1's lie 1.5 cm above
   c(L1–L2).)
4. **Body frames.** Axes: all bodies keep the neutral-pose axes (y anterior, z up), which
   *are* the standing posture of the planar model (θ = 0; the dissertation measures body
   angles from standing). Origins: the centre of the lower end plate = the disc centre
   below shifted up by half that disc's standing height; the pelvis origin (S1 upper end
   plate) = c(L5–S1) shifted down by half the L5–S1 disc. Disc heights are the
   dissertation's standing values (:data:`~.anthropometry.DISC_STANDING_HEIGHT_M`), which
   are also used for every subject. The lordotic antero-posterior offsets between
   successive disc centres (≤ 1.2 cm) are absorbed into the local coordinates: in the
   stacked standing posture each body is translated, not rotated.
5. **Heights.** Vertebra i: the vertical distance between its two disc centres minus half
   of each disc. Thorax: from its origin (T12 lower end plate) to the top of the T1 mesh
   (≈ the T1 upper end plate), i.e. the thoracic column, which is what Table 6.1's thorax
   length measures (27.9–34.0 cm). Lumbar length: S1 upper end plate to L1 upper end plate.
6. **Bilateral merge.** The right (``_r``) and left (``_l``) fascicle of each pair coincide
   after the projection up to the model's asymmetry (≤ :attr:`max_side_asymmetry_m`); their
   (y, z) are averaged point by point (a path listed in the opposite direction on one side,
   as ``QL_mid_L2-12.1_l``, is reversed first; paths keep the right side's order) and
   their maximal forces are **summed**: one pair = one activation, F_max = F_r + F_l.
7. **Strength.** MuJoCo stores a muscle actuator's maximal isometric force in ``gainprm[2]``
   ("force"; when negative MuJoCo derives it as ``gainprm[3] / actuator_acc0``); MyoTorso
   sets it explicitly for every muscle. PCSA = F_max / σ with the specific tension σ of the
   source model, :data:`SPECIFIC_TENSION_PA`.

All lengths SI (m), forces N, areas m².
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .anthropometry import BODIES, DISC_STANDING_HEIGHT_M, DISCS

__all__ = [
    "BODY_MAP", "ABDOMEN_BODY", "SPECIFIC_TENSION_PA", "GROUP_RULES", "MyoTorsoMuscle",
    "MyoTorsoReference", "ABDOMINAL_WALLS", "abdomen_body", "muscle_group", "load_model",
    "extract", "reference", "straight_abdominal_wall",
]

#: MyoTorso body → body of the planar model (Christophy et al. 2012 body names).
BODY_MAP: dict[str, str] = {
    "sacrum": "pelvis", "lumbar5": "L5", "lumbar4": "L4", "lumbar3": "L3",
    "lumbar2": "L2", "lumbar1": "L1", "torso": "thorax",
}

#: MyoTorso's light body carrying the abdominal aponeurosis (child of ``lumbar5``).
ABDOMEN_BODY = "Abdomen"

#: Specific tension of the source model, Pa (46 N/cm²). Christophy et al. (2012) computed
#: each fascicle's maximal isometric force as PCSA × 46 N/cm², the value of Bogduk,
#: Macintosh & Pearcy (1992, *Spine* 17:897) from whom their back-muscle architecture is
#: taken. ASSUMPTION: neither the myo-sim package (XML, README) nor the sources searchable
#: here print σ, so this is the value as reported for Christophy's model, not re-read from
#: the paper. It is consistent with the data: with 46 N/cm² the psoas PCSA is 16.7 cm² and
#: the thoracic erector spinae (LTpT + ILpT) 17.5 cm² a side, the magnitudes of Bogduk et
#: al. (1992) and Santaguida & McGill (1995); 100 N/cm² would halve them. MyoTorso's forces
#: differ from the OpenSim originals by a few per cent (e.g. Ps_L1_VB 102.7 N vs 97 N in
#: Lumbar_C_210.osim), which passes into the PCSAs.
SPECIFIC_TENSION_PA: float = 46e4

#: (regular expression on the pair name, dissertation group), first match wins. Groups of
#: Table 6.4 and Chapter 6: ES = thoracic erector spinae (longissimus thoracis pars
#: thoracis LTpT + iliocostalis lumborum pars thoracis, Christophy's ``IL_R5``…``IL_R12``);
#: pars lumborum parts LTpL and ILpL (``IL_L1``…``IL_L4``) are separate groups, as in the
#: dissertation ("little or no activation was seen in pars lumborum muscles").
#: Obliques (the dissertation models "two sets" of each but does not define them):
#: EO1 = MyoTorso EO1–EO4, rib → aponeurosis (anterior fibres); EO2 = EO5–EO6, rib → iliac
#: crest (lateral fibres); IO1 = IO1–IO3, iliac crest → aponeurosis (anterior fibres);
#: IO2 = IO4–IO6, iliac crest → ribs 10–12 (lateral fibres).
GROUP_RULES: tuple[tuple[str, str], ...] = (
    (r"^rect_abd$", "RA"),
    (r"^EO[1-4]$", "EO1"),
    (r"^EO[56]$", "EO2"),
    (r"^IO[1-3]$", "IO1"),
    (r"^IO[4-6]$", "IO2"),
    (r"^LTpT_", "ES"),
    (r"^IL_R\d+$", "ES"),
    (r"^LTpL_", "LTpL"),
    (r"^IL_L\d+$", "ILpL"),
    (r"^MF_", "MF"),
    (r"^Ps_", "PS"),
    (r"^QL_", "QL"),
)

_SOURCE = "MyoTorso (myo-sim)"

#: How the aponeurosis (``Abdomen``) points of EO1–EO4 and IO1–IO3 ride on the skeleton:
#: ``straight`` (default, :func:`straight_abdominal_wall`) or ``myotorso`` (each point
#: fixed where it is in the neutral pose on the body :func:`abdomen_body` assigns).
ABDOMINAL_WALLS = ("straight", "myotorso")


def muscle_group(pair_name: str) -> str:
    """Dissertation group (:data:`GROUP_RULES`) of a MyoTorso pair name, e.g. ``IL_R7`` → ES."""
    for pattern, group in GROUP_RULES:
        if re.search(pattern, pair_name):
            return group
    raise InputError(f"MyoTorso muscle {pair_name!r} matches no muscle group",
                     source=_SOURCE)


def abdomen_body(bodies: list[str | None], name: str = "") -> str:
    """Skeletal body for the ``Abdomen`` (aponeurosis) points of one muscle.

    Rule (anatomy, Standring 2008, *Gray's Anatomy* 40th ed., anterior abdominal wall):
    the external oblique arises from the outer surfaces of ribs 5–12 and its aponeurosis
    ends on the linea alba, the pubic crest and tubercle and, via the inguinal ligament,
    the anterior superior iliac spine — the **pelvis**; the internal oblique arises from
    the iliac crest and its aponeurosis ends on the linea alba and the cartilages of ribs
    7–9 — the **rib cage**. So an aponeurosis point is carried by the skeletal body at the
    other end of the wall from the muscle's bony attachment: pelvis if the bony end is on
    the thorax, thorax if it is on the pelvis. A nearest-body or level rule would fail
    here: EO1's aponeurosis point is at the level of L1 and anterior, nearest the rib
    cage, and would leave EO1 with both ends on the thorax.

    Parameters
    ----------
    bodies : list of str or None
        Mapped body of each path point, ``None`` for the Abdomen points.
    name : str
        The muscle, for error messages.
    """
    bony = {b for b in bodies if b is not None}
    if bony == {"thorax"}:
        return "pelvis"
    if bony == {"pelvis"}:
        return "thorax"
    raise InputError(f"muscle {name!r} has aponeurosis points and bony attachments on "
                     f"{sorted(bony)}; the Abdomen rule needs exactly one of thorax/pelvis",
                     source=_SOURCE)


def straight_abdominal_wall(muscles) -> tuple:
    """The oblique fibres with aponeurosis points as straight rib-cage-to-pelvis lines.

    Why. MyoTorso hangs the aponeurosis on a 10 g ``Abdomen`` body that its coupling
    constraint moves with the lumbar spine; the planar model has no such body, and fixing
    each aponeurosis point on one skeletal body (:func:`abdomen_body`) makes it a
    *skyhook*: EO1–EO4's points stay on the pelvis 7–14 cm above S1, so when the thorax
    flexes the rib end swings below them and EO1's moment arm about L5/S1 turns from
    flexor (−11 cm) to extensor (+14 cm at 60° flexion); IO1–IO3's points, fixed to the
    thorax below their iliac origin, flip the same way and shorten by 50–95 %.

    Rule. Each aponeurosis point is replaced by the rectus abdominis attachment on the
    same body: on the pelvis, RA's pubic site (``rect_abd-P1``, pubic crest); on the
    thorax, RA's costal site (``rect_abd-P2``, xiphoid and cartilages of ribs 5–7). The
    aponeuroses of both obliques end in the rectus sheath and linea alba, which runs
    between these two attachments; the external oblique's also on the pubic crest and
    tubercle, the internal oblique's on the cartilages of ribs 7–9 (Standring 2008,
    *Gray's Anatomy* 40th ed., anterior abdominal wall). Every oblique then runs straight
    from its rib or iliac-crest site (MyoTorso) to an end of the linea alba on the other
    body: both of its points ride on the bodies they belong to, as RA's do, and a line
    anterior to the spine stays anterior as the trunk flexes (tested over all five
    subjects' cycles). ASSUMPTION: the linea alba's ends stand in for the aponeurosis
    insertions of the anterior fibres; lines of action of abdominal muscles in CT-based
    models (McGill 1996; Stokes & Gardner-Morse 1999) are also straight, rib cage or
    iliac crest to pelvis or rib cage. Points on bony bodies and the PCSAs are
    MyoTorso's; ``sagittal_fraction`` keeps the 3-D path's value.
    """
    ra = next((m for m in muscles if m.group == "RA"), None)
    if ra is None:
        raise InputError("the model has no rectus abdominis to anchor the abdominal wall",
                         source=_SOURCE)
    anchor = {b: (g, loc) for b, g, loc in zip(ra.bodies, ra.global_yz_m, ra.local_yz_m)}
    out = []
    for m in muscles:
        if ABDOMEN_BODY not in m.source_bodies:
            out.append(m)
            continue
        glob, local = m.global_yz_m.copy(), m.local_yz_m.copy()
        for i, (src, body) in enumerate(zip(m.source_bodies, m.bodies)):
            if src == ABDOMEN_BODY:
                glob[i], local[i] = anchor[body]
        for arr in (glob, local):
            arr.setflags(write=False)
        out.append(dataclasses.replace(m, global_yz_m=glob, local_yz_m=local))
    return tuple(out)


@dataclass(frozen=True)
class MyoTorsoMuscle:
    """One bilateral MyoTorso fascicle pair in the sagittal plane (neutral pose).

    Attributes
    ----------
    name : str
        Pair name (actuator name without ``_r``/``_l``).
    group : str
        Dissertation group (:func:`muscle_group`).
    actuators : tuple of str
        The right and left MyoTorso actuators merged.
    sites : tuple of str
        Sites of the right-side tendon, in path order.
    source_bodies : tuple of str
        MyoTorso body of each site (``sacrum``, ``lumbar5``, …, ``torso``, ``Abdomen``).
    bodies : tuple of str
        Body of each path point (planar-model names).
    global_yz_m : ndarray, shape (k, 2)
        Neutral-pose (y, z) in the sacrum frame, mean of both sides.
    local_yz_m : ndarray, shape (k, 2)
        The same point in its body's frame (origin at the lower end plate), m.
    f_max_N : float
        Sum of both sides' maximal isometric forces.
    pcsa_m2 : float
        f_max_N / :data:`SPECIFIC_TENSION_PA` (both sides).
    sagittal_fraction : float
        Sagittal over 3-D length of the site path in the neutral pose (≈ the cosine of the
        fibres' angle to the sagittal plane): 0.6–0.8 for the anterior oblique fibres
        (EO1–EO4, IO1–IO3), ≥ 0.89 for the others. The planar model applies the full
        bilateral tension along the projected path, which overstates the sagittal force of
        oblique fibres by 1 / sagittal_fraction; see
        :func:`trunkdyn.model.muscles.myotorso_muscles` (``project_force``).
    """

    name: str
    group: str
    actuators: tuple[str, str]
    sites: tuple[str, ...]
    source_bodies: tuple[str, ...]
    bodies: tuple[str, ...]
    global_yz_m: np.ndarray
    local_yz_m: np.ndarray
    f_max_N: float
    pcsa_m2: float
    sagittal_fraction: float


@dataclass(frozen=True)
class MyoTorsoReference:
    """MyoTorso reduced to the planar model: frames, heights and muscle pairs.

    ``height`` and ``disc_height`` have the meaning and order of
    :class:`~.anthropometry.Subject` (thorax first), so a reference can stand in for a
    subject in :func:`trunkdyn.model.muscles.standing_points`.

    Attributes
    ----------
    disc_centre_m : dict
        Disc name (:data:`~.anthropometry.DISCS`) → neutral (y, z) of its centre, m.
    origin_m : dict
        Body name (thorax … L5, pelvis) → neutral (y, z) of its frame origin, m.
    height : ndarray, shape (6,)
        MyoTorso body heights, m (thorax, L1 … L5).
    disc_height : ndarray, shape (6,)
        Standing disc mid-heights used for the frames, m (disc below each body).
    lumbar_length_m : float
        S1 upper end plate to L1 upper end plate, vertical, m.
    thorax_top_m : float
        z of the top of the T1 mesh, m.
    muscles : tuple of MyoTorsoMuscle
        The 105 bilateral pairs, in MyoTorso's actuator order.
    max_side_asymmetry_m : float
        Largest right–left difference of a projected point, m.
    max_wrap_excess_m : float
        Largest excess of MyoTorso's tendon length over the 3-D site path, m.
    versions : dict
        ``myo-sim`` and ``mujoco`` versions the extraction was made with.
    """

    disc_centre_m: dict
    origin_m: dict
    height: np.ndarray
    disc_height: np.ndarray
    lumbar_length_m: float
    thorax_top_m: float
    muscles: tuple[MyoTorsoMuscle, ...]
    max_side_asymmetry_m: float
    max_wrap_excess_m: float
    versions: dict


def load_model():
    """Compile MyoTorso (``myo_sim.load_model("myotorso")``); imports mujoco lazily."""
    try:
        import myo_sim
    except ImportError as exc:  # pragma: no cover - environment problem
        raise InputError(f"the myo-sim package is not installed ({exc})",
                         source=_SOURCE) from None
    return myo_sim.load_model("myotorso")


def _neutral_data(model):
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_forward(model, data)
    return data


def _sacrum_frame(model, data):
    """Function mapping world points (…, 3) to sacrum-frame points (…, 3)."""
    import mujoco

    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "sacrum")
    if bid < 0:
        raise InputError("the model has no 'sacrum' body", source=_SOURCE)
    rot = data.xmat[bid].reshape(3, 3).copy()
    pos = data.xpos[bid].copy()
    return lambda p: (np.asarray(p) - pos) @ rot


def _sagittal(p3) -> np.ndarray:
    """(y anterior, z up) from sacrum-frame (x anterior, y up, z right) coordinates."""
    p3 = np.asarray(p3, dtype=float)
    return p3[..., :2].copy()


def _disc_centres(model, data, to_sacrum) -> dict[str, np.ndarray]:
    """Neutral (y, z) of the six disc centres (module docstring, item 3)."""
    import mujoco

    centres = {}
    for body, disc in zip(BODIES[1:], DISCS[1:]):          # L1 … L5 ↔ L1-L2 … L5-S1
        mj_name = next(k for k, v in BODY_MAP.items() if v == body)
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, mj_name)
        centres[disc] = _sagittal(to_sacrum(data.xpos[bid]))
    centres["T12-L1"] = 2.0 * centres["L1-L2"] - centres["L2-L3"]
    return {d: centres[d] for d in DISCS}


def _thorax_top(model, data, to_sacrum) -> float:
    """Highest point of the T1 vertebra mesh (geom on ``torso`` with mesh ``*thoracic1_s``)."""
    import mujoco

    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        mesh = model.mesh(model.geom_dataid[g]).name
        if mesh.endswith("thoracic1_s"):
            mid = model.geom_dataid[g]
            a, n = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
            verts = model.mesh_vert[a:a + n]
            world = data.geom_xpos[g] + verts @ data.geom_xmat[g].reshape(3, 3).T
            return float(to_sacrum(world)[:, 1].max())
    raise InputError("the model has no T1 mesh ('thoracic1_s')", source=_SOURCE)


def _frames(centres: dict[str, np.ndarray], thorax_top: float):
    """Origins, heights and lumbar length of the planar bodies (docstring items 4–5)."""
    d = np.array([DISC_STANDING_HEIGHT_M[k] for k in DISCS])
    up = np.array([0.0, 1.0])
    origin = {b: centres[k] + 0.5 * dk * up for b, k, dk in zip(BODIES, DISCS, d)}
    origin["pelvis"] = centres["L5-S1"] - 0.5 * d[-1] * up
    height = np.empty(len(BODIES))
    height[0] = thorax_top - origin["thorax"][1]
    for i in range(1, len(BODIES)):                     # body i between disc i-1 (above) and i
        height[i] = (centres[DISCS[i - 1]][1] - centres[DISCS[i]][1]
                     - 0.5 * d[i - 1] - 0.5 * d[i])
    lumbar = (centres["T12-L1"][1] - 0.5 * d[0]) - origin["pelvis"][1]
    return origin, height, d, float(lumbar)


def _actuator_fmax(model, i: int) -> float:
    """Maximal isometric force of muscle actuator ``i`` (MuJoCo ``gainprm[2]``), N."""
    import mujoco

    if model.actuator_gaintype[i] != mujoco.mjtGain.mjGAIN_MUSCLE:
        raise InputError(f"actuator {model.actuator(i).name!r} is not a muscle",
                         source=_SOURCE)
    force = float(model.actuator_gainprm[i, 2])
    if force > 0:
        return force
    return float(model.actuator_gainprm[i, 3] / model.actuator_acc0[i])  # MuJoCo's auto rule


def _side_path(model, data, to_sacrum, i: int):
    """Sites, MyoTorso bodies, sagittal points (k, 2), wrap excess and 3-D site-path length
    of actuator ``i``'s tendon."""
    import mujoco

    if model.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_TENDON:
        raise InputError(f"actuator {model.actuator(i).name!r} does not pull on a tendon",
                         source=_SOURCE)
    t = model.actuator_trnid[i, 0]
    a, n = model.tendon_adr[t], model.tendon_num[t]
    site_ids = [model.wrap_objid[k] for k in range(a, a + n)
                if model.wrap_type[k] == mujoco.mjtWrap.mjWRAP_SITE]
    sites = tuple(model.site(s).name for s in site_ids)
    bodies = tuple(model.body(model.site_bodyid[s]).name for s in site_ids)
    p3 = to_sacrum(np.array([data.site_xpos[s] for s in site_ids]))
    length_3d = float(np.linalg.norm(np.diff(p3, axis=0), axis=1).sum())
    return sites, bodies, _sagittal(p3), float(data.ten_length[t]) - length_3d, length_3d


def _map_bodies(mj_bodies: tuple[str, ...], name: str) -> tuple[str, ...]:
    mapped: list[str | None] = []
    for b in mj_bodies:
        if b == ABDOMEN_BODY:
            mapped.append(None)
        elif b in BODY_MAP:
            mapped.append(BODY_MAP[b])
        else:
            raise InputError(f"muscle {name!r} has a site on body {b!r}, which the planar "
                             "model does not have", source=_SOURCE)
    if None in mapped:
        ab = abdomen_body(mapped, name)
        mapped = [ab if b is None else b for b in mapped]
    return tuple(mapped)  # type: ignore[arg-type]


def extract(model) -> MyoTorsoReference:
    """Reduce a compiled MyoTorso ``MjModel`` to the planar model (module docstring).

    Raises
    ------
    InputError
        If a muscle has no partner on the other side, the two sides differ in their
        path structure, a site is on an unknown body, or a pair spans a single body.
    """
    import mujoco

    data = _neutral_data(model)
    to_sacrum = _sacrum_frame(model, data)
    centres = _disc_centres(model, data, to_sacrum)
    top = _thorax_top(model, data, to_sacrum)
    origin, height, disc_h, lumbar = _frames(centres, top)

    names = [model.actuator(i).name for i in range(model.nu)]
    index = {n: i for i, n in enumerate(names)}
    muscles: list[MyoTorsoMuscle] = []
    asym, wrap = 0.0, 0.0
    for i, name in enumerate(names):
        if not name.endswith("_r"):
            if not name.endswith("_l"):
                raise InputError(f"actuator {name!r} has no side suffix _r/_l", source=_SOURCE)
            if name[:-2] + "_r" not in index:
                raise InputError(f"left muscle {name!r} has no right partner", source=_SOURCE)
            continue
        pair = name[:-2]
        j = index.get(pair + "_l")
        if j is None:
            raise InputError(f"right muscle {name!r} has no left partner", source=_SOURCE)
        s_r, b_r, p_r, w_r, l3_r = _side_path(model, data, to_sacrum, i)
        s_l, b_l, p_l, w_l, l3_l = _side_path(model, data, to_sacrum, j)
        if b_r != b_l and b_r == b_l[::-1]:             # path listed in reverse on one side
            p_l, s_l = p_l[::-1], s_l[::-1]
            b_l = b_l[::-1]
        if b_r != b_l:
            raise InputError(f"{pair}: right and left paths differ ({b_r} vs {b_l})",
                             source=_SOURCE)
        bodies = _map_bodies(b_r, pair)
        if len(set(bodies)) < 2:
            raise InputError(f"{pair}: every point is on {bodies[0]}", source=_SOURCE)
        asym = max(asym, float(np.abs(p_r - p_l).max()))
        wrap = max(wrap, w_r, w_l)
        glob = 0.5 * (p_r + p_l)
        frac = float(np.linalg.norm(np.diff(glob, axis=0), axis=1).sum()
                     / (0.5 * (l3_r + l3_l)))
        local = glob - np.array([origin[b] for b in bodies])
        f_max = _actuator_fmax(model, i) + _actuator_fmax(model, j)
        for arr in (glob, local):
            arr.setflags(write=False)
        muscles.append(MyoTorsoMuscle(
            name=pair, group=muscle_group(pair), actuators=(name, names[j]), sites=s_r,
            source_bodies=b_r, bodies=bodies, global_yz_m=glob, local_yz_m=local, f_max_N=f_max,
            pcsa_m2=f_max / SPECIFIC_TENSION_PA, sagittal_fraction=frac))

    try:
        import myo_sim
        myo_version = getattr(myo_sim, "__version__", "unknown")
    except ImportError:  # pragma: no cover
        myo_version = "unknown"
    return MyoTorsoReference(
        disc_centre_m=centres, origin_m=origin, height=height, disc_height=disc_h,
        lumbar_length_m=lumbar, thorax_top_m=top, muscles=tuple(muscles),
        max_side_asymmetry_m=asym, max_wrap_excess_m=wrap,
        versions={"myo-sim": myo_version, "mujoco": mujoco.__version__})


@functools.lru_cache(maxsize=1)
def reference() -> MyoTorsoReference:
    """The MyoTorso reduction of the installed ``myo-sim`` (compiled once, then cached)."""
    return extract(load_model())
