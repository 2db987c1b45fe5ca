"""Kinematic input of the trunk model: measured angles → the six bodies' θ, θ̇, θ̈ (Ch. 5).

The experiment gives two sagittal angles over time (Chapter 5, "Kinematics"): the trunk
(thorax) angle and the lumbar angle. This module

1. takes them as read and validated from an angle file (:mod:`trunkdyn.io.angles`),
2. distributes the lumbar angle over the five lumbar vertebrae (eq. 5.1,
   :func:`vertebral_angles`),
3. differentiates by central differences (eq. 5.2, :func:`derivatives`), and
4. samples one flexion–extension cycle at the time steps of the per-step optimisation
   (:func:`resample_cycle`).

Eq. 5.1 and Appendix B
----------------------
Eq. 5.1 reads ``θ_i = x_i · LA`` with the shares :data:`LUMBAR_SHARE` of McGill and Norman
(1986): x_i is the part of the lumbar flexion that happens at the i-th joint. Appendix B
("Matlab code for simulation study") implements it cumulatively, from the pelvis up::

    T5 = 0*pi/180 + 0.236*A1;  T4 = 0.29*A1 + T5;  T3 = 0.21*A1 + T4;
    T2 = 0.132*A1 + T3;        T1 = 0.132*A1 + T2;  Tt = A2;  % thorax angle

so the model's angle of a body is its *global* sagittal angle (relative to the fixed
pelvis, as Chapter 5 says after eq. 5.2), the sum of the shares of the joints below it:
L5 0.236·LA, L4 0.526·LA, L3 0.736·LA, L2 0.868·LA, L1 1.000·LA (the shares sum to 1, so
L1 turns by the whole lumbar angle), and the thorax turns by the trunk angle A2. The
inter-vertebral rotations ``T5 − 0, T4 − T5, …`` of the disc energies (Appendix B, VKT)
are the eq. 5.1 shares. This module follows Appendix B.

Eq. 5.2 and Appendix B
----------------------
Eq. 5.2 is the compact central stencil, velocity ``(θ_{j+1} − θ_{j−1}) / 2Δt`` and
acceleration ``(θ_{j+1} − 2θ_j + θ_{j−1}) / Δt²``. Appendix B's loops use a forward
difference at the first sample and never compute the last sample(s); its acceleration is
the central difference *of the velocity*, the wide stencil
``(θ_{j+2} − 2θ_j + θ_{j−2}) / 4Δt²``, and at the first sample
``(θ_2 − 2θ_1 + θ_0) / 2Δt²``, half the second difference (and the second sample's
acceleration uses the forward-difference velocity of the first). :func:`derivatives` uses
eq. 5.2 by default and reproduces the Matlab loops with ``scheme="appendix_b"``.

Time steps
----------
Appendix B samples at 150 Hz (``T = 1/150:1/150:2+2/150``), so one 2-s cycle has 300
samples, and the optimisation uses "time steps at increment of 5" samples: Δt = 1/30 s,
60 steps per cycle, the step updates using ``1/60 = Δt/2`` and ``(1/30)^2/4 = Δt²/4``.
Step k (k = 1 … 60) is at ``t0 + k·Δt`` — sample 5k of Appendix B, whose first sample is
at 1/150 s — and step 60 closes the cycle.

Units are SI inside the library: radians, seconds.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr
from scipy.interpolate import CubicSpline

from ..config import DEFAULTS
from ..errors import InputError
from .anthropometry import BODIES
from .geometry import rotate

__all__ = [
    "LUMBAR_SHARE", "BODIES", "CUMULATIVE_SHARE", "SAMPLES_PER_STEP", "CYCLE_S",
    "vertebral_angles", "derivatives", "resample_cycle",
]

#: Share x_i of the lumbar angle taken by the joint below each lumbar vertebra (eq. 5.1:
#: 0.132 to L1 and L2, 0.210 to L3, 0.290 to L4, 0.236 to L5; McGill and Norman 1986).
LUMBAR_SHARE: dict[str, float] = {"L5": 0.236, "L4": 0.290, "L3": 0.210, "L2": 0.132,
                                  "L1": 0.132}

#: Global angle of each lumbar vertebra as a fraction of the lumbar angle: the cumulative
#: sum of :data:`LUMBAR_SHARE` from the pelvis up (Appendix B, ``T4 = 0.29*A1 + T5`` …).
CUMULATIVE_SHARE: dict[str, float] = {
    name: float(sum(LUMBAR_SHARE[b] for b in ("L5", "L4", "L3", "L2", "L1")[:k + 1]))
    for k, name in enumerate(("L5", "L4", "L3", "L2", "L1"))
}

#: Appendix B: 150 Hz samples, "time steps at increment of 5" samples.
SAMPLES_PER_STEP = 5
#: Chapter 6: "1 cycle (1 flexion and extension movement) per 2 seconds".
CYCLE_S = 2.0

#: (n_bodies, 2) map from (trunk, lumbar) angle to the global angles of :data:`BODIES`.
_BODY_MAP = np.array([[1.0, 0.0]] + [[0.0, CUMULATIVE_SHARE[b]] for b in BODIES[1:]])


# --------------------------------------------------------------------------- eq. 5.1

def vertebral_angles(trunk_rad, lumbar_rad) -> np.ndarray:
    """Global sagittal angles of the six bodies (eq. 5.1, cumulative as in Appendix B).

    Parameters
    ----------
    trunk_rad, lumbar_rad : array_like, shape (n_time,) or scalar
        Trunk (thorax) angle A2 and lumbar angle LA (A1 of Appendix B), radians.

    Returns
    -------
    ndarray, shape (n_time, 6)
        Angles of :data:`BODIES` ("thorax", "L1", …, "L5") relative to the pelvis,
        radians: thorax = trunk angle, L_i = :data:`CUMULATIVE_SHARE` [L_i] · LA.
        Linear, so velocities and accelerations map the same way.
    """
    trunk, lumbar = np.broadcast_arrays(np.atleast_1d(np.asarray(trunk_rad, float)),
                                        np.atleast_1d(np.asarray(lumbar_rad, float)))
    return np.stack([trunk, lumbar], axis=-1) @ _BODY_MAP.T


# --------------------------------------------------------------------------- eq. 5.2

def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"time step must be positive and finite, got {dt!r}")
    return dt


def derivatives(angles, dt: float, *, periodic: bool = False,
                scheme: str = "eq5.2") -> tuple[np.ndarray, np.ndarray]:
    """Angular velocity and acceleration by the central differences of eq. 5.2.

    Parameters
    ----------
    angles : array_like, shape (n_time, ...)
        Uniformly sampled angles, time along axis 0 (radians).
    dt : float
        Sampling interval Δt, s.
    periodic : bool
        The samples are one closed cycle (sample ``n`` would equal sample 0): central
        differences everywhere, wrapping around. ``scheme`` is then ignored.
    scheme : {"eq5.2", "appendix_b"}
        Open records only. ``"eq5.2"``: eq. 5.2 at interior samples; at the first sample
        Appendix B's forward difference ``(θ_1 − θ_0)/Δt`` for the velocity and the
        second difference of the first three samples, ``(θ_2 − 2θ_1 + θ_0)/Δt²``, for the
        acceleration; at the last sample the mirror images (backward difference, second
        difference of the last three). ``"appendix_b"``: the Matlab loops literally
        (see the module docstring); the samples they leave uncomputed — the last one of
        the velocity, the last two of the acceleration — are NaN.

    Returns
    -------
    velocity, acceleration : ndarray, same shape as ``angles``
        rad/s and rad/s².
    """
    th = np.asarray(angles, dtype=float)
    dt = _check_dt(dt)
    n = th.shape[0] if th.ndim else 0
    if n < 3:
        raise InputError(f"finite differences need at least 3 samples, got {n}")
    if periodic:
        nxt, prv = np.roll(th, -1, axis=0), np.roll(th, 1, axis=0)
        return (nxt - prv) / (2 * dt), (nxt - 2 * th + prv) / dt ** 2
    if scheme == "eq5.2":
        vel = np.empty_like(th)
        acc = np.empty_like(th)
        vel[1:-1] = (th[2:] - th[:-2]) / (2 * dt)
        acc[1:-1] = (th[2:] - 2 * th[1:-1] + th[:-2]) / dt ** 2
        vel[0] = (th[1] - th[0]) / dt
        vel[-1] = (th[-1] - th[-2]) / dt
        acc[0] = acc[1]
        acc[-1] = acc[-2]
        return vel, acc
    if scheme == "appendix_b":
        vel = np.full_like(th, np.nan)
        acc = np.full_like(th, np.nan)
        vel[0] = (th[1] - th[0]) / dt                   # i == 1
        vel[1:-1] = (th[2:] - th[:-2]) / 2 / dt         # i = 2 … n−1
        acc[0] = (vel[1] - vel[0]) / dt
        acc[1:-2] = (vel[2:-1] - vel[:-3]) / 2 / dt
        return vel, acc
    raise InputError(f"unknown difference scheme {scheme!r}; use 'eq5.2' or 'appendix_b'")


# --------------------------------------------------------------------------- datasets

# --------------------------------------------------------------------------- time steps

def _sampling(ds: xr.Dataset) -> tuple[np.ndarray, float]:
    t = np.asarray(ds["time"].values, float)
    if t.size < 4:
        raise InputError(f"a cycle needs at least 4 samples, got {t.size}",
                         source=ds.attrs.get("source") or None)
    return t, float(np.median(np.diff(t)))


def resample_cycle(ds: xr.Dataset, n_steps: int = DEFAULTS.muscle_forces.n_steps, *,
                   periodic: bool | None = None, method: str = "spline") -> xr.Dataset:
    """Angles, velocities and accelerations of the six bodies at the optimiser's steps.

    The record is one flexion–extension cycle. Its duration ``P`` is ``n·Δt`` for a
    closed cycle (``n`` samples, sample ``n`` ≡ sample 0) and ``t[-1] − t[0]`` otherwise;
    step ``k = 1 … n_steps`` is at ``t[0] + k·P/n_steps`` (Appendix B: 60 steps of 1/30 s,
    every 5th sample at 150 Hz; see the module docstring).

    Parameters
    ----------
    ds : xarray.Dataset
        As returned by :func:`trunkdyn.io.angles.read_angle_file` (uniform ``time``, angles
        in rad).
    n_steps : int
        Steps per cycle (60 in the dissertation).
    periodic : bool, optional
        Treat the record as a closed cycle. Default: ``ds.attrs["periodic"]`` (0 if
        absent).
    method : {"spline", "finite_difference"}
        ``"spline"``: a cubic spline through the trunk and lumbar samples (periodic
        boundary conditions for a closed cycle, not-a-knot otherwise), differentiated
        analytically. ``"finite_difference"``: eq. 5.2 at the samples (:func:`derivatives`,
        periodic for a closed cycle), each of θ, θ̇, θ̈ then interpolated by a cubic spline;
        when the steps fall on samples (150 Hz, 60 steps per 2 s) these are the eq. 5.2
        values themselves, as in Appendix B.

    Returns
    -------
    xarray.Dataset
        Dimensions ``time`` (n_steps; coordinate in s, plus coordinate ``step`` = k) and
        ``body`` (:data:`BODIES`); variables ``theta`` (rad), ``theta_dot`` (rad/s) and
        ``theta_ddot`` (rad/s²), global sagittal angles of eq. 5.1 (cumulative), and for an
        open record ``theta_start`` (rad, per body), its first sample's (a closed cycle's
        last step is its start). Attrs:
        ``step_s`` (the step Δt, s), ``n_steps``, ``periodic``, ``method``, and
        ``source``/``synthetic``/``note`` from ``ds``. For a per-step optimiser:
        ``out.theta.isel(time=k - 1).values`` is the 6-vector of step k.
    """
    n_steps = int(n_steps)
    if n_steps < 1:
        raise InputError(f"n_steps must be at least 1, got {n_steps}")
    if periodic is None:
        periodic = bool(int(ds.attrs.get("periodic", 0)))
    t, h = _sampling(ds)
    y = np.stack([np.asarray(ds["trunk_angle"].values, float),
                  np.asarray(ds["lumbar_angle"].values, float)], axis=-1)
    if periodic:
        period = t.size * h
        knots = np.append(t, t[0] + period)
        close = lambda a: np.concatenate([a, a[:1]], axis=0)  # noqa: E731
        bc = "periodic"
    else:
        period = float(t[-1] - t[0])
        knots = t
        close = lambda a: a  # noqa: E731
        bc = "not-a-knot"
    step_s = period / n_steps
    steps = np.arange(1, n_steps + 1)
    times = t[0] + steps * step_s
    if method == "spline":
        spl = CubicSpline(knots, close(y), axis=0, bc_type=bc)
        parts = [spl(times), spl(times, 1), spl(times, 2)]
    elif method == "finite_difference":
        vel, acc = derivatives(y, h, periodic=periodic)
        parts = [CubicSpline(knots, close(a), axis=0, bc_type=bc)(times) for a in (y, vel, acc)]
    else:
        raise InputError(f"unknown method {method!r}; use 'spline' or 'finite_difference'")
    theta, theta_dot, theta_ddot = (vertebral_angles(p[:, 0], p[:, 1]) for p in parts)
    dims = ("time", "body")
    attrs = {k: ds.attrs[k] for k in ("source", "synthetic", "note", "subject")
             if k in ds.attrs}
    attrs.update(step_s=step_s, n_steps=n_steps, periodic=int(periodic), method=method)
    extra = {}
    if not periodic:               # an open record's first posture is not one of its steps
        extra["theta_start"] = ("body", vertebral_angles(y[:1, 0], y[:1, 1])[0],
                                {"units": "rad", "long_name": "global sagittal angle at the "
                                                              "record's first sample"})
    return xr.Dataset(
        {
            **extra,
            "theta": (dims, theta, {"units": "rad", "long_name": "global sagittal angle"}),
            "theta_dot": (dims, theta_dot, {"units": "rad/s",
                                            "long_name": "angular velocity"}),
            "theta_ddot": (dims, theta_ddot, {"units": "rad/s^2",
                                              "long_name": "angular acceleration"}),
        },
        coords={"time": ("time", times, {"units": "s"}), "step": ("time", steps),
                "body": ("body", list(BODIES))},
        attrs=attrs,
    )


def resample_drive(ds: xr.Dataset, n_steps: int = DEFAULTS.muscle_forces.n_steps, *,
                   method: str = "spline", load_kg: float = 0.0,
                   load_from_s: float | None = None,
                   gravity: float = DEFAULTS.model.gravity_m_s2,
                   head_arms_kg: dict | None = None) -> xr.Dataset:
    """The kinematics of a movement on a moving pelvis at the optimiser's steps.

    :func:`resample_cycle` of the drive's trunk and lumbar angles (an open record: a
    movement, not a closed cycle), with the pelvis's motion at the same steps as the
    variable ``base`` (dimension ``pelvis_dof``, :data:`trunkdyn.model.eom.BASE_NAMES`):
    its tilt φ, φ̇, φ̈ and the lab acceleration of the lumbar joint centre forwards and
    upwards, from not-a-knot cubic splines through the drive's ``pelvis_angle``,
    ``pelvis_y`` and ``pelvis_z`` (differentiated analytically, as the angles are).

    Parameters
    ----------
    ds : xarray.Dataset
        A drive (:func:`trunkdyn.io.drive.read_drive_file`, :mod:`trunkdyn.drive`).
    n_steps : int
        Steps over the movement.
    method : {"spline", "finite_difference"}
        For the angles, as :func:`resample_cycle`.
    load_kg : float
        Mass held in the hands: with it, the variable ``hand_load`` (dimension ``hand_dof``:
        p_y, p_z, F_y, F_z) holds the hands' point and the load's force on them in the
        pelvis frame at each step, F = m (g − a_hands) turned into it (the hands' lab
        acceleration from a spline through the drive's hand positions). Needs the drive's
        hand columns.
    load_from_s : float, optional
        Time (s, the drive's clock) from which the hands hold the load: at the steps before
        it its force is zero (a box still on the floor). None: the whole movement.
    gravity : float
        m/s², for the load's and the bodies' weights.
    head_arms_kg : dict, optional
        Masses (kg) of the bodies of prescribed motion whose centres of mass the drive
        carries (:data:`trunkdyn.io.drive.SEGMENTS`: head, upper arms, forearms, hands, both
        sides together). Each presses on the thorax with m (g − a) at its centre of mass
        (its lab acceleration from a spline, as the hands'; rotational inertia left out, as
        in :mod:`trunkdyn.topdown`), the shoulders and neck passing it on as rigid links at
        the instant. With them the variable ``thorax_load`` (``hand_dof``) holds the force
        of these bodies and of the load together, at a point on its line of action (the
        one nearest their weighted centre): a rigid thorax takes the same wrench from it
        (:func:`trunkdyn.optimize.formulation.hand_wrench`). None: the drive's centres are
        not used (the thorax carries head and arms itself, ``model.head_arms``, or not).
    """
    from .eom import BASE_NAMES

    kin = resample_cycle(ds, n_steps, periodic=False, method=method)
    t = np.asarray(ds["time"].values, float)
    times = kin["time"].values
    phi = CubicSpline(t, np.asarray(ds["pelvis_angle"].values, float))
    pos = CubicSpline(t, np.stack([ds["pelvis_y"].values, ds["pelvis_z"].values], -1), axis=0)
    base = np.column_stack([phi(times), phi(times, 1), phi(times, 2), pos(times, 2)])
    kin["base"] = (("time", "pelvis_dof"), base,
                   {"long_name": "pelvis: forward tilt (rad), its rate (rad/s) and "
                                 "acceleration (rad/s^2), the lumbar joint centre's lab "
                                 "acceleration forwards and upwards (m/s^2)"})
    kin = kin.assign_coords(pelvis_dof=list(BASE_NAMES))
    kin.attrs["moving_pelvis"] = 1
    if not load_kg >= 0:
        raise InputError(f"the load in the hands must be a mass of 0 kg or more, got {load_kg!r}")
    if load_from_s is not None and not load_kg > 0:
        raise InputError(f"a time to take the load ({load_from_s:g} s) needs a load in the "
                         "hands (load_kg > 0)")
    if load_kg > 0:
        if "hand_y" not in ds:
            raise InputError(f"a load in the hands ({load_kg:g} kg) needs the hands' "
                             "position, and the drive has none (no hand_y, hand_z: its "
                             "recording has no finger or wrist markers)",
                             source=ds.attrs.get("source") or None)
        hand = CubicSpline(t, np.stack([ds["hand_y"].values, ds["hand_z"].values], -1), axis=0)
        rel = hand(times) - pos(times)
        acc = hand(times, 2)
        force = load_kg * np.column_stack([-acc[:, 0], -gravity - acc[:, 1]])
        if load_from_s is not None:
            if not t[0] <= load_from_s <= t[-1]:
                raise InputError(f"the load is taken at {load_from_s!r} s, outside the "
                                 f"movement ({t[0]:g}-{t[-1]:g} s)",
                                 source=ds.attrs.get("source") or None)
            force[times < load_from_s] = 0.0
        back = -phi(times)
        in_pelvis = [np.column_stack(rotate(back, v.T)) for v in (rel, force)]
        kin["hand_load"] = (("time", "hand_dof"), np.hstack(in_pelvis),
                            {"long_name": "load held in the hands: its point (m) and its "
                                          "force on the hands (N), pelvis frame"})
        kin = kin.assign_coords(hand_dof=["p_y", "p_z", "F_y", "F_z"])
        kin.attrs["load_kg"] = float(load_kg)
        if load_from_s is not None:
            kin.attrs["load_from_s"] = float(load_from_s)
    if head_arms_kg is not None:
        kin = _with_prescribed_bodies(kin, ds, t, pos, phi, head_arms_kg, gravity)
    return kin


def _with_prescribed_bodies(kin, ds, t, pos, phi, masses: dict, gravity: float):
    """:func:`resample_drive`'s ``thorax_load``: the head and arms' forces m (g − a) at
    their centres and the load's (``hand_load``), as one force at a point of its line of
    action, pelvis frame."""
    from ..io.drive import SEGMENTS

    missing = [c for seg in masses for c in SEGMENTS[seg] if c not in ds]
    if missing:
        raise InputError(f"head and arms as bodies of prescribed motion need their centres "
                         f"of mass in the drive ({', '.join(missing)} missing: its recording "
                         f"lacks markers of trunkdyn.topdown.MARKERS)",
                         source=ds.attrs.get("source") or None)
    times = kin["time"].values
    back = -phi(times)
    points, forces, weights = [], [], []
    for seg, m in masses.items():
        cy, cz = SEGMENTS[seg]
        path = CubicSpline(t, np.stack([ds[cy].values, ds[cz].values], -1), axis=0)
        acc = path(times, 2)
        points.append(np.column_stack(rotate(back, (path(times) - pos(times)).T)))
        forces.append(np.column_stack(rotate(back, (m * np.column_stack(
            [-acc[:, 0], -gravity - acc[:, 1]])).T)))
        weights.append(float(m))
    if "hand_load" in kin:
        h = np.asarray(kin["hand_load"].values, float)
        points.append(h[:, :2])
        forces.append(h[:, 2:])
        weights.append(float(kin.attrs["load_kg"]))
    r = np.sum(forces, axis=0)                                       # (n, 2)
    weak = np.hypot(r[:, 0], r[:, 1]) < 1e-3 * gravity * sum(weights)
    if weak.any():                 # a couple alone has no line of action (a body in free fall)
        raise InputError(f"head, arms and the load press on the thorax with almost no force "
                         f"at step(s) {', '.join(str(int(k) + 1) for k in np.flatnonzero(weak))}"
                         " (their accelerations cancel gravity): not a movement this model "
                         "takes", source=ds.attrs.get("source") or None)
    moment = np.sum([p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0] for p, f in zip(points, forces)],
                    axis=0)
    centre = np.sum([w * p for w, p in zip(weights, points)], axis=0) / sum(weights)
    # the point of the line {p: p_y R_z − p_z R_y = M} nearest the weighted centre
    k = (moment - (centre[:, 0] * r[:, 1] - centre[:, 1] * r[:, 0])) / np.sum(r * r, axis=1)
    point = centre + k[:, None] * np.column_stack([r[:, 1], -r[:, 0]])
    kin["thorax_load"] = (("time", "hand_dof"), np.hstack([point, r]),
                          {"long_name": "head, arms and the load in the hands on the thorax: "
                                        "a point of the line of action (m) and the force (N), "
                                        "pelvis frame"})
    kin = kin.assign_coords(hand_dof=["p_y", "p_z", "F_y", "F_z"])
    kin.attrs["head_arms_kg"] = json.dumps({k: float(v) for k, v in masses.items()})
    return kin
