"""Disc rest lengths from standing equilibrium, and spinal loads at S1 (Chapters 5–6).

Rest lengths (Chapter 5, eqs. 5.7–5.9): in the standing posture, at rest and without
muscles, ∂V/∂q = 0 gives 18 equations that are linear in the 18 rest lengths and angles
(l_xr, l_yr, θ_r of six discs). :func:`rest_lengths` solves them exactly.

The dissertation does not give its standing posture; trunkdyn takes the upright one
(all angles and shears zero, disc mid-heights of Chapter 6). Statics then says each
disc's axial spring carries the weight of everything above it, which reproduces the
standing S1 compression of Appendix C (the trunk weight) to its printed precision.

Spinal loads at S1 (Chapter 6): the vector sum of the muscle forces acting across S1 and
the trunk weight (Granata & Marras 1995), resolved along the L5–S1 disc axes (the bisector
frame of eq. 5.5): compression along −Y_d, shear along +X_d (anterior shear of the upper
body positive). :func:`disc_loads` gives the disc springs' and dampers' forces instead.
"""

from __future__ import annotations

import numpy as np

from . import discs as dk
from . import geometry as geo
from .anthropometry import GRAVITY_M_S2, Subject

__all__ = ["rest_lengths", "s1_frame", "s1_loads", "turn_s1_loads", "disc_loads",
           "standing_loads", "disc_force_from_pressure"]


def rest_lengths(subject: Subject, props: dk.DiscProperties = dk.DISC_PROPERTIES,
                 gravity: float = GRAVITY_M_S2, q_standing=None) -> np.ndarray:
    """Solve ∂V/∂q = 0 at the standing posture for the rest lengths (Chapter 5).

    Returns
    -------
    ndarray, shape (6, 3)
        (l_xr shear m, l_yr axial m, θ_r rad) of the disc below each body
        (thorax first: T12-L1 … L5-S1).
    """
    from .eom import numeric, parameter_vector

    f = numeric()["bias"]
    q = geo.standing_q(subject.disc_height) if q_standing is None else np.asarray(q_standing)
    qd = np.zeros(geo.N_DOF)

    def dv(rest):                                # ∂V/∂q at rest (q̇ = 0): affine in rest
        return np.asarray(f(q, qd, parameter_vector(subject, rest, props, gravity)), float)

    base = dv(np.zeros(18))
    cols = [dv(np.eye(18)[k]) - base for k in range(18)]
    rest = np.linalg.solve(np.column_stack(cols), -base)
    return rest.reshape(geo.N_BODIES, 3)


def s1_frame(theta_l5, sacral_slope_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (X_d shear, Y_d axial) of the L5–S1 disc in the global frame (eq. 5.5).

    With ``sacral_slope_rad`` s > 0 (``model.sacral_slope_deg``) the frame is turned
    forward by s: the S1 end plate of the model is horizontal, the anatomical one is
    inclined by the sacral slope (anterior edge lower; Vialle et al. 2005: 41° ± 8° in
    300 adults), so the disc's frame in the body is the model's turned by s. The
    geometry and the equations of motion are unchanged; only the directions in which the
    load at S1 is resolved move.
    """
    half = np.asarray(theta_l5) / 2.0
    if sacral_slope_rad:
        half = half + sacral_slope_rad
    x_d = np.stack([np.cos(half), -np.sin(half)], axis=-1)
    y_d = np.stack([np.sin(half), np.cos(half)], axis=-1)
    return x_d, y_d


def s1_loads(theta_l5, muscle_force_on_trunk, trunk_weight_N: float,
             sacral_slope_rad: float = 0.0, pelvis_tilt_rad=None) -> tuple:
    """Compression and shear at S1 from the vector sum of forces (Chapter 6), N.

    Parameters
    ----------
    theta_l5 : float or array
        Angle of L5 (rad); the pelvis is fixed at 0.
    muscle_force_on_trunk : array (..., 2)
        Sum of the forces the muscles crossing S1 exert on the bodies above it (global y, z).
    trunk_weight_N : float
        Weight of the six bodies.
    sacral_slope_rad : float
        Incline of the S1 end plate (:func:`s1_frame`); 0: the dissertation's.
    pelvis_tilt_rad : float or array, optional
        Forward tilt of a moving pelvis (rad): the weight, vertical in the lab, is
        W (sin φ, −cos φ) in the pelvis frame. None: the pelvis is fixed upright.

    Returns
    -------
    (compression, shear) : arrays, N. Compression is positive when the trunk presses on S1.
    """
    if pelvis_tilt_rad is None:
        weight = np.array([0.0, -trunk_weight_N])
    else:
        phi = np.asarray(pelvis_tilt_rad, float)
        weight = trunk_weight_N * np.stack([np.sin(phi), -np.cos(phi)], axis=-1)
    total = np.asarray(muscle_force_on_trunk, float) + weight
    x_d, y_d = s1_frame(theta_l5, sacral_slope_rad)
    return -(total * y_d).sum(-1), (total * x_d).sum(-1)


def turn_s1_loads(compression, shear, sacral_slope_rad: float) -> tuple:
    """S1 compression and shear resolved in the frame turned forward by the sacral slope
    s (:func:`s1_frame`), from those in the untilted frame, N:
    C_s = C cos s − S sin s, S_s = S cos s + C sin s (Y_s = Y cos s + X sin s,
    X_s = X cos s − Y sin s)."""
    c, s = np.cos(sacral_slope_rad), np.sin(sacral_slope_rad)
    compression, shear = np.asarray(compression, float), np.asarray(shear, float)
    return compression * c - shear * s, shear * c + compression * s


def disc_loads(q, qd, rest, props: dk.DiscProperties = dk.DISC_PROPERTIES) -> np.ndarray:
    """Spring-plus-damper loads of each disc, shape (6, 3): shear force (N), axial force (N,
    compression positive) and moment (N·m), from eqs. 5.5–5.6."""
    out = np.zeros((geo.N_BODIES, 3))
    defs = dk.deformations(q)
    for j, ((lx, ly, a), (rx, ry, ra)) in enumerate(zip(defs, np.asarray(rest))):
        lower = j + 1
        thld = qd[geo.theta_index(lower)] if lower < geo.N_BODIES else 0.0
        yd, zd = qd[geo.y_index(j)], qd[geo.z_index(j)]
        ad = qd[geo.theta_index(j)] - thld
        c, s = np.cos(a / 2), np.sin(a / 2)
        lxd = c * yd - s * zd - ly / 2 * ad
        lyd = s * yd + c * zd + lx / 2 * ad
        out[j] = (props.k_shear_N_m * (lx - rx) + props.c_shear_N_s_m * lxd,
                  -(props.k_axial_N_m * (ly - ry) + props.c_axial_N_s_m * lyd),
                  props.k_rot_N_m_rad * (a - ra) + props.c_rot_N_m_s_rad * ad)
    return out


def standing_loads(subject: Subject, rest=None, props: dk.DiscProperties = dk.DISC_PROPERTIES,
                   gravity: float = GRAVITY_M_S2) -> dict:
    """S1 compression and shear in the standing posture without muscles (Appendix C), N.

    Both the vector sum of the trunk weight (Chapter 6's definition) and the L5–S1 disc
    spring forces are returned; in equilibrium they agree.
    """
    if rest is None:
        rest = rest_lengths(subject, props, gravity)
    q = geo.standing_q(subject.disc_height)
    weight = float(subject.mass.sum() * gravity)
    comp, shear = s1_loads(q[geo.theta_index(5)], np.zeros(2), weight)
    disc = disc_loads(q, np.zeros(geo.N_DOF), rest, props)[5]
    return {"compression_N": float(comp), "shear_N": float(shear),
            "disc_compression_N": float(disc[1]), "disc_shear_N": float(disc[0])}


def disc_force_from_pressure(pressure_Pa, area_m2: float, factor: float = 1.5):
    """Axial force on a disc from its nucleus pressure, N: F = P·A/f (Nachemson 1960: the
    nuclear pressure is f ≈ 1.5 times the mean axial stress F/A over the end plate)."""
    return np.asarray(pressure_Pa, float) * area_m2 / factor
