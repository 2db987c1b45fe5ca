"""Stability-constrained recruitment (Franklin & Granata 2007, Zeinali-Davarani et al.
2008): the simultaneous cycle of :mod:`.schemes` with, at every step, the stability index
(the smallest eigenvalue of the condensed rotational stiffness,
:mod:`trunkdyn.model.stiffness`) at least a margin m (``model.stability_margin``, N·m/rad).

A smooth formulation Ipopt can take. The index is λ_min of the condensed stiffness
S = H_θθ − H_θt H_tt⁻¹ H_tθ = Eᵀ H E with E = [I; T] (18 × 6) and T = −H_tt⁻¹ H_tθ, the
translations' equilibrium response to the rotations. Per step

    Eᵀ H E − L D Lᵀ = m I,   L unit lower triangular (6 × 6), D diagonal ≥ 0
                             (21 variables, L's 15 and D's 6, and 21 equalities per step)

H = H₀(q) + Σ_k F_k G_k(q), G_k = (q_gain/L_k) ∇L_k∇L_kᵀ + ∇²L_k, is linear in the
tensions F_k = f_o,k α_k g_k(L_k, L̇_k) (eq. 5.10) and depends on the translations only
through the geometry (millimetres against 2–20 cm moment arms).
:func:`solve_constrained` freezes H₀, G_k, T and the tension per unit activation f_o g_k
at the current iterate (parameters of the NLP: the rows are then linear in the activations
and polynomial only in L and D), solves, and re-freezes at the new iterate until the exact index
(recomputed with NumPy from the solution's own geometry and tensions) is at least the
margin less :data:`INDEX_TOL_N_M_RAD` at every step; no other exit returns a solution.
Where the exact index still falls short, the next frozen problem asks for the margin plus
that shortfall (half of it at the first re-freeze, :data:`FIRST_RAISE`), so the frozen
target ends above the margin by ``margin_raised_by`` of the solution. From the second
re-freeze on, the freeze point moves only half-way to the new solution
(:data:`RELAXATION`). Two approximations make the frozen index differ from the exact one
away from the freeze point: for any T, Eᵀ H E ⪰ S (the Schur complement is the minimum
over T, with equality at T = −H_tt⁻¹ H_tθ), so a frozen T overstates the index where the
tensions moved; and the frozen f_o g misses how the tensions change with the lengths and
rates (a few hundredths to tenths of a N·m/rad, either sign, as measured). The exact index
is the criterion.

Why it is built so (each alternative with its measurements: docs/decisions.md, the
"Stability constraint" entries; solve times: benchmarks/README.md, "Stability-constrained
cycles"):

- The condensed 6 × 6 stiffness with frozen terms, not the exact constraint on the whole
  18 × 18 Hessian: the exact constraint's Jacobian holds third derivatives of the 105
  muscle paths and costs many times the model's own, and a frozen 18 × 18 form was as slow
  in Ipopt's linear algebra.
- The tension per unit activation frozen with the geometry: the rows are linear in the
  activations, so Ipopt's Hessian holds no second derivatives of the 105 Hill tensions.
  What the re-freezes then correct is mostly the tension per unit activation moving with
  the translations and their rates (eq. 5.10's force–length and force–velocity factors),
  not the frozen T (measured at the worst step of a first frozen solve).
- Re-frozen half-way from the second re-freeze on: re-frozen at each new solution itself,
  the shortfall can alternate from one re-freeze to the next without converging.
- L D Lᵀ, not the Cholesky factor L Lᵀ: where the index reaches the margin a pivot
  vanishes, and the rows' derivative in it, 2 L_ii with the Cholesky factor, vanishes
  with it (the binding rows degenerate), while with L D Lᵀ it is l_i l_iᵀ. That lets a
  re-frozen solve start from the last primal-dual point with a small barrier
  (:data:`REFREEZE_OPTIONS`).

Since the exact index is ≥ the margin at every step of a returned cycle, each is a
feasible point of the exactly constrained problem: its cost bounds that problem's optimum
from above (the unconstrained optimum bounds it from below), and the index above the
margin says how far from tight it may be; another sequence of frozen problems may end at
another feasible point. An exact T (the 72 equations H_tt T = −H_tθ per step, with T as
variables) would remove the re-freezes; not built.

The feasible set is a subset of the unconstrained one, so the constrained optimum cannot
cost less (a test checks it). Ipopt starts from the unconstrained optimum, with L and D
the factors of Eᵀ H E − mI shifted to be positive definite where it is not.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ..errors import SolverError
from ..model import actuation as act
from ..model import geometry as geo
from ..model import stiffness as sk
from .cycle_nlp import CycleNLP

__all__ = ["augmented_step", "solve_constrained", "frozen_terms", "step_tensions",
           "INDEX_TOL_N_M_RAD", "MAX_OUTER", "RELAXATION", "FIRST_RAISE",
           "BARRIER_OPTIONS", "REFREEZE_OPTIONS"]

NB = geo.N_BODIES
N = geo.N_DOF
#: N·m/rad, shortfall of the exact smallest index below the margin at which the sequence
#: stops (Ipopt's constraint tolerance, constr_viol_tol 1e-4, is of this order).
INDEX_TOL_N_M_RAD = 1e-3
#: Most re-freezes before the sequence is declared not converged.
MAX_OUTER = 8
#: From the second re-freeze on, the geometry is frozen half-way between the last frozen
#: point and the new solution (under-relaxation; trunkdyn choice, measured: re-frozen at
#: the new solution itself, one subject's shortfall alternated without converging;
#: docs/decisions.md, "Stability constraint: re-freezes").
RELAXATION = 0.5
#: Share of the first shortfall added to the margin of the first re-frozen solve (trunkdyn
#: choice, measured: docs/decisions.md, "Stability constraint: frozen tension per unit
#: activation"): the first re-freeze moves the freeze point from the unconstrained optimum
#: to the first constrained solution, and the gap between the frozen and the exact index
#: after it is a fraction of the first gap.
FIRST_RAISE = 0.5
#: Ipopt's barrier in the frozen solves (trunkdyn choice, measured: docs/decisions.md,
#: "Stability constraint: Ipopt's options"): monotone from μ = 1e-2, as the weaker-muscle
#: continuations, and the start (the unconstrained optimum, many activations at 0) pushed
#: 1e-4 inside its bounds instead of Ipopt's 1e-2.
BARRIER_OPTIONS = {"ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-2,
                   "ipopt.bound_push": 1e-4, "ipopt.bound_frac": 1e-4}
#: Ipopt options of a re-frozen solve, started from the last solve's primal-dual point
#: (trunkdyn choice, measured: docs/decisions.md, "Stability constraint: L D Lᵀ factors"):
#: the per-step scheme's warm start (:data:`.schemes.WARM_OPTIONS`), an adaptive barrier
#: from μ = 1e-4 with the point and its bound multipliers pushed 1e-4 inside their bounds.
REFREEZE_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-4,
                    "ipopt.warm_start_mult_bound_push": 1e-4, "ipopt.mu_init": 1e-4,
                    "ipopt.mu_strategy": "adaptive"}
_TRI = [(i, j) for i in range(NB) for j in range(i + 1)]
_TRI_I = np.array([i for i, _ in _TRI])
_TRI_J = np.array([j for _, j in _TRI])


def _state(x, p, pos):
    """q and q̇ (SI) of a step from its decision vector and parameters."""
    q, qd = [None] * N, [None] * N
    for b in range(NB):
        q[geo.theta_index(b)], qd[geo.theta_index(b)] = p[pos["theta"][b]], p[pos["theta_dot"][b]]
        q[geo.y_index(b)], q[geo.z_index(b)] = 1e-3 * x[pos["y_mm"][b]], 1e-3 * x[pos["z_mm"][b]]
        qd[geo.y_index(b)] = 1e-3 * x[pos["vy_mm_s"][b]]
        qd[geo.z_index(b)] = 1e-3 * x[pos["vz_mm_s"][b]]
    return q, qd


def step_tensions(setup, pos, x, p, ops):
    """Hill tension (eq. 5.10) of every muscle at a step's decision vector, N."""
    q, qd = _state(x, p, pos)
    h = setup.subject.height
    out = []
    for k, (bodies, local) in enumerate(zip(setup.muscles.point_body, setup.muscles.point_local)):
        pts = act.path_points(q, h, bodies, local, ops)
        jac = act.path_jacobians(q, h, bodies, local, ops)
        length = act.path_length(pts, ops)
        rate = act.path_length_rate(pts, jac, qd, ops)
        out.append(act.hill_tension(x[pos["alpha"][k]], setup.f_max_N[k], length, rate,
                                    setup.rest_length_m[k], setup.hill, ops=ops))
    return out


def _vech(m) -> np.ndarray:
    return np.asarray(m)[..., _TRI_I, _TRI_J]


def frozen_terms(hm: sk.HessianModel, q, tension_N) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) with vech(Eᵀ H(F) E) = A F + b at posture q, E = [I; T] frozen at the
    tensions ``tension_N`` (module docstring): b = vech(Eᵀ H₀ E), A[:, k] = vech(Eᵀ G_k E),
    shapes (21, n) and (21,), N·m/rad."""
    lengths, jac, per = hm.per_muscle(q)
    g = hm.gain * np.einsum("k,ki,kj->kij", 1.0 / lengths, jac, jac) + per
    h0 = hm.passive(q)
    h = h0 + np.einsum("k,kij->ij", tension_N, g)
    rot, tr = sk.ROTATIONS, sk.TRANSLATIONS
    e = np.zeros((N, NB))
    e[rot, np.arange(NB)] = 1.0
    e[tr] = -np.linalg.solve(h[np.ix_(tr, tr)], h[np.ix_(tr, rot)])
    return _vech(np.einsum("ia,kij,jb->kab", e, g, e)).T, _vech(e.T @ h0 @ e)


def augmented_step(problem):
    """The step NLP (:class:`~.step_nlp.CasadiNLP`) with the 21 factor variables (L's strict
    lower triangle and D on the diagonal, row by row) appended to x, the frozen terms of
    :func:`_frozen_params` (A·diag(f_o g), 21 × n, and b) appended to p and
    A·diag(f_o g)·α + b − L D Lᵀ (lower triangle) appended to g; the margin enters
    only through the bounds of those rows (= m I), so one translation (cached on
    ``problem``) serves every margin."""
    import casadi as ca

    cached = problem.__dict__.get("_stability_step")
    if cached is not None:
        return cached
    base = problem.nlp
    x, p, f, g = (base._nlp[k] for k in ("x", "p", "f", "g"))
    n_m, n_t = problem.setup.n_muscles, len(_TRI)
    c = ca.SX.sym("factors", n_t)
    a = ca.SX.sym("A", n_t * n_m)
    b = ca.SX.sym("b", n_t)
    # E^T H E - mI = L D L^T, L unit lower triangular (its strict lower triangle in c) and
    # D diagonal >= 0 (the diagonal entries of c): where the index reaches the margin, the
    # rows' derivative with respect to the vanishing pivot d is l l^T, not 0 (module
    # docstring)
    lmat, dvec = ca.SX.eye(NB), ca.SX(NB, 1)
    for k, (i, j) in enumerate(_TRI):
        if i == j:
            dvec[i] = c[k]
        else:
            lmat[i, j] = c[k]
    llt = ca.mtimes([lmat, ca.diag(dvec), lmat.T])
    alpha = ca.vertcat(*[x[i] for i in problem.pos["alpha"]])
    tension = ca.vertcat(*step_tensions(problem.setup, problem.pos, x, p, ca))
    # eq. 5.10 is f_o α g(L, L̇): the tension per unit activation, f_o g, is frozen with H₀,
    # G_k and T, so the rows are linear in the activations (no second derivatives)
    per_activation = ca.substitute(tension, alpha, ca.DM.ones(n_m))
    extra = ca.mtimes(ca.reshape(a, n_t, n_m), alpha) + b \
        - ca.vertcat(*[llt[i, j] for i, j in _TRI])
    aug = copy.copy(base)
    for name in ("_hess", "_obj", "_con", "_jac", "_linked_jac"):
        aug.__dict__.pop(name, None)
    aug._solvers, aug._derived = {}, None          # the base's are for the smaller NLP
    xa, pa = ca.vertcat(x, c), ca.vertcat(p, a, b)
    ga = ca.vertcat(g, extra)
    aug._nlp = {"x": xa, "p": pa, "f": f, "g": ga}
    aug.function = ca.Function("model_stable", [xa, pa], [f, ga], ["x", "p"], ["f", "g"])
    aug.variables = list(base.variables) + [None] * n_t
    aug.params = list(base.params) + [None] * (n_t * n_m + n_t)
    diag = np.array([i == j for i, j in _TRI])
    aug.lbx = np.concatenate([base.lbx, np.where(diag, 0.0, -np.inf)])
    aug.ubx = np.concatenate([base.ubx, np.full(n_t, np.inf)])
    aug.lbg = np.concatenate([base.lbg, np.zeros(n_t)])
    aug.ubg = np.concatenate([base.ubg, np.zeros(n_t)])
    aug.n_base_x, aug.n_base_g, aug.n_base_p = int(x.size1()), int(g.size1()), int(p.size1())
    aug.alpha_index = np.asarray(problem.pos["alpha"], int)
    aug.tension = ca.Function("tension", [x, p], [tension])
    aug.tension_per_activation = ca.Function("tension_per_activation", [x, p],
                                             [per_activation])
    aug.hessian_model = sk.HessianModel(problem.setup)
    aug._solvers = {}
    problem.__dict__["_stability_step"] = aug
    return aug


def _margin_rows(margin: float) -> np.ndarray:
    """m I in the lower-triangle order of the constraint rows."""
    return np.array([margin if i == j else 0.0 for i, j in _TRI])


def _cycle(problem, aug, n: int, options, periodic: bool = False):
    """The compiled chain of ``n`` augmented steps (cached per length, options and
    closure; ``periodic``: a closed cycle, as :func:`~.schemes.solve_simultaneous`)."""
    from . import schemes as sc

    opts = {**sc.CYCLE_OPTIONS, **BARRIER_OPTIONS, **(options or {})}
    cache = problem.__dict__.setdefault("_stability_chains", {})
    key = (n, tuple(sorted(opts.items())), periodic)
    if key not in cache:
        links = [(problem.pos[f"prev_{name}"], problem.pos[name]) for name in sc.STATE]
        cache[key] = CycleNLP(aug, links, n, opts, periodic=periodic)
    return cache[key]


def _postures(problem, x, params) -> np.ndarray:
    """q (n_steps, 18) of decision vectors ``x`` (translations) and ``params`` (angles)."""
    q = np.zeros((x.shape[0], N))
    q[:, 0::3] = params[:, problem.pos["theta"]]
    q[:, 1::3] = 1e-3 * x[:, problem.pos["y_mm"]]
    q[:, 2::3] = 1e-3 * x[:, problem.pos["z_mm"]]
    return q


def _linked(problem, params, x):
    out = params.copy()
    from . import schemes as sc

    for name in sc.STATE:
        out[1:, problem.pos[f"prev_{name}"]] = x[:-1, problem.pos[name]]
    return out


def exact_index(problem, x, params) -> np.ndarray:
    """The stability index (N·m/rad) of every step of decision vectors ``x``, from the
    exact Hessian (NumPy; :class:`~trunkdyn.model.stiffness.HessianModel`)."""
    aug = augmented_step(problem)
    params = _linked(problem, params, x)
    q = _postures(problem, x, params)
    return np.array([sk.analyse(aug.hessian_model.hessian(
        q[t], np.array(aug.tension(x[t], params[t])).ravel())).index_N_m_rad
        for t in range(x.shape[0])])


def _frozen_params(problem, aug, x, params) -> np.ndarray:
    """Per step: the base parameters, then A·diag(f_o g) (21 × n, column-major) and b of
    :func:`frozen_terms` at the step's posture and tensions, N·m/rad per unit activation."""
    q = _postures(problem, x, params)
    rows = []
    for t in range(x.shape[0]):
        f = np.array(aug.tension(x[t], params[t])).ravel()
        a, b = frozen_terms(aug.hessian_model, q[t], f)
        unit = np.array(aug.tension_per_activation(x[t], params[t])).ravel()
        rows.append(np.concatenate([params[t], (a * unit).ravel(order="F"), b]))
    return np.array(rows)


def _factor_start(aug, x, pf, margin) -> np.ndarray:
    """L D Lᵀ factors of A α + b − mI at the starting points, shifted where needed: per
    step the strict lower triangle of the unit L with D on the diagonal, in row order."""
    n_t, n_m = len(_TRI), aug.tension.size1_out(0)
    out = np.zeros((x.shape[0], n_t))
    for t in range(x.shape[0]):
        nb = aug.n_base_p
        a = pf[t, nb:nb + n_t * n_m].reshape(n_t, n_m, order="F")
        v = a @ x[t, aug.alpha_index] + pf[t, nb + n_t * n_m:]
        m = np.zeros((NB, NB))
        m[_TRI_I, _TRI_J] = v
        m = m + np.tril(m, -1).T - margin * np.eye(NB)
        lam = np.linalg.eigvalsh(m)[0]
        if lam < 1e-3:
            m = m + (1e-3 - lam) * np.eye(NB)
        chol = np.linalg.cholesky(m)                 # m = C Cᵀ, C = L diag(c_ii)
        pivot = np.diag(chol).copy()
        factors = chol / pivot                        # unit L: C's columns over c_ii
        factors[np.diag_indices(NB)] = pivot ** 2     # D = diag(c_ii²)
        out[t] = _vech(factors)
    return out


def solve_constrained(problem, kin, margin: float, *, x0=None, options: dict | None = None):
    """The simultaneous cycle under the stability constraint (module docstring).

    ``x0`` (n_steps, nx) is the starting point, typically the unconstrained optimum.
    Returns a :class:`~.schemes.CycleSolution` over the model's variables, with the
    number of re-freezes in ``extra``. A cycle Ipopt cannot solve raises
    :class:`~trunkdyn.errors.SolverError` naming the subject and the step whose margin
    is furthest from reached.
    """
    from . import schemes as sc, starts

    params = starts.cycle_params(problem, kin)
    n = params.shape[0]
    if x0 is None:
        x0 = sc.solve_simultaneous(problem, kin).x
    x = np.asarray(x0, float)
    start = time.perf_counter()
    aug = augmented_step(problem)
    periodic = sc.is_closed_cycle(kin)
    cycle = _cycle(problem, aug, n, options, periodic)
    lbx, ubx, lbg, ubg = (np.tile(v, (n, 1)) for v in (aug.lbx, aug.ubx, aug.lbg, aug.ubg))
    nb, ng = aug.n_base_x, aug.n_base_g
    if not periodic:
        lbx[0, :nb], ubx[0, :nb], lbg[0, :ng], ubg[0, :ng] = sc.first_step_bounds(problem)
    iters, factors, res, target = 0, None, None, float(margin)
    for outer in range(1, MAX_OUTER + 1):
        lbg[:, ng:] = ubg[:, ng:] = _margin_rows(target)
        pf = _frozen_params(problem, aug, x, params)
        if res is None:
            factors = _factor_start(aug, x, pf, margin)
            res = cycle.solve(np.hstack([x, factors]), pf, lbx, ubx, lbg, ubg)
        else:
            # a re-frozen solve starts from the last primal-dual solution with a small
            # barrier (REFREEZE_OPTIONS; module docstring)
            warm = _cycle(problem, aug, n, {**(options or {}), **REFREEZE_OPTIONS}, periodic)
            res = warm.solve(np.hstack([x, factors]), pf, lbx, ubx, lbg, ubg,
                             lam_g0=res.lam_g, lam_x0=res.lam_x)
        iters += res.iterations
        if not res.success:
            _fail(problem, kin, res, params, margin)
        solved = res.x[:, :nb]
        moved = np.max(np.abs(_postures(problem, solved, params) - _postures(problem, x, params)))
        factors = res.x[:, nb:]
        shortfall = margin - exact_index(problem, solved, params).min()
        if shortfall < INDEX_TOL_N_M_RAD:      # the exact index reaches the margin
            x = solved
            break
        # the next freeze: the new solution (first re-freeze), then half-way to it
        x = solved if outer == 1 else x + RELAXATION * (solved - x)
        # The frozen index differs from the exact one where the tensions and the posture
        # moved since the freeze (module docstring): ask the next frozen problem for the
        # shortfall more, at every step (without the raise, or raised at the short steps
        # only, the sequence did not settle: docs/decisions.md, "Stability constraint:
        # re-freezes").
        target += (FIRST_RAISE if outer == 1 else 1.0) * shortfall + INDEX_TOL_N_M_RAD
    else:
        raise SolverError(
            f"stability-constrained cycle, subject {problem.setup.subject.id}: after "
            f"{MAX_OUTER} re-freezes of the geometry the smallest stability index is still "
            f"{shortfall:.3g} N*m/rad below the margin (the posture moved by {moved:.3g} m "
            f"in the last)")
    elapsed = time.perf_counter() - start
    sol = sc.CycleSolution("simultaneous+stability", x, [res.status] * n, np.full(n, iters),
                           np.full(n, elapsed / n), res.objective, look_ahead=np.full(n, n))
    sol.refreezes = outer
    sol.margin_raised_by = target - margin
    return sol


def _fail(problem, kin, res, params, margin):
    """SolverError naming the step whose stability index is furthest below the margin."""
    x = res.x[:, :augmented_step(problem).n_base_x]
    index = exact_index(problem, x, params)
    worst = int(np.argmin(index))
    t_s = float(kin["time"].values[worst])
    raise SolverError(
        f"stability-constrained cycle, subject {problem.setup.subject.id}: the margin "
        f"{margin:g} N*m/rad was not reached: Ipopt says {res.status} after "
        f"{res.iterations} iterations; at its last point step {worst + 1} (t = {t_s:.3f} s) "
        f"has the smallest stability index, {index[worst]:.3g} N*m/rad")
