"""A model subject's problem assembled from the study's configuration (Chapters 5-6).

What every command, stage and notebook that solves or analyses a subject's cycle builds
first, in one place:

- :func:`cycle_kinematics`: the subject's drive, the per-step rotations of the six bodies,
  from an angle file or the subject's SYNTHETIC cycle (:mod:`trunkdyn.synth.cycles`);
- :func:`setup_for`: the subject's model (disc rest lengths at the chosen posture, the
  MyoTorso muscles, the options of ``model``); :func:`strength_setup` the same with the
  maximal force of some groups scaled (``model.strength``);
- :func:`problem_for`: the translated per-step problem with the bounds, cost and Ipopt
  tolerance of ``muscle_forces``;
- :func:`bound_caps` and :func:`passive_balance`: what the bounds let the L5-S1 disc carry,
  and which moments the tissues produce at peak flexion (why a cycle can be infeasible).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ..config import DEFAULTS, Config, Model, MuscleForces

__all__ = ["cycle_kinematics", "rest_posture", "rest_posture_attrs", "setup_for",
           "strength_setup", "problem_for", "bound_caps", "passive_balance"]


def cycle_kinematics(subject, n_steps: int = DEFAULTS.muscle_forces.n_steps, angles=None,
                     drive=None, load_kg: float = 0.0, load_from_s: float | None = None,
                     gravity: float = DEFAULTS.model.gravity_m_s2,
                     head_arms_kg: dict | None = None):
    """The per-step kinematics of a subject (a Table 6.1 number or a
    :class:`~trunkdyn.model.anthropometry.Subject`): from an angle file, a drive (a drive
    file or its Dataset: the movement on a moving pelvis, :func:`trunkdyn.model.motion.
    resample_drive`, with ``load_kg`` held in the hands from ``load_from_s``, and head and
    arms of masses ``head_arms_kg`` moving as the drive says, :func:`prescribed_head_arms`),
    or a Table 6.1 subject's SYNTHETIC cycle."""
    from ..errors import InputError
    from ..io.angles import read_angle_file
    from ..model import anthropometry as an
    from ..model import motion
    from ..synth.cycles import synthetic_cycle

    sid = an.preset_id(subject)
    if drive is not None:
        if angles is not None:
            raise InputError("give the movement as an angle file or as a drive, not both")
        if sid is not None:
            an.subject(sid)                              # unknown subject → InputError
        if isinstance(drive, (str, os.PathLike)):
            from ..io.drive import read_drive_file

            drive = read_drive_file(drive)
        kin = motion.resample_drive(drive, n_steps=n_steps, load_kg=load_kg,
                                    load_from_s=load_from_s, gravity=gravity,
                                    head_arms_kg=head_arms_kg)
        kin.attrs["synthetic"] = int(drive.attrs.get("synthetic", 0))
        return kin
    if head_arms_kg is not None:
        raise InputError("head and arms of prescribed motion need a drive with their "
                         "centres of mass, not an angle file or the SYNTHETIC cycle")
    if load_kg:
        raise InputError("a load in the hands needs a movement with the hands' position (a "
                         "drive, --drive), not an angle file or the SYNTHETIC cycle")
    if sid is None and angles is None:
        raise InputError("a subject given by its anthropometry has no SYNTHETIC cycle of its "
                         "own; give its measured angles (an angle file, --angles)")
    if sid is not None:
        an.subject(sid)                                  # unknown subject → InputError
    ds = synthetic_cycle(sid) if angles is None else read_angle_file(angles)
    kin = motion.resample_cycle(ds, n_steps=n_steps)
    kin.attrs["synthetic"] = int(ds.attrs.get("synthetic", 0))
    return kin


def prescribed_head_arms(subject, drive, sex: str = "male") -> dict | None:
    """The masses (kg) of head, upper arms, forearms and hands (both sides together) that a
    drive moves as bodies of prescribed motion, where it carries their centres of mass
    (:data:`trunkdyn.io.drive.SEGMENTS`), else None: fractions of the subject's body mass
    from the same table that places them (:data:`trunkdyn.topdown.SEGMENTS`, Dumas &
    Wojtusch 2018)."""
    from ..io.drive import SEGMENTS
    from ..model import anthropometry as an
    from ..topdown import SEGMENTS as TABLE

    if drive is None or not all(c in drive for cols in SEGMENTS.values() for c in cols):
        return None
    if sex not in TABLE:
        from ..errors import InputError

        raise InputError(f"sex must be male or female, got {sex!r}")
    s = subject if isinstance(subject, an.Subject) else an.subject(subject)
    mass = float(s.total_mass_kg)
    return {seg: (1 if seg == "head" else 2) * TABLE[sex][seg][0] * mass for seg in SEGMENTS}


def rest_posture(subject, model: Model = DEFAULTS.model, *, moving: bool = False) -> str:
    """The posture at which a subject's disc springs are unloaded, by ``model.rest_posture``
    (one rule for every subject): ``standing``, the subject's own standing posture, is the
    drive's reference (``upright``: its standing trial, else its first frame, where its
    angles are zero) for a movement on a moving pelvis (``moving``) and the cycle's first
    posture (``cycle_start``) on an angle file, a cycle that starts from the upright
    stance of Chapter 3's protocol; the other rules are returned as they are. ``subject``
    is accepted for the callers' symmetry (the rule does not depend on it)."""
    rule = model.rest_posture
    if rule == "standing":
        return "upright" if moving else "cycle_start"
    return rule


def rest_posture_attrs(subject, model: Model = DEFAULTS.model, *,
                       moving: bool = False) -> dict:
    """The attributes by which a result names its disc springs' rest posture: the rule
    (``rest_posture``, ``model.rest_posture``) and the posture it gives this movement
    (``rest_posture_at``, :func:`rest_posture`)."""
    return {"rest_posture": model.rest_posture,
            "rest_posture_at": rest_posture(subject, model, moving=moving)}


def setup_for(subject, model: Model = DEFAULTS.model, kin=None, *, cache: bool = True):
    """Model setup of a subject (a Table 6.1 number or a
    :class:`~trunkdyn.model.anthropometry.Subject`): disc rest lengths at the chosen posture
    (:func:`rest_posture`), muscles; with the fields of ``model.profile``
    (:meth:`trunkdyn.config.Model.resolved`).

    A pure function of the subject's row of Table 6.1 (or its numbers), ``model``, the
    kinematics' rotations (the rest posture may be the cycle's), MyoTorso's files and the
    package's model code,
    so it is kept in the machine's cache under a key of exactly those
    (:func:`trunkdyn.runtime.cache.cached_pickle`; ``cache=False`` always computes it)."""
    from importlib.metadata import version

    from ..errors import InputError
    from ..model.anthropometry import TABLE_6_1
    from ..runtime.cache import cached_pickle
    from .problem import problem_key_sources

    from ..model import anthropometry as an

    model = model.resolved()
    if not isinstance(subject, an.Subject):
        subject = an.subject(subject).id                  # unknown subject → InputError
    moving = kin is not None and "base" in kin
    posture = rest_posture(subject, model, moving=moving)
    if posture != "upright" and kin is None:
        raise InputError(f"the {posture} rest posture needs the kinematics")
    theta = None if kin is None else np.asarray(kin["theta"].values, float)
    start = None
    if kin is not None:            # the record's first posture (a closed cycle's last step)
        start = (np.asarray(kin["theta_start"].values, float) if "theta_start" in kin
                 else theta[-1])

    def build():
        return _setup(subject, model, theta, posture, start)

    if not cache:
        return build()
    versions = {lib: version(lib) for lib in ("numpy", "scipy", "sympy", "mujoco", "myo-sim")}
    who = int(subject) if isinstance(subject, int) else repr(subject.as_dict())
    versions["inputs"] = repr((who, model.model_dump_json(), posture,
                               None if theta is None else theta.tobytes().hex(),
                               None if start is None else start.tobytes().hex()))
    return cached_pickle("setup", build, [*problem_key_sources(), TABLE_6_1], versions)


def _setup(subject, model: Model, theta, posture: str, start=None):
    """:func:`setup_for`'s computation (``subject`` a Table 6.1 number or a Subject,
    ``model`` resolved, ``theta`` the rotations or None, ``posture`` of
    :func:`rest_posture`, ``start`` the record's first posture)."""
    from ..model import anthropometry as an
    from ..model import geometry as geo
    from ..model.muscles import myotorso_muscles
    from ..model.statics import rest_lengths
    from .formulation import make_setup

    s = subject if isinstance(subject, an.Subject) else an.subject(subject)
    if model.head_arms:                                   # option: de Leva (1996)
        s = an.with_head_arms(s)
    q0 = geo.standing_q(s.disc_height)
    if posture != "upright":
        # cycle_start: the record's first posture; mean: the cycle's mean posture
        q0[0::3] = start if posture == "cycle_start" else theta.mean(0)
    rest = rest_lengths(s, model.discs, model.gravity_m_s2, q_standing=q0)
    muscles = myotorso_muscles(s, project_force=model.project_oblique_force,
                               abdominal_wall=model.abdominal_wall)
    return make_setup(s, muscles, hill=model.hill, props=model.discs,
                      gravity=model.gravity_m_s2, rest=rest,
                      passive_tissues=model.passive_tissues,
                      passive_ligaments=model.passive_ligaments,
                      sacral_slope_deg=model.sacral_slope_deg)


def strength_setup(setup, strength=DEFAULTS.model.strength):
    """A copy of a :class:`~trunkdyn.optimize.formulation.Setup` whose maximal forces are
    scaled by ``strength`` (muscle masses, hence eq. 5.18's weights, unchanged)."""
    from ..model.fatigue import scaled_max_force

    f = scaled_max_force(setup.f_max_N, setup.muscles.groups, strength)
    return dataclasses.replace(setup, f_max_N=f)


def problem_for(setup, kin, muscle_forces: MuscleForces = DEFAULTS.muscle_forces, *,
                reserves: bool | None = None):
    """The translated per-step problem of a setup (:func:`setup_for`) for the kinematics
    ``kin``, with the bounds, cost, reserves and Ipopt tolerance of ``muscle_forces``; on a
    moving pelvis where ``kin`` carries its motion (``base``, :func:`trunkdyn.model.motion.
    resample_drive`); ``reserves`` (default ``muscle_forces.reserves``): a reserve torque at
    each disc."""
    from . import schemes as sc

    over = {} if reserves is None else {"reserves": bool(reserves)}
    return muscle_forces.feed(sc.step_problem, setup, dt=float(kin.attrs["step_s"]),
                              moving_base="base" in kin, **over)


def bound_caps(subject: int, config: Config = DEFAULTS, bound_set: str | None = None) -> dict:
    """What the translation bounds allow the L5–S1 disc's axial spring to carry, N and N/s.

    The axial deformation is l_y ≈ z at small L5 angles (eq. 5.5), so z ≥ z_lo caps the
    spring's compression at k_axial (l_yr − z_lo) and |ż| ≤ v caps its rate at k_axial v
    (the damper adds c_axial v). ``bound_set`` defaults to ``muscle_forces.bound_set``.
    """
    from ..config import RELAXED_BOUNDS, Bounds

    mf = config.muscle_forces
    which = bound_set or mf.bound_set
    bounds = Bounds(**RELAXED_BOUNDS) if which == "relaxed" else mf.bounds
    setup = setup_for(subject, config.model, cycle_kinematics(subject, mf.n_steps))
    k, c = config.model.discs.k_axial_N_m, config.model.discs.c_axial_N_s_m
    rest = float(setup.rest[-1][1])
    z_lo = 1e-3 * bounds.z_mm_lower[-1]
    v = 1e-3 * bounds.vz_mm_s_upper[-1]
    return {"subject": subject, "bound_set": which, "rest_axial_mm": 1e3 * rest,
            "z_lower_mm": 1e3 * z_lo, "k_axial_N_mm": k / 1e3,
            "compression_cap_N": k * (rest - z_lo), "vz_upper_mm_s": 1e3 * v,
            "rate_cap_N_s": k * v, "damper_N": c * v}


def passive_balance(subject: int, config: Config = DEFAULTS) -> dict:
    """Static moments about every level at peak flexion with the passive tissues on,
    N·m (extension positive), per level of :data:`~trunkdyn.model.anthropometry.DISCS`.

    At the posture of largest thorax flexion (translations at their standing values,
    rates zero): the moment of gravity about each level (the demand, inertia left out),
    the discs' rotational springs, the ligaments, the muscles' passive tensions, and the
    largest flexion moment the muscles can add (every pair with a flexor moment arm at
    full activation, eq. 5.10's g⁺ at the posture). ``excess`` = disc + ligaments +
    passive muscle − gravity: where it is larger than the flexor capacity, no activation
    balances the level and the cycle cannot be solved.
    """
    from ..model import actuation as act
    from ..model import discs as dk
    from ..model import geometry as geo
    from ..model import moments as mo
    from ..model import passive as pa
    from ..model.anthropometry import DISCS

    model = config.model.updated({"passive_tissues": True}, where="model")
    kin = cycle_kinematics(subject, config.muscle_forces.n_steps)
    th = np.asarray(kin["theta"].values, float)
    t = mo.peak_flexion_step(th)
    setup = setup_for(subject, model, kin)
    s, mus = setup.subject, setup.muscles
    h = s.height
    q = geo.standing_q(s.disc_height)
    q[0::3] = th[t]
    length = np.array([act.path_length(act.path_points(q, h, b, p))
                       for b, p in zip(mus.point_body, mus.point_local)])
    arms = mo.moment_arm_table(mus, h, q)
    passive = pa.passive_tension(setup.f_max_N, length, setup.rest_length_m) @ arms
    g = act.tension_factor(length / setup.rest_length_m - 1.0, 0.0, setup.hill)
    flex = np.sum(np.clip(arms, None, 0.0) * (setup.f_max_N * g)[:, None], axis=0)
    lig = np.zeros(len(DISCS))
    if setup.ligaments is not None:
        paths = setup.ligaments
        lig = sum(pa.ligament_tension(
            act.path_length(act.path_points(q, h, b, p)), paths.rest_length_m[j],
            paths.stiffness_N_m) * mo.level_moment_arms(q, h, b, p)
            for j, (b, p) in enumerate(zip(paths.point_body, paths.point_local)))
    com = geo.centres_of_mass(q, h, s.com)
    o = geo.origins(q, h)
    gravity = np.array([sum(s.mass[b] * setup.gravity * (com[b][0] - o[j][0])
                            for b in range(j + 1)) for j in range(len(DISCS))])
    defs = dk.deformations(q)
    disc = np.array([setup.props.k_rot_N_m_rad * (defs[j][2] - setup.rest[j][2])
                     for j in range(len(DISCS))])
    out = {"gravity": gravity, "disc": disc, "ligaments": np.asarray(lig, float),
           "passive_muscle": passive, "flexor_capacity": flex}
    out["excess"] = out["disc"] + out["ligaments"] + out["passive_muscle"] - gravity
    return {"subject": subject, "step": t, "thorax_deg": float(np.rad2deg(th[t, 0])),
            "level_flexion_deg": dict(zip(DISCS, np.rad2deg(
                th[t] - np.append(th[t, 1:], 0.0)).tolist())),
            **{k: dict(zip(DISCS, v.tolist())) for k, v in out.items()}}
