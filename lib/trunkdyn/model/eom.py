"""Lagrange's equations of motion of the 18-DOF trunk model (eqs. 5.12–5.17).

:func:`derive` builds, with ``sympy``, the kinetic energy T (eq. 5.15), the potential V
(gravity and disc springs, eq. 5.13) and Rayleigh's dissipation D (disc dampers, eq. 5.14)
from the chain of :mod:`.geometry` and the discs of :mod:`.discs`, and differentiates

    E_i = d/dt(∂T/∂q̇_i) − ∂T/∂q_i + ∂V/∂q_i + ∂D/∂q̇_i          (eq. 5.12)

symbolically, with every physical property a symbol, so one derivation serves every
subject. The equations of motion are E(q, q̇, q̈) = Q, the generalised forces of the
muscles (eq. 5.16, :mod:`.muscles_dynamics`). Nothing is pasted in: the expressions are
derived from the library's own kinematics (about a second; kept in the machine's cache
until the modules it is derived from change).

:func:`numeric` compiles the expressions into NumPy functions; :class:`TrunkModel` binds
them to a subject's properties and offers the residual, the mass matrix, the energy and
an unforced forward simulation used by the verification tests.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from . import discs as dk
from . import geometry as geo
from .anthropometry import GRAVITY_M_S2, Subject

__all__ = ["Derivation", "derive", "numeric", "TrunkModel", "PARAM_NAMES", "BASE_NAMES",
           "FIXED_BASE"]

N = geo.N_DOF
NB = geo.N_BODIES

#: Order of the parameter vector of the compiled functions.
PARAM_NAMES: tuple[str, ...] = tuple(
    [f"m{i}" for i in range(NB)] + [f"h{i}" for i in range(NB)]
    + [f"I{i}" for i in range(NB)] + ["g"]
    + [f"{r}{i}" for i in range(NB) for r in ("lxr", "lyr", "thr")]
    + ["k_shear", "k_axial", "k_rot", "c_shear", "c_axial", "c_rot"])


#: The prescribed motion of the pelvis, the model's base, at an instant (order of the base
#: vector): its forward tilt φ from the model's upright pelvis (rad), φ̇ (rad/s), φ̈
#: (rad/s²), and the lab acceleration of its origin forwards and upwards in the sagittal
#: plane (m/s²).
BASE_NAMES: tuple[str, ...] = ("phi", "phi_d", "phi_dd", "base_ay", "base_az")

#: The base vector of a pelvis fixed in space (the dissertation's model).
FIXED_BASE = np.zeros(len(BASE_NAMES))


@dataclass
class Derivation:
    """Symbols and symbolic expressions of the model (see :func:`derive`)."""

    q: list
    qd: list
    qdd: list
    params: list
    kinetic: object
    potential: object
    dissipation: object
    residual: list          # E_i, i = 0…17 (eq. 5.12 without Q)
    mass_matrix: object     # M(q) = ∂E/∂q̈ (sympy Matrix)
    bias: list              # E at q̈ = 0
    extra: dict = field(default_factory=dict)
    base: list = field(default_factory=list)         # symbols of BASE_NAMES
    base_terms: list = field(default_factory=list)   # what a moving pelvis adds to E


#: The source files the derivation is a function of (its cache key, with sympy's version).
DERIVATION_SOURCES = tuple(Path(__file__).parent / f for f in
                           ("eom.py", "geometry.py", "discs.py"))


@lru_cache(maxsize=1)
def derive() -> Derivation:
    """Derive T, V, D and Lagrange's equations symbolically (eqs. 5.12–5.15); the
    derivation is a function of the library's source alone, so it is kept in the machine's
    cache (:func:`trunkdyn.runtime.cache.cached_pickle`, keyed by these modules' text and
    sympy's version) and derived again only when they change."""
    import sympy as sp

    from ..runtime.cache import cached_pickle

    return cached_pickle("derivation", _derive, DERIVATION_SOURCES,
                         {"sympy": sp.__version__})


def _derive() -> Derivation:
    import sympy as sp

    q = list(sp.symbols("q0:18", real=True))
    qd = list(sp.symbols("qd0:18", real=True))
    qdd = list(sp.symbols("qdd0:18", real=True))
    p = {name: sp.Symbol(name, real=True) for name in PARAM_NAMES}
    m = [p[f"m{i}"] for i in range(NB)]
    h = [p[f"h{i}"] for i in range(NB)]
    inertia = [p[f"I{i}"] for i in range(NB)]
    rest = [(p[f"lxr{i}"], p[f"lyr{i}"], p[f"thr{i}"]) for i in range(NB)]
    props = SimpleNamespace(k_axial_N_m=p["k_axial"], k_shear_N_m=p["k_shear"],
                            k_rot_N_m_rad=p["k_rot"], c_axial_N_s_m=p["c_axial"],
                            c_shear_N_s_m=p["c_shear"], c_rot_N_m_s_rad=p["c_rot"])

    def ddt(expr):
        return sum(sp.diff(expr, q[k]) * qd[k] for k in range(N))

    com = geo.centres_of_mass(q, h, [hi / 2 for hi in h], ops=sp)      # eq. 5.7
    vel = [(ddt(gy), ddt(gz)) for gy, gz in com]
    kinetic = sum(m[i] * (vy ** 2 + vz ** 2) / 2 + inertia[i] * qd[geo.theta_index(i)] ** 2 / 2
                  for i, (vy, vz) in enumerate(vel))                     # eq. 5.15
    defs = dk.deformations(q, ops=sp)
    potential = sum(m[i] * p["g"] * com[i][1] for i in range(NB)) \
        + dk.disc_energy(defs, rest, props)                              # eq. 5.13
    rates = [tuple(ddt(c) for c in d) for d in defs]
    dissipation = dk.disc_dissipation(rates, props)                      # eq. 5.14
    # ∂V/∂q and ∂D/∂q̇ by the chain rule through the disc deformations l_d(q)
    # (l̇_d = ∂l_d/∂q · q̇, so ∂D/∂q̇_i = Σ c l̇_d ∂l_d/∂q_i); same result as
    # differentiating V and D directly, in a tenth of the time.
    k_c = (props.k_shear_N_m, props.k_axial_N_m, props.k_rot_N_m_rad)
    c_c = (props.c_shear_N_s_m, props.c_axial_N_s_m, props.c_rot_N_m_s_rad)
    spring = [[k_c[c] * (d[c] - r[c]) for c in range(3)] for d, r in zip(defs, rest)]
    damper = [[c_c[c] * rt[c] for c in range(3)] for rt in rates]
    ddefs = [[[sp.diff(d[c], q[i]) for i in range(N)] for c in range(3)] for d in defs]
    # d/dt(∂T/∂q̇_i) − ∂T/∂q_i for T = Σ ½m|Ġ|² + ½Iθ̇² equals Σ m G̈·∂G/∂q_i + I θ̈ δ_iθ
    # (the mixed partials ∂Ġ/∂q_i = d/dt ∂G/∂q_i commute), with G̈ = J q̈ + (∂Ġ/∂q) q̇.
    # Differentiating the energy itself gives identical equations (tested) but takes
    # ten times longer to derive.
    jac = [[(sp.diff(gy, q[k]), sp.diff(gz, q[k])) for k in range(N)] for gy, gz in com]
    conv = [(ddt(vy), ddt(vz)) for vy, vz in vel]                       # (∂Ġ/∂q) q̇
    mass = sp.zeros(N, N)
    for i in range(N):
        for k in range(i, N):
            mik = sum(m[b] * (jac[b][i][0] * jac[b][k][0] + jac[b][i][1] * jac[b][k][1])
                      for b in range(NB))
            if i == k and i % 3 == 0:
                mik = mik + inertia[i // 3]
            mass[i, k] = mass[k, i] = mik
    bias, residual = [], []
    for i in range(N):
        inertial = sum(m[b] * (conv[b][0] * jac[b][i][0] + conv[b][1] * jac[b][i][1])
                       for b in range(NB))
        gravity = sum(m[b] * p["g"] * jac[b][i][1] for b in range(NB))
        elastic = sum((spring[d][c] + damper[d][c]) * ddefs[d][c][i]
                      for d in range(NB) for c in range(3) if ddefs[d][c][i] != 0)
        bias.append(inertial + gravity + elastic)
        residual.append(sum(mass[i, k] * qdd[k] for k in range(N)) + bias[i])  # eq. 5.12
    base = [sp.Symbol(name, real=True) for name in BASE_NAMES]
    return Derivation(q=q, qd=qd, qdd=qdd, params=[p[k] for k in PARAM_NAMES],
                      kinetic=kinetic, potential=potential, dissipation=dissipation,
                      residual=residual, mass_matrix=mass, bias=bias,
                      extra={"com": com, "deformations": defs}, base=base,
                      base_terms=_base_terms(base, com, vel, jac, m, inertia, p["g"], sp))


def _base_terms(base, com, vel, jac, m, inertia, g, ops) -> list:
    """What a prescribed motion of the pelvis adds to E_i (eq. 5.12 in the moving frame).

    The equations stay in the pelvis frame, which turns by φ(t) (R(φ) as a body's, so its
    up axis is (sin φ, cos φ) in the lab) and whose origin P(t) accelerates. A centre of
    mass at G in that frame accelerates in the lab as R(φ)[G̈ + φ̈ J G − φ̇² G + 2φ̇ J Ġ] + P̈
    with J(y, z) = (z, −y) (J = Rᵀ dR/dφ), and a body's absolute angle is φ + θ. Lagrange's
    equations of the lab-frame energies then read E_i + Σ_b m_b f_b·∂G_b/∂q_i + I_b φ̈ δ_iθb
    = Q_i with f_b = Δa + φ̈ J G_b − φ̇² G_b + 2φ̇ J Ġ_b, where Δa = Rᵀ(P̈ + g e_z) − g e_z is the
    change of the apparent gravity in the pelvis frame (Greenwood 1988, *Principles of
    Dynamics*, §7: the fictitious forces of a rotating, accelerating frame). With the base
    at rest every term is zero. ``ops`` supplies ``sin`` and ``cos``.
    """
    phi, w, wd, ay, az = base
    c, s = ops.cos(phi), ops.sin(phi)
    day = c * ay - s * (az + g)
    daz = s * ay + c * (az + g) - g
    out = []
    for i in range(N):
        e = 0
        for b in range(NB):
            gy, gz = com[b]
            vy, vz = vel[b]
            fy = day + wd * gz - w ** 2 * gy + 2 * w * vz
            fz = daz - wd * gy - w ** 2 * gz - 2 * w * vy
            e = e + m[b] * (fy * jac[b][i][0] + fz * jac[b][i][1])
        if i % 3 == 0:
            e = e + inertia[i // 3] * wd
        out.append(e)
    return out


#: The NumPy functions of :func:`numeric`: name → (arguments, expression) of the derivation.
_FUNCTIONS = {
    "residual": lambda d: ((d.q, d.qd, d.qdd, d.params), d.residual),
    "bias": lambda d: ((d.q, d.qd, d.params), d.bias),
    "mass": lambda d: ((d.q, d.params), d.mass_matrix),
    "kinetic": lambda d: ((d.q, d.qd, d.params), d.kinetic),
    "potential": lambda d: ((d.q, d.params), d.potential),
    "dissipation": lambda d: ((d.q, d.qd, d.params), d.dissipation),
    "base": lambda d: ((d.q, d.qd, d.base, d.params), d.base_terms),
}


@lru_cache(maxsize=None)
def _compiled(name: str):
    import sympy as sp

    args, expr = _FUNCTIONS[name](derive())
    return sp.lambdify(args, expr, "numpy", cse=True)


class _Functions(Mapping):
    """The functions of :func:`numeric`, each compiled when first used (each takes one to
    two seconds, and most callers need one or two of the six)."""

    def __getitem__(self, name: str):
        if name not in _FUNCTIONS:
            raise KeyError(name)
        return _compiled(name)

    def __iter__(self):
        return iter(_FUNCTIONS)

    def __len__(self) -> int:
        return len(_FUNCTIONS)


def numeric() -> Mapping:
    """NumPy functions of (q, qd, qdd, params) compiled from :func:`derive` (with CSE):
    ``residual``, ``bias``, ``mass``, ``kinetic``, ``potential``, ``dissipation``, and
    ``base`` of (q, qd, base, params): the terms a moving pelvis adds to the residual."""
    return _Functions()


def parameter_vector(subject: Subject, rest: np.ndarray,
                     props: dk.DiscProperties = dk.DISC_PROPERTIES,
                     gravity: float = GRAVITY_M_S2) -> np.ndarray:
    """The parameter vector (order :data:`PARAM_NAMES`) of a subject with rest lengths
    ``rest`` (shape (6, 3): l_xr, l_yr, θ_r of the disc below each body)."""
    rest = np.asarray(rest, dtype=float).reshape(NB, 3)
    height = subject.height
    if getattr(subject, "thorax_com_m", None) is not None:
        # h_0 enters the equations only as the thorax's centre of mass h_0/2 (no body is
        # above the thorax): a thorax with head and arms passes twice its CoM height.
        height = height.copy()
        height[0] = 2.0 * subject.thorax_com_m
    return np.concatenate([subject.mass, height, subject.inertia, [gravity],
                           rest.ravel(),
                           [props.k_shear_N_m, props.k_axial_N_m, props.k_rot_N_m_rad,
                            props.c_shear_N_s_m, props.c_axial_N_s_m, props.c_rot_N_m_s_rad]])


@dataclass
class TrunkModel:
    """The equations of motion bound to one subject's properties.

    Parameters
    ----------
    subject : Subject
    rest : array, shape (6, 3)
        Rest shear length, axial length (m) and angle (rad) of the disc below each body.
    props : DiscProperties
    gravity : float
        m/s².
    """

    subject: Subject
    rest: np.ndarray
    props: dk.DiscProperties = dk.DISC_PROPERTIES
    gravity: float = GRAVITY_M_S2

    def __post_init__(self):
        self.params = parameter_vector(self.subject, self.rest, self.props, self.gravity)
        self._f = numeric()

    def residual(self, q, qd, qdd, base=None) -> np.ndarray:
        """E(q, q̇, q̈) of eq. 5.12 without the muscle forces, shape (18,); with ``base``
        (:data:`BASE_NAMES`) on a pelvis moving so (:func:`_base_terms`)."""
        out = np.asarray(self._f["residual"](q, qd, qdd, self.params), dtype=float)
        if base is not None:
            out = out + self.base_terms(q, qd, base)
        return out

    def base_terms(self, q, qd, base) -> np.ndarray:
        """What the pelvis's motion ``base`` (:data:`BASE_NAMES`) adds to the residual."""
        return np.asarray(self._f["base"](q, qd, np.asarray(base, float), self.params),
                          dtype=float)

    def mass_matrix(self, q) -> np.ndarray:
        return np.asarray(self._f["mass"](q, self.params), dtype=float)

    def bias(self, q, qd) -> np.ndarray:
        """E at q̈ = 0: Coriolis, centrifugal, gravity, spring and damper terms."""
        return np.asarray(self._f["bias"](q, qd, self.params), dtype=float)

    def energy(self, q, qd) -> float:
        """Total mechanical energy T + V, J."""
        return float(self._f["kinetic"](q, qd, self.params)
                     + self._f["potential"](q, self.params))

    def accelerations(self, q, qd, forces=None) -> np.ndarray:
        """q̈ solving M(q) q̈ = Q − bias(q, q̇) (forward dynamics)."""
        rhs = -self.bias(q, qd)
        if forces is not None:
            rhs = rhs + forces
        return np.linalg.solve(self.mass_matrix(q), rhs)

    def simulate(self, q0, qd0, duration_s: float, *, rtol: float = 1e-11,
                 atol: float = 1e-13, n_out: int = 201):
        """Unforced forward simulation (``scipy.integrate.solve_ivp``, DOP853).

        Returns (t, q, qd) with shapes (n_out,), (n_out, 18), (n_out, 18).
        """
        from scipy.integrate import solve_ivp

        def f(_t, u):
            return np.concatenate([u[N:], self.accelerations(u[:N], u[N:])])

        t_eval = np.linspace(0.0, duration_s, n_out)
        sol = solve_ivp(f, (0.0, duration_s), np.concatenate([q0, qd0]), method="DOP853",
                        rtol=rtol, atol=atol, t_eval=t_eval)
        if not sol.success:
            from ..errors import SolverError
            raise SolverError(f"forward simulation failed: {sol.message}")
        return sol.t, sol.y[:N].T, sol.y[N:].T
