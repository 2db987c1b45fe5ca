"""The muscle-force problem as a Pyomo model (Chapter 5, "Optimization"; Appendix B).

At each time step the rotations θ, θ̇, θ̈ of the six bodies are given (measured angles,
eqs. 5.1–5.2). Unknown are the activation α_k ∈ [0, 1] of every muscle pair and the
translations (y, z) of every body with their velocities and accelerations. The 18
equations of motion (eq. 5.12) are equality constraints:

    M(q) q̈ + b(q, q̇) − Σ_k α_k f_k(q, q̇) Q̂_k(q) = 0

where M and b come from the symbolic Lagrange derivation (:mod:`trunkdyn.model.eom`,
translated from ``sympy`` through common sub-expressions into Pyomo ``Expression``s),
f_k/α_k is the Hill tension per unit activation (eq. 5.10) and Q̂_k the generalised force
of a unit tension (eqs. 5.11, 5.16). Two groups of auxiliary variables, each defined by
equality constraints, keep the derivatives small: the body origins and their velocities
(the chain of eq. 5.3), and the net muscle force and moment on each body, from which
Σ_k α_k f_k Q̂_k follows linearly. The objective is the metabolic power (eq. 5.18)

    P = Σ_k m_k [37 sin(α_k π/2) + 55.5 (1 − cos(α_k π/2))],

m_k = ρ·PCSA_k·L_o,k the muscle mass (Appendix B). Appendix B's code has 74/4 = 18.5 in
place of eq. 5.18's 37; :class:`CostParameters` takes either.

Consistency across time steps (Newmark's average-acceleration rule, the update Appendix B
uses for its initial guesses, made a constraint here)::

    v_t = v_{t−1} + Δt/2 (a_{t−1} + a_t)
    x_t = x_{t−1} + Δt v_{t−1} + Δt²/4 (a_{t−1} + a_t)

Bounds on translations, velocities and accelerations are Appendix B's LB/UB (from the
physiological ranges of Sun et al. 2004). Inside the optimisation, translations are in mm
(mm/s, mm/s²) so that all decision variables are of order one; everything the functions
return is SI; the auxiliary origins are in m (m/s), the muscle wrenches in N and N·m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..config import BOUND_NAMES, DEFAULTS, Bounds, CostParameters
from ..model import actuation as act
from ..model import discs as dk
from ..model import geometry as geo
from ..model import passive as pa
from ..model.anthropometry import GRAVITY_M_S2, Subject
from ..model.motion import CYCLE_S

from . import symbolic

__all__ = ["Bounds", "APPENDIX_B_BOUNDS", "CostParameters", "COST", "Setup", "make_setup",
           "build_step_model", "set_step_parameters", "STEP_S", "STATE", "metabolic_power",
           "jerk_penalty", "reserve_forces", "reserve_weight", "metabolic_power_each",
           "hand_wrench"]

NB = geo.N_BODIES
#: s, time step: a 2-s cycle (Chapter 6) in ``muscle_forces.n_steps`` = 60 steps (Appendix B:
#: Newmark factors 1/60 = Δt/2, (1/30)²).
STEP_S = CYCLE_S / DEFAULTS.muscle_forces.n_steps

#: Appendix B's bounds (``muscle_forces.bounds``, :class:`trunkdyn.config.Bounds`).
APPENDIX_B_BOUNDS: Bounds = DEFAULTS.muscle_forces.bounds
#: Eq. 5.18's coefficients (``muscle_forces.cost``, :class:`trunkdyn.config.CostParameters`).
COST: CostParameters = DEFAULTS.muscle_forces.cost


@dataclass
class Setup:
    """Everything a solve needs about one subject (SI units)."""

    subject: Subject
    rest: np.ndarray                  # (6, 3) disc rest lengths (statics.rest_lengths)
    muscles: object                   # trunkdyn.model.muscles.MuscleSet
    rest_length_m: np.ndarray         # (n,) muscle rest lengths: standing path lengths
    f_max_N: np.ndarray               # (n,) maximal forces (eq. 5.10)
    mass_kg: np.ndarray               # (n,) muscle masses (Appendix B)
    hill: act.HillParameters = act.HILL
    props: dk.DiscProperties = dk.DISC_PROPERTIES
    gravity: float = GRAVITY_M_S2
    extra: dict = field(default_factory=dict)
    passive_tissues: bool = False     # model.passive_tissues (trunkdyn.model.passive)
    ligaments: object = None          # passive.LigamentPaths (passive_tissues, _ligaments)
    sacral_slope_deg: float = 0.0     # model.sacral_slope_deg (S1 loads' frame)

    @property
    def n_muscles(self) -> int:
        return len(self.rest_length_m)


def make_setup(subject: Subject, muscles, *, hill: act.HillParameters = act.HILL,
               props: dk.DiscProperties = dk.DISC_PROPERTIES,
               gravity: float = GRAVITY_M_S2, rest=None,
               passive_tissues: bool = DEFAULTS.model.passive_tissues,
               passive_ligaments: bool = DEFAULTS.model.passive_ligaments,
               sacral_slope_deg: float = DEFAULTS.model.sacral_slope_deg) -> Setup:
    """Rest lengths of discs (standing equilibrium) and muscles (standing lengths); with
    ``passive_tissues`` the muscles' passive force and, with ``passive_ligaments``, the
    levels' ligaments (:func:`trunkdyn.model.passive.ligament_paths`)."""
    from ..model.muscles import standing_lengths
    from ..model.statics import rest_lengths

    if rest is None:
        rest = rest_lengths(subject, props, gravity)
    lengths = standing_lengths(muscles, subject)
    return Setup(subject=subject, rest=np.asarray(rest), muscles=muscles,
                 rest_length_m=lengths, f_max_N=muscles.f_max(hill.stress_Pa),
                 mass_kg=muscles.mass_kg(lengths), hill=hill, props=props, gravity=gravity,
                 passive_tissues=bool(passive_tissues),
                 ligaments=pa.ligament_paths(subject) if passive_tissues and passive_ligaments
                 else None,
                 sacral_slope_deg=float(sacral_slope_deg))


def _muscle_terms(setup: Setup, theta, thetad, origin, origin_dot):
    """Tension per unit activation (eq. 5.10) and, per muscle, the net force and moment of
    its unit-tension node forces (eq. 5.11) on each body it attaches to, as Pyomo
    expressions of the body origins.

    With the body origins O_b and their velocities as (auxiliary) variables, a path point
    is P = O_b + R(θ_b) r, so a node force f on body b has the moment f · R'(θ_b) r about
    O_b (a parameter times f). A muscle then depends on the origins of its own bodies
    only and contributes three numbers per body; the generalised forces of all muscles
    follow from the bodies' net wrenches (:func:`_generalized_from_wrenches`). The result
    equals Σ_k f_k :func:`trunkdyn.model.actuation.unit_generalized_forces` (tested, and
    checked on every solution by :func:`trunkdyn.optimize.schemes.evaluate_solution`).

    Returns
    -------
    tension : list
        Hill tension per unit activation of each muscle.
    wrench : list of dict
        Per muscle, ``{body: (F_y, F_z, M)}`` for a unit tension (N per N, m); with
        ``setup.passive_tissues``, then per level's equivalent ligament.
    passive : list
        Empty, or with ``setup.passive_tissues`` the passive tension of each muscle
        (:func:`trunkdyn.model.passive.passive_tension`) and then of each ligament, N.
    """
    import pyomo.environ as pyo

    tension, wrench, passive = [], [], []
    for k, (bodies, local) in enumerate(zip(setup.muscles.point_body,
                                            setup.muscles.point_local)):
        length, rate, on_body = _path_terms(bodies, local, theta, thetad, origin, origin_dot)
        tension.append(act.hill_tension(1.0, setup.f_max_N[k], length, rate,
                                        setup.rest_length_m[k], setup.hill, ops=pyo))
        wrench.append(on_body)
        if setup.passive_tissues:                       # Thelen (2003), model.passive
            passive.append(pa.passive_tension(setup.f_max_N[k], length,
                                              setup.rest_length_m[k], ops=pyo))
    if setup.ligaments is not None:                     # the levels' equivalent ligaments
        lig = setup.ligaments
        for j, (bodies, local) in enumerate(zip(lig.point_body, lig.point_local)):
            length, _, on_body = _path_terms(bodies, local, theta, thetad, origin, origin_dot)
            passive.append(pa.ligament_tension(length, lig.rest_length_m[j],
                                               lig.stiffness_N_m, ops=pyo))
            wrench.append(on_body)
    return tension, wrench, passive


def _path_terms(bodies, local, theta, thetad, origin, origin_dot):
    """Length, lengthening rate and unit-tension wrench ``{body: (F_y, F_z, M)}`` of one
    path (:func:`_muscle_terms`), as Pyomo expressions."""
    import pyomo.environ as pyo

    pts, vel, arm = [], [], []
    for b, r in zip(bodies, local):
        b = int(b)
        r = (float(r[0]), float(r[1]))
        if b == geo.PELVIS:
            pts.append(r)
            vel.append((0.0, 0.0))
            arm.append(None)
            continue
        rr = geo.rotate(theta[b], r, pyo)
        dr = geo.rotate_derivative(theta[b], r, pyo)
        pts.append((origin[b][0] + rr[0], origin[b][1] + rr[1]))
        vel.append((origin_dot[b][0] + thetad[b] * dr[0],
                    origin_dot[b][1] + thetad[b] * dr[1]))
        arm.append(dr)
    length, rate = 0.0, 0.0
    units = []
    for a, c, va, vc in zip(pts[:-1], pts[1:], vel[:-1], vel[1:]):
        dy, dz = c[0] - a[0], c[1] - a[1]
        seg = pyo.sqrt(dy * dy + dz * dz)
        length = length + seg
        uy, uz = dy / seg, dz / seg
        units.append((uy, uz))
        rate = rate + uy * (vc[0] - va[0]) + uz * (vc[1] - va[1])
    on_body: dict = {}
    for n, (b, dr) in enumerate(zip(bodies, arm)):            # eq. 5.11, unit tension
        b = int(b)
        if b == geo.PELVIS:
            continue
        fy, fz = 0.0, 0.0
        if n > 0:
            fy, fz = fy - units[n - 1][0], fz - units[n - 1][1]
        if n < len(pts) - 1:
            fy, fz = fy + units[n][0], fz + units[n][1]
        Fy, Fz, M = on_body.get(b, (0.0, 0.0, 0.0))
        on_body[b] = (Fy + fy, Fz + fz, M + fy * dr[0] + fz * dr[1])
    return length, rate, on_body


def reserve_forces(torques) -> list:
    """Generalised forces (18) of reserve torques at the six discs, ``torques[j]`` (N·m)
    at the disc below body j, flexion of the upper body positive: +τ_j on θ_j and its
    reaction −τ_j on the body below (none on the pelvis). OpenSim's reserve actuators
    (a ``CoordinateActuator`` per joint; Hicks et al. 2015) in the model's absolute angles."""
    out = [0.0] * geo.N_DOF
    for j, tau in enumerate(torques):
        out[geo.theta_index(j)] = out[geo.theta_index(j)] + tau
        if j + 1 < NB:
            out[geo.theta_index(j + 1)] = out[geo.theta_index(j + 1)] - tau
    return out


def reserve_weight(setup: Setup, cost: CostParameters = COST,
                   reserve_torque_N_m: float = DEFAULTS.muscle_forces.reserve_torque_N_m
                   ) -> float:
    """The reserves' cost coefficient, W/(N·m)²: a reserve torque τ costs P_max (τ/τ_opt)²
    with P_max the metabolic power of the setup's most expensive fascicle at full
    activation (eq. 5.18 at α = 1) and τ_opt = ``reserve_torque_N_m`` — OpenSim's convention
    of reserve actuators, whose control at an optimal force τ_opt costs as a fully active
    muscle's (static optimisation, Σ a²), in this model's metabolic units. A muscle's
    marginal cost is positive at zero activation (eq. 5.18's sine term) and a reserve's is
    zero, so a small τ_opt keeps the reserves to where the muscles cannot act."""
    if not reserve_torque_N_m > 0:
        raise ValueError(f"reserve_torque_N_m must be positive, got {reserve_torque_N_m!r}")
    p_max = float(np.max(metabolic_power_each(np.ones(setup.n_muscles), setup.mass_kg, cost)))
    return p_max / float(reserve_torque_N_m) ** 2


def metabolic_power_each(alpha, mass_kg, cost: CostParameters = COST) -> np.ndarray:
    """Each fascicle's metabolic power (W) at activations ``alpha`` (eq. 5.18's terms)."""
    a = np.asarray(alpha, float)
    return np.asarray(mass_kg, float) * (cost.sin_coefficient_W_kg * np.sin(a * np.pi / 2)
                                         + cost.cos_coefficient_W_kg
                                         * (1 - np.cos(a * np.pi / 2)))


def hand_wrench(hand, thorax_origin):
    """The wrench on the thorax (F_y, F_z, moment about its origin) of a force F held in
    the hands at p, ``hand`` = (p_y, p_z, F_y, F_z) (pelvis frame, m and N): the arms and
    shoulders pass the load to the thorax as a rigid link at the instant, so its moment
    about the thorax origin O is (p_z − O_z) F_y − (p_y − O_y) F_z (flexion positive, the
    torque conjugate to θ)."""
    py, pz, fy, fz = hand
    return fy, fz, (pz - thorax_origin[1]) * fy - (py - thorax_origin[0]) * fz


def _generalized_from_wrenches(wrench, theta, origin):
    """Generalised forces (eq. 5.16) of net body wrenches ``wrench[b] = (F_y, F_z, M)``
    (force in the global frame, moment about the body's origin).

    With absolute rotations, ∂P/∂y_j = R(θ_{j+1}) e_y and ∂P/∂z_j = R(θ_{j+1}) e_z for a
    point on body j or above (θ_{j+1} = 0 below L5), ∂P/∂θ_b = R'(θ_b) r on body b, and
    ∂P/∂θ_j = S (O_{j−1} − O_j) for points above body j (S(a, b) = (b, −a), because
    R'(θ) u = S R(θ) u). So, with C_j the summed force on bodies 0 … j,
    Q_{y_j} = R(θ_{j+1}) e_y · C_j, Q_{z_j} = R(θ_{j+1}) e_z · C_j and
    Q_{θ_j} = M_j + S (O_{j−1} − O_j) · C_{j−1}.
    """
    import pyomo.environ as pyo

    gen = [0.0] * geo.N_DOF
    cy, cz = 0.0, 0.0
    for j in range(NB):
        fy, fz, m = wrench[j]
        if j > 0:
            sy, sz = origin[j - 1][1] - origin[j][1], -(origin[j - 1][0] - origin[j][0])
            m = m + cy * sy + cz * sz
        gen[geo.theta_index(j)] = m
        cy, cz = cy + fy, cz + fz
        th = theta[j + 1] if j + 1 < NB else 0.0
        ey, ez = geo.rotate(th, (1.0, 0.0), pyo), geo.rotate(th, (0.0, 1.0), pyo)
        gen[geo.y_index(j)] = cy * ey[0] + cz * ey[1]
        gen[geo.z_index(j)] = cy * ez[0] + cz * ez[1]
    return gen


def metabolic_power(alpha, mass_kg, cost: CostParameters = COST, ops=np):
    """Metabolic power of the muscles, W (eq. 5.18; Anderson & Pandy 1999):
    P = Σ_k m_k [a sin(α_k π/2) + b (1 − cos(α_k π/2))], a and b of ``cost`` (W/kg).

    One code path for NumPy (``ops=numpy``: activations as numbers) and Pyomo
    (``ops=pyomo.environ``: activations as variables, the objective of every step).
    """
    return sum(float(m) * (cost.sin_coefficient_W_kg * ops.sin(a * np.pi / 2)
                           + cost.cos_coefficient_W_kg * (1 - ops.cos(a * np.pi / 2)))
               for a, m in zip(alpha, mass_kg))


def _add_activations(block, setup: Setup, alpha_init: float) -> None:
    """The activation α_k ∈ [0, 1] of every muscle pair (``block.alpha``) and the index
    sets of muscles and bodies."""
    import pyomo.environ as pyo

    block.K = pyo.RangeSet(0, setup.n_muscles - 1)
    block.B = pyo.RangeSet(0, NB - 1)
    block.alpha = pyo.Var(block.K, bounds=(0.0, 1.0), initialize=alpha_init)


def _add_translations(block, setup: Setup, bounds: Bounds) -> dict:
    """The translations of every body with their rates and accelerations, mm-based
    (:data:`STATE`), within ``bounds``; started at the standing posture (disc mid-heights,
    no shear, at rest). Returns ``{name: Var}``."""
    import pyomo.environ as pyo

    def var(name, init):
        lo, hi = bounds.pair(name)
        setattr(block, name, pyo.Var(block.B, bounds=lambda b, i: (lo[i], hi[i]),
                                     initialize=lambda b, i: init[i]))
        return getattr(block, name)

    z0 = setup.subject.disc_height * 1e3
    return {"y_mm": var("y_mm", np.zeros(NB)),
            "z_mm": var("z_mm", np.clip(z0, *bounds.pair("z_mm"))),
            "vy_mm_s": var("vy_mm_s", np.zeros(NB)), "vz_mm_s": var("vz_mm_s", np.zeros(NB)),
            "ay_mm_s2": var("ay_mm_s2", np.zeros(NB)), "az_mm_s2": var("az_mm_s2", np.zeros(NB))}


def _generalized_coordinates(theta, thetad, thetadd, tr: dict):
    """q, q̇, q̈ (18 each, SI) in the order of :mod:`trunkdyn.model.geometry`: the given
    rotations and the translations of ``tr`` (mm-based variables scaled to m)."""
    q, qd, qdd = [None] * geo.N_DOF, [None] * geo.N_DOF, [None] * geo.N_DOF
    for b in range(NB):
        q[geo.theta_index(b)], qd[geo.theta_index(b)] = theta[b], thetad[b]
        qdd[geo.theta_index(b)] = thetadd[b]
        q[geo.y_index(b)], q[geo.z_index(b)] = 1e-3 * tr["y_mm"][b], 1e-3 * tr["z_mm"][b]
        qd[geo.y_index(b)], qd[geo.z_index(b)] = 1e-3 * tr["vy_mm_s"][b], 1e-3 * tr["vz_mm_s"][b]
        qdd[geo.y_index(b)], qdd[geo.z_index(b)] = (1e-3 * tr["ay_mm_s2"][b],
                                                    1e-3 * tr["az_mm_s2"][b])
    return q, qd, qdd


def _add_chain(block, setup: Setup, q, qd, theta, thetad):
    """The body origins and their velocities as auxiliary variables, defined by the chain
    of eq. 5.3 as equality constraints (``chain_pos``, ``chain_vel``); returns the origins
    and velocities as ``(y, z)`` pairs per body."""
    import pyomo.environ as pyo

    o0 = geo.origins(geo.standing_q(setup.subject.disc_height), setup.subject.height)
    block.C = pyo.Set(initialize=[0, 1])
    block.origin = pyo.Var(block.B, block.C, initialize=lambda b, i, c: o0[i][c])
    block.origin_dot = pyo.Var(block.B, block.C, initialize=0.0)
    h = setup.subject.height
    chain = geo.origins(q, h, pyo)

    def chain_vel(i):
        if i == NB - 1:
            return (qd[geo.y_index(i)], qd[geo.z_index(i)])
        below = i + 1
        u = (q[geo.y_index(i)], q[geo.z_index(i)] + h[below])
        ud = (qd[geo.y_index(i)], qd[geo.z_index(i)])
        du = geo.rotate_derivative(theta[below], u, pyo)
        ru = geo.rotate(theta[below], ud, pyo)
        return (block.origin_dot[below, 0] + thetad[below] * du[0] + ru[0],
                block.origin_dot[below, 1] + thetad[below] * du[1] + ru[1])

    def chain_pos_rule(b, i, c):
        if i == NB - 1:
            return b.origin[i, c] == chain[i][c]
        below = i + 1
        u = (q[geo.y_index(i)], q[geo.z_index(i)] + h[below])
        off = geo.rotate(theta[below], u, pyo)
        return b.origin[i, c] == b.origin[below, c] + off[c]

    block.chain_pos = pyo.Constraint(block.B, block.C, rule=chain_pos_rule)
    block.chain_vel = pyo.Constraint(block.B, block.C,
                                     rule=lambda b, i, c: b.origin_dot[i, c] == chain_vel(i)[c])
    return ([(block.origin[i, 0], block.origin[i, 1]) for i in range(NB)],
            [(block.origin_dot[i, 0], block.origin_dot[i, 1]) for i in range(NB)])


def _add_muscle_wrenches(block, setup: Setup, theta, thetad, origin, origin_dot) -> None:
    """The tension per unit activation of every muscle (``block.tension``, eq. 5.10) and
    the net wrench of all muscles on each body as auxiliary variables
    (``block.muscle_wrench``, N and N·m), W_b = Σ_k α_k f_k (F_y, F_z, M)_k plus, with
    ``setup.passive_tissues``, the passive tensions' wrench (``block.passive_wrench``).
    Each activation then enters the three rows of the bodies its muscle attaches to
    instead of up to 18 equations of motion, which halves the derivative graphs
    (benchmarks/README.md)."""
    import pyomo.environ as pyo

    n = setup.n_muscles
    tension, wrench, passive = _muscle_terms(setup, theta, thetad, origin, origin_dot)
    block.tension = pyo.Expression(block.K, rule=lambda b, k: tension[k])
    block.W = pyo.Set(initialize=[0, 1, 2])
    block.muscle_wrench = pyo.Var(block.B, block.W, initialize=0.0)
    if passive:                     # model.passive_tissues: tensions without activation
        block.passive_wrench = pyo.Expression(
            block.B, block.W, rule=lambda b, i, c: sum(
                passive[k] * wrench[k][i][c] for k in range(len(passive)) if i in wrench[k]))

    def wrench_rule(b, i, c):
        active = sum(b.alpha[k] * b.tension[k] * wrench[k][i][c] for k in range(n)
                     if i in wrench[k])
        return b.muscle_wrench[i, c] == (active + b.passive_wrench[i, c] if passive else active)

    block.wrench_def = pyo.Constraint(block.B, block.W, rule=wrench_rule)


def _add_step(block, setup: Setup, bounds: Bounds, cost: CostParameters, theta, thetad,
              thetadd, alpha_init: float = 0.02, base=None, hand=None,
              reserve_weight: float = 0.0):
    """Variables, EOM constraints and cost of one time step on ``block``: activations,
    translations, the rigid-body terms M(q) and b(q, q̇), the chain of body origins, the
    muscles' wrenches and the 18 equations of motion (eq. 5.12; with ``base``, the pelvis's
    motion, its terms added; with ``hand`` = (p_y, p_z, F_y, F_z), a force F held at the
    point p, both in the pelvis frame, on the thorax, :func:`hand_wrench`; with
    ``reserve_weight`` > 0 a reserve torque at each disc, :func:`reserve_forces`), and the
    metabolic power (eq. 5.18) as ``block.power`` (with the reserves' cost
    ``block.reserve_cost``)."""
    import pyomo.environ as pyo

    _add_activations(block, setup, alpha_init)
    tr = _add_translations(block, setup, bounds)
    q, qd, qdd = _generalized_coordinates(theta, thetad, thetadd, tr)
    mass, bias = symbolic.rigid_body_terms(block, setup, q, qd)
    origin, origin_dot = _add_chain(block, setup, q, qd, theta, thetad)
    _add_muscle_wrenches(block, setup, theta, thetad, origin, origin_dot)
    wrenches = [tuple(block.muscle_wrench[i, c] for c in range(3)) for i in range(NB)]
    if hand is not None:
        wrenches[0] = tuple(w + e for w, e in zip(wrenches[0], hand_wrench(hand, origin[0])))
    gen = _generalized_from_wrenches(wrenches, theta, origin)
    moving = None if base is None else symbolic.base_terms(block, setup, q, qd, base)

    if reserve_weight > 0:
        block.reserve = pyo.Var(pyo.RangeSet(0, NB - 1), initialize=0.0)
        res = reserve_forces([block.reserve[j] for j in range(NB)])
        gen = [g + r for g, r in zip(gen, res)]
        block.reserve_cost = pyo.Expression(expr=reserve_weight * sum(
            block.reserve[j] ** 2 for j in range(NB)))

    def eom_rule(b, i):
        inertial = sum(mass[i][k] * qdd[k] for k in range(geo.N_DOF))
        if moving is not None:
            return inertial + bias[i] + moving[i] - gen[i] == 0.0
        return inertial + bias[i] - gen[i] == 0.0

    block.eom = pyo.Constraint(pyo.RangeSet(0, geo.N_DOF - 1), rule=eom_rule)
    block.power = pyo.Expression(expr=metabolic_power(
        [block.alpha[k] for k in range(setup.n_muscles)], setup.mass_kg, cost, ops=pyo))
    return block


def _newmark(block, prev, dt: float):
    """Newmark average-acceleration links from ``prev`` (vars or params) to ``block``."""
    import pyomo.environ as pyo

    names = (("y_mm", "vy_mm_s", "ay_mm_s2"), ("z_mm", "vz_mm_s", "az_mm_s2"))
    block.D = pyo.Set(initialize=[0, 1])

    def vel_rule(b, i, c):
        x, v, a = names[c]
        return getattr(b, v)[i] == prev[v][i] + dt / 2 * (prev[a][i] + getattr(b, a)[i])

    def pos_rule(b, i, c):
        x, v, a = names[c]
        return getattr(b, x)[i] == prev[x][i] + dt * prev[v][i] \
            + dt ** 2 / 4 * (prev[a][i] + getattr(b, a)[i])

    block.newmark_v = pyo.Constraint(block.B, block.D, rule=vel_rule)
    block.newmark_x = pyo.Constraint(block.B, block.D, rule=pos_rule)


#: The translational state of each body in the optimisation, mm-based units (the names
#: of its bounds, :data:`trunkdyn.config.BOUND_NAMES`).
STATE: tuple[str, ...] = BOUND_NAMES


def _add_jerk(block, prev, dt: float) -> None:
    """The translational jerk of each body, (a_t − a_{t−1})/Δt in mm/s³, as auxiliary
    variables (``block.jy_mm_s3``, ``block.jz_mm_s3``) defined by linear constraints on
    the step's and the previous step's accelerations (``block.jerk``)."""
    import pyomo.environ as pyo

    block.jy_mm_s3 = pyo.Var(block.B, initialize=0.0)
    block.jz_mm_s3 = pyo.Var(block.B, initialize=0.0)
    jerk = (block.jy_mm_s3, block.jz_mm_s3)
    acc = ("ay_mm_s2", "az_mm_s2")
    block.jerk = pyo.Constraint(block.B, block.D, rule=lambda b, i, c: jerk[c][i] * dt
                                == getattr(b, acc[c])[i] - prev[acc[c]][i])


def jerk_penalty(jy_mm_s3, jz_mm_s3, weight: float):
    """The objective's translational-jerk term, W: ``weight`` (W s⁶/m²) times the sum of
    the squared jerks (m/s³) of the bodies in both directions
    (``muscle_forces.jerk_weight``). One code path for NumPy arrays and Pyomo variables."""
    return weight * 1e-6 * sum(jy * jy + jz * jz for jy, jz in zip(jy_mm_s3, jz_mm_s3))


def build_step_model(setup: Setup, *, bounds: Bounds = APPENDIX_B_BOUNDS,
                     cost: CostParameters = COST, dt: float = STEP_S,
                     jerk_weight: float = DEFAULTS.muscle_forces.jerk_weight,
                     moving_base: bool = False, reserves: bool = False,
                     reserve_torque_N_m: float = DEFAULTS.muscle_forces.reserve_torque_N_m):
    """One time step of the dissertation's per-step scheme, parametrised by mutable Params.

    Parameters ``theta``, ``theta_dot``, ``theta_ddot`` (rad, rad/s, rad/s², per body) and
    the previous step's state ``prev_<name>`` are set with :func:`set_step_parameters`.
    Deactivate ``model.newmark_v`` and ``model.newmark_x`` (and ``model.jerk``) for a
    first step that is not linked to a previous one. With ``moving_base`` the pelvis moves
    as the Params ``base`` say (:data:`trunkdyn.model.eom.BASE_NAMES`; tilt, its rates,
    the origin's acceleration), set with the kinematics, and the Params ``hand`` (p_y, p_z,
    F_y, F_z: a load held in the hands, pelvis frame; zero without one) load the thorax.
    With ``reserves`` a reserve torque at each disc (``model.reserve``, N·m) makes every
    step feasible, at a cost (:func:`reserve_weight`, optimal torque
    ``reserve_torque_N_m``) added to the objective. The objective is the metabolic power
    (``model.power``, eq. 5.18) plus, with ``jerk_weight`` > 0, the translational jerk
    term (``model.jerk_penalty``, :func:`jerk_penalty`).
    """
    import pyomo.environ as pyo

    m = pyo.ConcreteModel(name="trunkdyn_step")
    m.Bp = pyo.RangeSet(0, NB - 1)
    m.theta = pyo.Param(m.Bp, mutable=True, initialize=0.0)
    m.theta_dot = pyo.Param(m.Bp, mutable=True, initialize=0.0)
    m.theta_ddot = pyo.Param(m.Bp, mutable=True, initialize=0.0)
    prev = {}
    for name in STATE:
        setattr(m, f"prev_{name}", pyo.Param(m.Bp, mutable=True, initialize=0.0))
        prev[name] = getattr(m, f"prev_{name}")
    base = None
    if moving_base:
        from ..model.eom import BASE_NAMES

        m.base = pyo.Param(range(len(BASE_NAMES)), mutable=True, initialize=0.0)
        base = [m.base[k] for k in range(len(BASE_NAMES))]
        m.hand = pyo.Param(range(4), mutable=True, initialize=0.0)
        hand = [m.hand[k] for k in range(4)]
    _add_step(m, setup, bounds, cost, [m.theta[b] for b in range(NB)],
              [m.theta_dot[b] for b in range(NB)], [m.theta_ddot[b] for b in range(NB)],
              base=base, hand=hand if moving_base else None,
              reserve_weight=(reserve_weight(setup, cost, reserve_torque_N_m) if reserves
                              else 0.0))
    _newmark(m, prev, dt)
    objective = m.power
    if reserves:
        objective = objective + m.reserve_cost
    if jerk_weight > 0:
        _add_jerk(m, prev, dt)
        m.jerk_penalty = pyo.Expression(expr=jerk_penalty(
            [m.jy_mm_s3[i] for i in range(NB)], [m.jz_mm_s3[i] for i in range(NB)],
            jerk_weight))
        objective = objective + m.jerk_penalty
    m.cost = pyo.Objective(expr=objective, sense=pyo.minimize)
    return m


def set_step_parameters(model, theta, theta_dot, theta_ddot, prev: dict | None = None,
                        base=None, hand=None):
    """Set the step's kinematics (rad, rad/s, rad/s²), the previous state (mm-based) and,
    for a model on a moving pelvis, the pelvis's motion ``base``."""
    if base is not None:
        for k, v in enumerate(base):
            model.base[k].set_value(float(v))
        for k, v in enumerate(hand if hand is not None else np.zeros(4)):
            model.hand[k].set_value(float(v))
    for b in range(NB):
        model.theta[b].set_value(float(theta[b]))
        model.theta_dot[b].set_value(float(theta_dot[b]))
        model.theta_ddot[b].set_value(float(theta_ddot[b]))
    if prev is not None:
        for name in STATE:
            param = getattr(model, f"prev_{name}")
            for b in range(NB):
                param[b].set_value(float(prev[name][b]))
