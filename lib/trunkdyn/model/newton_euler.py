"""A second, independent formulation of the dynamics: Newton–Euler, body by body.

Used to verify the symbolic Lagrange equations of :mod:`.eom`. Nothing here is derived
by ``sympy``: centre-of-mass accelerations come from the analytic recursion of the chain
(d²/dt² R(θ)u = −θ̇² R u + θ̈ R' u + 2θ̇ R' u̇ + R ü), the discs act as a force and a couple
on each of the two bodies they join, and the muscles by their node forces (eq. 5.11).
The 18 body equations (m a_G − ΣF, I θ̈ − Στ) projected on the generalised coordinates,
Jᵀ·(…), must equal the Lagrange residual E(q, q̇, q̈) − Q_muscles.

Sign convention: θ is flexion positive (rotation of z towards +y, i.e. about −x), so the
torque conjugate to θ of a force F at lever r is r_z F_y − r_y F_z.
"""

from __future__ import annotations

import numpy as np

from . import discs as dk
from . import geometry as geo
from .anthropometry import GRAVITY_M_S2, Subject

__all__ = ["body_accelerations", "disc_wrenches", "newton_euler_residual",
           "body_jacobian", "level_demand"]

NB = geo.N_BODIES


def _rot(th, v):
    return np.array(geo.rotate(th, v))


def _drot(th, v):
    return np.array(geo.rotate_derivative(th, v))


def _moment(r, f) -> float:
    return float(r[1] * f[0] - r[0] * f[1])


def _moving(th, thd, thdd, u, ud, udd):
    """Position, velocity, acceleration of R(θ)u for a moving vector u(t)."""
    p = _rot(th, u)
    v = thd * _drot(th, u) + _rot(th, ud)
    a = -thd ** 2 * _rot(th, u) + thdd * _drot(th, u) + 2 * thd * _drot(th, ud) + _rot(th, udd)
    return p, v, a


def body_accelerations(q, qd, qdd, heights, com):
    """Origins, top end-plate centres and centres of mass with their accelerations.

    Returns a dict of arrays (6, 2): ``origin``, ``top``, ``com``, ``com_vel``, ``com_acc``.
    """
    th = [q[geo.theta_index(i)] for i in range(NB)]
    thd = [qd[geo.theta_index(i)] for i in range(NB)]
    thdd = [qdd[geo.theta_index(i)] for i in range(NB)]
    o = np.zeros((NB, 2)); ov = np.zeros((NB, 2)); oa = np.zeros((NB, 2))
    i = NB - 1
    o[i] = q[geo.y_index(i)], q[geo.z_index(i)]
    ov[i] = qd[geo.y_index(i)], qd[geo.z_index(i)]
    oa[i] = qdd[geo.y_index(i)], qdd[geo.z_index(i)]
    for i in range(NB - 2, -1, -1):
        b = i + 1
        u = (q[geo.y_index(i)], q[geo.z_index(i)] + heights[b])
        ud = (qd[geo.y_index(i)], qd[geo.z_index(i)])
        udd = (qdd[geo.y_index(i)], qdd[geo.z_index(i)])
        p, v, a = _moving(th[b], thd[b], thdd[b], u, ud, udd)
        o[i], ov[i], oa[i] = o[b] + p, ov[b] + v, oa[b] + a
    g = np.zeros((NB, 2)); gv = np.zeros((NB, 2)); ga = np.zeros((NB, 2))
    top = np.zeros((NB, 2))
    for i in range(NB):
        p, v, a = _moving(th[i], thd[i], thdd[i], (0.0, com[i]), (0.0, 0.0), (0.0, 0.0))
        g[i], gv[i], ga[i] = o[i] + p, ov[i] + v, oa[i] + a
        top[i] = o[i] + _rot(th[i], (0.0, heights[i]))
    return {"origin": o, "top": top, "com": g, "com_vel": gv, "com_acc": ga}


def disc_wrenches(q, qd, rest, props: dk.DiscProperties = dk.DISC_PROPERTIES):
    """For each disc (below body j): force on the upper body (global, N, acting at the upper
    body's origin), couple on the upper body and couple on the lower body (N·m, conjugate
    to θ). The lower body gets minus the force at its top end-plate centre.

    From the disc energy W(l_x, l_y, A) (eq. 5.6) and its dampers: with the conjugate
    loads f = ∂W/∂(y, z) in the lower body's frame and τ = ∂W/∂A, the disc pushes the upper
    body with −R(θ_lower) f, turns it with −τ, and turns the lower body with
    τ + (f_y z − f_z y), so that the internal moments cancel.
    """
    out = []
    for j in range(NB):
        lower = j + 1
        thl = q[geo.theta_index(lower)] if lower < NB else 0.0
        thld = qd[geo.theta_index(lower)] if lower < NB else 0.0
        y, z = q[geo.y_index(j)], q[geo.z_index(j)]
        yd, zd = qd[geo.y_index(j)], qd[geo.z_index(j)]
        a = q[geo.theta_index(j)] - thl
        ad = qd[geo.theta_index(j)] - thld
        c, s = np.cos(a / 2), np.sin(a / 2)
        lx, ly = y * c - z * s, y * s + z * c
        lxd = c * yd - s * zd - ly / 2 * ad
        lyd = s * yd + c * zd + lx / 2 * ad
        rx, ry, ra = rest[j]
        phx = props.k_shear_N_m * (lx - rx) + props.c_shear_N_s_m * lxd
        phy = props.k_axial_N_m * (ly - ry) + props.c_axial_N_s_m * lyd
        pha = props.k_rot_N_m_rad * (a - ra) + props.c_rot_N_m_s_rad * ad
        fy = phx * c + phy * s
        fz = -phx * s + phy * c
        tau = -phx * ly / 2 + phy * lx / 2 + pha
        force_upper = -_rot(thl, (fy, fz))
        out.append((force_upper, -tau, tau + (fy * z - fz * y)))
    return out


def body_jacobian(q, heights, com) -> np.ndarray:
    """J (18 × 18): rows (G_y, G_z, θ) of each body, columns the generalised velocities."""
    jac = np.zeros((3 * NB, geo.N_DOF))
    for b in range(NB):
        jg = geo.point_jacobian(q, heights, b, (0.0, com[b]))
        jac[3 * b] = [j[0] for j in jg]
        jac[3 * b + 1] = [j[1] for j in jg]
        jac[3 * b + 2, geo.theta_index(b)] = 1.0
    return jac


def _lab_accelerations(k, qd, base, gravity):
    """Centres of mass' accelerations in the lab minus gravity, turned into the pelvis
    frame, and the bodies' angular accelerations' base part, for a pelvis moving by
    ``base`` (φ, φ̇, φ̈, lab acceleration of its origin): a = Rᵀ(P̈ + d²/dt² R(φ)G) − Rᵀ g."""
    phi, w, wd, ay, az = (float(v) for v in base)
    vel = k["com_vel"]
    out = np.zeros((NB, 2))
    for b in range(NB):
        _, _, rel = _moving(phi, w, wd, k["com"][b], vel[b], k["com_acc"][b])
        lab = rel + np.array([ay, az + gravity])           # P̈ − g, g = (0, −gravity)
        out[b] = _rot(-phi, lab)                            # Rᵀ = R(−φ)
    return out, wd


def newton_euler_residual(subject: Subject, rest, q, qd, qdd, muscle_nodes=(),
                          props: dk.DiscProperties = dk.DISC_PROPERTIES,
                          gravity: float = GRAVITY_M_S2, base=None) -> np.ndarray:
    """Jᵀ·(m a_G − ΣF, I θ̈ − Στ) per body: comparable with E(q, q̇, q̈) − Q (eq. 5.12).

    ``muscle_nodes`` is an iterable of (body index, global point (y, z), force (y, z)) for
    every muscle node (eq. 5.11); pelvis nodes (body 6) are ignored. With ``base`` (the
    pelvis's motion, :data:`~.eom.BASE_NAMES`) the bodies' accelerations are taken in the
    lab (:func:`_moving` of the pelvis's rotation, plus its origin's acceleration) and the
    equations turned into the pelvis frame, where the loads are: comparable with the
    Lagrange residual with its base terms.
    """
    q, qd, qdd = (np.asarray(v, float) for v in (q, qd, qdd))
    h, com = subject.height, subject.com
    k = body_accelerations(q, qd, qdd, h, com)
    force = np.zeros((NB, 2))
    torque = np.zeros(NB)
    spin = 0.0
    if base is None:
        force[:, 1] -= subject.mass * gravity
        acc = k["com_acc"]
    else:
        acc, spin = _lab_accelerations(k, qd, base, gravity)
    for j, (f_up, tau_up, tau_low) in enumerate(disc_wrenches(q, qd, rest, props)):
        force[j] += f_up
        torque[j] += tau_up + _moment(k["origin"][j] - k["com"][j], f_up)
        lower = j + 1
        if lower < NB:
            force[lower] -= f_up
            torque[lower] += tau_low + _moment(k["top"][lower] - k["com"][lower], -f_up)
    for body, p, f in muscle_nodes:
        if body == geo.PELVIS:
            continue
        force[body] += f
        torque[body] += _moment(np.asarray(p) - k["com"][body], np.asarray(f))
    body_eq = np.zeros(3 * NB)
    for b in range(NB):
        body_eq[3 * b:3 * b + 2] = subject.mass[b] * acc[b] - force[b]
        body_eq[3 * b + 2] = subject.inertia[b] * (qdd[geo.theta_index(b)] + spin) - torque[b]
    return body_jacobian(q, h, com).T @ body_eq


def level_demand(subject: Subject, q, qd, qdd, level: int = NB - 1,
                 gravity: float = GRAVITY_M_S2, base=None) -> float:
    """The moment the tissues must supply about a level's centre of moments, N·m,
    extension positive: that of gravity and inertia of the superstructure, the bodies
    0 … ``level`` above the disc below body ``level`` (default L5–S1), about the centre of
    that body's lower end plate (its origin).

    By the angular momentum of the superstructure about the fixed point O (the body
    origin), Σ_b [I_b θ̈_b + (G_b − O) × m_b a_{G_b}] equals the moment of every external
    load; in the flexion-positive convention of this module the tissues' extension moment
    is then Σ_b (G_b − O) × (−m_b g e_z) − Σ_b [I_b θ̈_b + (G_b − O) × m_b a_{G_b}]. The
    centres of mass and their accelerations are those of the chain's own recursion
    (:func:`body_accelerations`), independent of the Lagrange equations. With ``base`` (a
    moving pelvis, :data:`~.eom.BASE_NAMES`) the accelerations are the lab's minus gravity,
    turned into the pelvis frame (:func:`_lab_accelerations`), and the angular ones gain φ̈.
    """
    q, qd, qdd = (np.asarray(v, float) for v in (q, qd, qdd))
    k = body_accelerations(q, qd, qdd, subject.height, subject.com)
    o = k["origin"][level]
    out = 0.0
    if base is not None:
        acc, spin = _lab_accelerations(k, qd, base, gravity)
        for b in range(level + 1):
            r = k["com"][b] - o
            out -= (subject.inertia[b] * (qdd[geo.theta_index(b)] + spin)
                    + _moment(r, subject.mass[b] * acc[b]))
        return float(out)
    for b in range(level + 1):
        r = k["com"][b] - o
        m = subject.mass[b]
        out += _moment(r, (0.0, -m * gravity))
        out -= subject.inertia[b] * qdd[geo.theta_index(b)] + _moment(r, m * k["com_acc"][b])
    return float(out)
