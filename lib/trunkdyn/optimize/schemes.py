"""The two solution schemes over a flexion–extension cycle, and their results.

- **per-step** (the dissertation's): one small NLP per time step, solved in order, each
  warm-started from the previous step's solution and linked to it by Newmark's rule.
- **simultaneous**: the same per-step model chained over all steps and solved as one NLP
  (:class:`~.cycle_nlp.CycleNLP`), so early steps can anticipate later ones.

The simultaneous scheme closes a cyclic movement: its first step is linked to its last as
every step to its predecessor, so the cycle ends in the state it starts in, rates
included. The per-step scheme, and the simultaneous one for an open movement, start from
rest in the translations (velocities and accelerations zero, no link to a previous step);
the rotations are the measured ones.

Every solve reports Ipopt's status. A step that Ipopt does not solve is a
:class:`~trunkdyn.errors.SolverError` naming the step, the time and the reason; no numbers
are returned for a cycle that failed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SolverError
from ..model import actuation as act
from ..model import geometry as geo
from ..model.anthropometry import BODIES, DISCS
from ..model.newton_euler import newton_euler_residual
from ..model.statics import disc_loads, s1_loads, turn_s1_loads
from .cycle_nlp import CycleNLP
from .ipopt import SolveResult
from ..config import DEFAULTS
from .problem import StepProblem, step_problem
from .starts import (base_arrays, cycle_params, hand_arrays, initial_guess,
                     kinematics_arrays, predicted_start, set_previous)
from .formulation import STATE, jerk_penalty, reserve_forces

__all__ = ["StepProblem", "step_problem", "CycleSolution", "solve_per_step",
           "solve_simultaneous", "evaluate_solution", "to_dataset", "SCHEMES",
           "is_closed_cycle", "jerk_penalty_of"]

SCHEMES = ("per-step", "simultaneous")

#: Ipopt options for the whole-cycle problem: the adaptive barrier update takes fewer
#: iterations than the monotone one, to the same optimum (benchmarks/README.md).
CYCLE_OPTIONS = {"ipopt.mu_strategy": "adaptive"}
#: Ipopt options for per-step solves after the first: start from the previous step's
#: primal-dual solution with a small initial barrier parameter, updated adaptively, which
#: saves iterations over a cold start. Starting points and multipliers are pushed 1e-4
#: inside their bounds: closer (1e-6), the first iteration is blocked by the bounds and a
#: few steps take many more iterations (iteration counts: benchmarks/README.md).
WARM_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-4,
                "ipopt.warm_start_mult_bound_push": 1e-4, "ipopt.mu_init": 1e-4,
                "ipopt.mu_strategy": "adaptive"}
#: Ipopt options of the per-step scheme's look-ahead windows.
WINDOW_OPTIONS = {"ipopt.mu_strategy": "adaptive"}
#: Longest look-ahead the per-step scheme tries for a step it cannot otherwise solve.
MAX_LOOK_AHEAD_STEPS = 16
NB = geo.N_BODIES
_RATES = ("vy_mm_s", "ay_mm_s2", "vz_mm_s", "az_mm_s2")


@dataclass
class CycleSolution:
    """Decision vectors of every step and how each solve went."""

    scheme: str
    x: np.ndarray                       # (n_steps, nx)
    status: list
    iterations: np.ndarray
    solve_s: np.ndarray                 # wall time per step (per-step) or total (simultaneous)
    objective: float
    look_ahead: np.ndarray | None = None  # steps each per-step solve looked ahead
    lam_g: np.ndarray | None = None       # (n_steps, ng) multipliers (simultaneous scheme)
    lam_x: np.ndarray | None = None       # (n_steps, nx) bound multipliers (simultaneous)


#: How the first step starts: "rest" (translational velocities and accelerations zero) or
#: "free" (within their bounds, as every unknown of Appendix B's first step).
FIRST_STEP = "rest"


def first_step_bounds(problem: StepProblem, first: str | None = None):
    """Bounds of the first step: no link to a previous step; translational rates at rest
    or free within their bounds (:data:`FIRST_STEP`)."""
    nlp, pos = problem.nlp, problem.pos
    lbx, ubx = nlp.lbx.copy(), nlp.ubx.copy()
    if (FIRST_STEP if first is None else first) == "rest":
        for name in _RATES:
            lbx[pos[name]] = ubx[pos[name]] = 0.0
    lbg, ubg = nlp.lbg.copy(), nlp.ubg.copy()
    lbg[pos["newmark"]], ubg[pos["newmark"]] = -np.inf, np.inf
    return lbx, ubx, lbg, ubg


def _fail(problem, kin, step: int, res: SolveResult, scheme: str):
    t = float(kin["time"].values[step])
    raise SolverError(
        f"{scheme} scheme, subject {problem.setup.subject.id}: step {step + 1} "
        f"(t = {t:.3f} s) was not solved: Ipopt says {res.status} after {res.iterations} "
        f"iterations; largest constraint violation {res.max_violation:.3g}")


def solve_per_step(problem: StepProblem, kin, *, warm_start: bool = True,
                   look_ahead_steps: int = DEFAULTS.muscle_forces.look_ahead_steps,
                   progress: bool = False) -> CycleSolution:
    """The dissertation's scheme: step after step, each warm-started from the last.

    Parameters
    ----------
    problem : StepProblem
    kin : xarray.Dataset
        The cycle's kinematics (``theta``, ``theta_dot``, ``theta_ddot`` over ``time``).
    warm_start : bool
        Start each solve from the previous solution and its multipliers.
    look_ahead_steps : int
        Steps each solve looks ahead (``muscle_forces.look_ahead_steps``, default 8). With
        1 every step minimises its own metabolic power alone, as Appendix B does; with
        h > 1 it minimises the power of steps t … t+h−1 under the same constraints and
        keeps step t (the last window keeps all its steps). 8 because Appendix B's single
        step, linked by Newmark's rule under its rate bounds, drives the translational
        velocities to their bounds within a few steps and then cannot satisfy the equations
        of motion, and shorter windows fail too (docs/decisions.md, "Per-step look-ahead").
    progress : bool
        Show the steps solved so far on standard error.
    """
    h = int(look_ahead_steps)
    if h < 1:
        raise InputError(f"the per-step look-ahead must be at least 1 step, got {look_ahead_steps}")
    th = kinematics_arrays(kin)[0]
    from ..runtime.progress import progress_bar

    with progress_bar(th.shape[0], progress, f"subject {problem.setup.subject.id}") as bar:
        if h == 1 or th.shape[0] <= 1:
            return _solve_greedy(problem, kin, warm_start=warm_start, bar=bar)
        return _solve_receding(problem, kin, min(h, th.shape[0]), warm_start=warm_start,
                               bar=bar)


def _solve_greedy(problem: StepProblem, kin, *, warm_start: bool, bar) -> CycleSolution:
    params = cycle_params(problem, kin)
    n = params.shape[0]
    nlp = problem.nlp
    xs, status, iters, times = [], [], [], []
    first = first_step_bounds(problem)
    x0 = initial_guess(problem, kin.isel(time=[0]))[0]
    lam_g = lam_x = None
    total = 0.0
    for t in range(n):
        p = params[t].copy()
        if xs:
            set_previous(problem, p, xs[-1])
        kw = {}
        if t == 0:
            kw = dict(zip(("lbx", "ubx", "lbg", "ubg"), first))
        elif warm_start:
            kw = {"lam_g0": lam_g, "lam_x0": lam_x, "options": WARM_OPTIONS}
        start = time.perf_counter()
        res = nlp.solve(x0, p=p, write_back=False, **kw)
        times.append(time.perf_counter() - start)
        if not res.success:
            _fail(problem, kin, t, res, "per-step")
        xs.append(res.x)
        status.append(res.status)
        iters.append(res.iterations)
        total += res.objective
        x0, lam_g, lam_x = res.x, res.lam_g, res.lam_x
        bar.update(1)
    return CycleSolution("per-step", np.array(xs), status, np.array(iters), np.array(times),
                         total, look_ahead=np.ones(n, int))


def _chain(problem: StepProblem, n_steps: int, options: dict | None = None,
           periodic: bool = False):
    """The compiled chain of ``n_steps`` steps (built once per problem, length, options,
    closure: ``periodic`` links the first step to the last)."""
    cache = problem.__dict__.setdefault("_chains", {})
    key = (n_steps, None if not options else tuple(sorted(options.items())), periodic)
    if key not in cache:
        links = [(problem.pos[f"prev_{name}"], problem.pos[name]) for name in STATE]
        cache[key] = CycleNLP(problem.nlp, links, n_steps, options=options, periodic=periodic)
    return cache[key]


def is_closed_cycle(kin) -> bool:
    """Whether the kinematics are one whole closed cycle (``periodic`` attribute of
    :func:`trunkdyn.model.motion.resample_cycle`, and all of its ``n_steps`` steps, not a
    part of them): the simultaneous scheme then links its first step to its last (the
    cycle closes in the translations and their rates), and otherwise starts from rest."""
    whole = kin.sizes.get("time") == int(kin.attrs.get("n_steps", -1))
    return bool(int(kin.attrs.get("periodic", 0))) and whole


def _chain_bounds(problem: StepProblem, n_steps: int, first: bool):
    nlp = problem.nlp
    b = [np.tile(v, (n_steps, 1)) for v in (nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg)]
    if first:
        for arr, row in zip(b, first_step_bounds(problem)):
            arr[0] = row
    return b


def _solve_receding(problem: StepProblem, kin, h: int, *, warm_start: bool,
                    bar) -> CycleSolution:
    """Per-step scheme with a look-ahead of ``h`` steps (a receding horizon).

    Each window starts at the next step to keep; near the end of the cycle the window
    (always ``h`` steps, one compiled solver) ends at the last step and its already kept
    steps are fixed. A step whose window cannot be solved is retried with the look-ahead
    doubled, up to :data:`MAX_LOOK_AHEAD_STEPS` steps.
    """
    th, thd, _ = kinematics_arrays(kin)
    params = cycle_params(problem, kin)
    n = params.shape[0]
    cur = initial_guess(problem, kin)     # best guess per step: kept, planned or initial
    planned = 0                           # steps [0, planned) of cur come from solves
    xs, status, iters, times, used = [], [], [], [], []
    objective = 0.0
    lam = None
    t = 0
    while t < n:
        size, spent = h, 0.0
        while True:
            lo = min(t, n - size)
            for k in range(max(planned, lo + 1), lo + size):   # extend the plan
                cur[k] = predicted_start(problem, cur[k - 1], th[k], thd[k])
            p = params[lo:lo + size].copy()
            if lo > 0:
                set_previous(problem, p[0], xs[lo - 1])
            lbx, ubx, lbg, ubg = _chain_bounds(problem, size, first=lo == 0)
            for k in range(t - lo):                  # steps already kept stay as kept
                lbx[k] = ubx[k] = xs[lo + k]
            warm = warm_start and lam is not None and lam[0].shape[0] == size
            solver = _chain(problem, size, WARM_OPTIONS if warm else WINDOW_OPTIONS)
            start = time.perf_counter()
            res = solver.solve(cur[lo:lo + size], p, lbx, ubx, lbg, ubg,
                               lam_g0=lam[0] if warm else None,
                               lam_x0=lam[1] if warm else None)
            spent += time.perf_counter() - start
            if res.success:
                break
            if size >= min(MAX_LOOK_AHEAD_STEPS, n):
                _fail(problem, kin, t, res, f"per-step (look-ahead {size} steps)")
            size, lam = min(2 * size, MAX_LOOK_AHEAD_STEPS, n), None
        cur[lo:lo + size] = res.x
        planned = max(planned, lo + size)
        keep = range(t, n) if lo + size >= n else range(t, t + 1)
        for k in keep:
            xs.append(res.x[k - lo])
            status.append(res.status)
            iters.append(res.iterations)
            times.append(spent / len(keep))
            used.append(size)
            objective += problem.nlp.evaluate(res.x[k - lo], params[k])[0]   # eq. 5.18
        t = keep[-1] + 1
        bar.update(len(keep))
        # multipliers of the next window (h steps from t): this window's, shifted
        lam = None
        if warm_start and t < n and size == h and min(t, n - h) == lo + 1:
            lam = (np.vstack([res.lam_g[1:], res.lam_g[-1:]]),
                   np.vstack([res.lam_x[1:], res.lam_x[-1:]]))
    return CycleSolution("per-step", np.array(xs), status, np.array(iters),
                         np.array(times), objective, look_ahead=np.array(used))


def solve_simultaneous(problem: StepProblem, kin, *, x0=None, options: dict | None = None,
                       multipliers=None) -> CycleSolution:
    """The whole cycle as one NLP (see :class:`~.cycle_nlp.CycleNLP`): a closed cycle
    (:func:`is_closed_cycle`) with its first step linked to its last, end state = start
    state, rates included; an open one from rest (:func:`first_step_bounds`).

    ``x0`` (n_steps, nx) is the start (default :func:`~.starts.initial_guess`); with
    ``multipliers`` (``lam_g``, ``lam_x`` of a solution of the same shape, e.g. a
    neighbouring cycle's) the solve starts from that primal-dual point under
    :data:`WARM_OPTIONS`. The solution carries its own multipliers."""
    params = cycle_params(problem, kin)
    n = params.shape[0]
    start = time.perf_counter()
    periodic = is_closed_cycle(kin)
    warm = WARM_OPTIONS if multipliers is not None else {}
    cycle = _chain(problem, n, {**CYCLE_OPTIONS, **warm, **(options or {})},
                   periodic=periodic)
    if x0 is None:
        x0 = initial_guess(problem, kin)
    lam_g0, lam_x0 = (None, None) if multipliers is None else multipliers
    res = cycle.solve(x0, params, *_chain_bounds(problem, n, first=not periodic),
                      lam_g0=lam_g0, lam_x0=lam_x0)
    elapsed = time.perf_counter() - start
    if not res.success:
        raise SolverError(
            f"simultaneous scheme, subject {problem.setup.subject.id}: the cycle of {n} "
            f"steps was not solved: Ipopt says {res.status} after {res.iterations} "
            f"iterations; largest constraint violation {res.max_violation:.3g}")
    return CycleSolution("simultaneous", res.x, [res.status] * n,
                         np.full(n, res.iterations), np.full(n, elapsed / n), res.objective,
                         look_ahead=np.full(n, n), lam_g=res.lam_g, lam_x=res.lam_x)


# --------------------------------------------------------------------------- results

def _states(problem: StepProblem, x: np.ndarray, kin):
    """q, q̇, q̈ (SI) of every step from the decision vectors."""
    th, thd, thdd = kinematics_arrays(kin)
    n = x.shape[0]
    q, qd, qdd = (np.zeros((n, geo.N_DOF)) for _ in range(3))
    p = problem.pos
    for b in range(NB):
        q[:, geo.theta_index(b)] = th[:, b]
        qd[:, geo.theta_index(b)] = thd[:, b]
        qdd[:, geo.theta_index(b)] = thdd[:, b]
        q[:, geo.y_index(b)] = 1e-3 * x[:, p["y_mm"][b]]
        q[:, geo.z_index(b)] = 1e-3 * x[:, p["z_mm"][b]]
        qd[:, geo.y_index(b)] = 1e-3 * x[:, p["vy_mm_s"][b]]
        qd[:, geo.z_index(b)] = 1e-3 * x[:, p["vz_mm_s"][b]]
        qdd[:, geo.y_index(b)] = 1e-3 * x[:, p["ay_mm_s2"][b]]
        qdd[:, geo.z_index(b)] = 1e-3 * x[:, p["az_mm_s2"][b]]
    return q, qd, qdd


def evaluate_solution(problem: StepProblem, solution: CycleSolution, kin) -> dict:
    """Recompute tensions, loads, moment arms (:mod:`trunkdyn.model.moments`, extension
    positive, about each level) and the EOM residual with NumPy, independent of CasADi and
    of the symbolic Lagrange derivation: the residual is the Newton–Euler one
    (:func:`trunkdyn.model.newton_euler.newton_euler_residual`, which equals the Lagrange
    equations' E(q, q̇, q̈), tested) minus the muscles' generalised forces."""
    setup = problem.setup
    mus = setup.muscles
    h = setup.subject.height
    q, qd, qdd = _states(problem, solution.x, kin)
    # Ipopt relaxes bounds by up to 1e-8 (its bound_relax_factor): activations at 0 come
    # back as −1e-8, which would show as micro-newton "pushing". The residual is that of
    # the solver's point (raw activations); activations and tensions are reported on
    # their bounds, which changes a tension by at most 1e-8 f_o g⁺ (≈ 1e-5 N).
    raw = solution.x[:, problem.pos["alpha"]]
    alpha = np.clip(raw, 0.0, 1.0)
    n, k = alpha.shape
    base, hand = base_arrays(kin), hand_arrays(kin)
    # the load at the thorax (head, arms, hands) as a node force on body 0 (pelvis frame)
    nodes = [[] if hand is None else [(0, hand[t, :2], hand[t, 2:])] for t in range(n)]
    tension = np.zeros((n, k))
    length = np.zeros((n, k))
    residual = np.zeros((n, geo.N_DOF))
    across = np.zeros((n, 2))
    arms = np.zeros((n, k, NB))
    crossing = []
    for bodies in mus.point_body:
        b = np.asarray(bodies)
        crossing.append([(i, i + 1) for i in range(len(b) - 1)
                         if (b[i] == geo.PELVIS) != (b[i + 1] == geo.PELVIS)])
    passive = np.zeros((n, k))
    lig = {"tension": np.zeros((n, NB)), "arm": np.zeros((n, NB))}
    for t in range(n):
        gen = np.zeros(geo.N_DOF)
        for m_i, (bodies, local) in enumerate(zip(mus.point_body, mus.point_local)):
            pts = act.path_points(q[t], h, bodies, local)
            jac = act.path_jacobians(q[t], h, bodies, local)
            length[t, m_i] = act.path_length(pts)
            rate = act.path_length_rate(pts, jac, qd[t])
            f = act.hill_tension(raw[t, m_i], setup.f_max_N[m_i], length[t, m_i], rate,
                                 setup.rest_length_m[m_i], setup.hill)
            tension[t, m_i] = f * alpha[t, m_i] / raw[t, m_i] if raw[t, m_i] != 0 else 0.0
            unit = np.asarray(act.generalized_force(act.node_forces(pts, 1.0), jac))
            gen += f * unit
            arms[t, m_i] = -np.cumsum(unit[0::3])          # model.moments.level_moment_arms
            for i, j in crossing[m_i]:
                up, down = (i, j) if bodies[j] == geo.PELVIS else (j, i)
                d = np.asarray(pts[down]) - np.asarray(pts[up])
                across[t] += f * d / np.linalg.norm(d)
        if setup.passive_tissues:
            gen += _passive_terms(setup, q[t], qd[t], length[t], passive, lig, t,
                                  across, arms)
        if "reserve" in problem.pos:
            gen += np.asarray(reserve_forces(solution.x[t, problem.pos["reserve"]]), float)
        residual[t] = newton_euler_residual(setup.subject, setup.rest, q[t], qd[t], qdd[t],
                                            props=setup.props, gravity=setup.gravity,
                                            base=None if base is None else base[t],
                                            muscle_nodes=nodes[t]) - gen
    slope = np.deg2rad(setup.sacral_slope_deg)
    comp, shear = s1_loads(q[:, geo.theta_index(NB - 1)],
                           across if hand is None else across + hand[:, 2:],
                           setup.subject.trunk_weight_N, sacral_slope_rad=slope,
                           pelvis_tilt_rad=None if base is None else base[:, 0])
    discs = np.array([disc_loads(q[t], qd[t], setup.rest, setup.props) for t in range(n)])
    # the L5-S1 disc's force with inertia, in the same frame as the static sum
    disc_comp, disc_shear = turn_s1_loads(discs[:, NB - 1, 1], discs[:, NB - 1, 0], slope)
    out = {"reserve": solution.x[:, problem.pos["reserve"]] if "reserve" in problem.pos
           else None,
           "q": q, "qd": qd, "qdd": qdd, "alpha": alpha, "tension": tension,
           "length": length, "residual": residual, "compression": comp, "shear": shear,
           "disc_compression": disc_comp, "disc_shear": disc_shear,
           "discs": discs, "muscle_force_across_s1": across, "moment_arm": arms}
    if setup.passive_tissues:
        out.update(passive_tension=passive, ligament_tension=lig["tension"],
                   ligament_moment_arm=lig["arm"])
    return out


def _passive_terms(setup, q, qd, length, passive, lig, t, across, arms) -> np.ndarray:
    """Generalised force of the passive tissues at step ``t`` (``model.passive_tissues``):
    the muscles' passive tensions (filled into ``passive[t]``, added to ``across[t]`` for
    muscles crossing S1, whose moment arms ``arms[t]`` are already set) and the levels'
    ligaments (tension and moment arm about L5-S1 into ``lig``)."""
    from ..model import passive as pa

    h = setup.subject.height
    mus = setup.muscles
    gen = np.zeros(geo.N_DOF)
    for m_i in range(len(mus.point_body)):
        f = pa.passive_tension(setup.f_max_N[m_i], length[m_i], setup.rest_length_m[m_i])
        passive[t, m_i] = f
        gen += f * np.asarray(act.unit_generalized_forces(q, h, mus.point_body[m_i],
                                                          mus.point_local[m_i]))
        bodies = mus.point_body[m_i]
        pts = act.path_points(q, h, bodies, mus.point_local[m_i])
        for i in range(len(bodies) - 1):
            if (bodies[i] == geo.PELVIS) != (bodies[i + 1] == geo.PELVIS):
                up, down = (i, i + 1) if bodies[i + 1] == geo.PELVIS else (i + 1, i)
                d = np.asarray(pts[down]) - np.asarray(pts[up])
                across[t] += f * d / np.linalg.norm(d)
    paths = setup.ligaments                          # None: the passive muscles only
    for j, (bodies, local) in enumerate(zip(paths.point_body, paths.point_local)
                                        if paths is not None else ()):
        pts = act.path_points(q, h, bodies, local)
        f = pa.ligament_tension(act.path_length(pts), paths.rest_length_m[j],
                                paths.stiffness_N_m)
        unit = np.asarray(act.unit_generalized_forces(q, h, bodies, local))
        gen += f * unit
        lig["tension"][t, j] = f
        lig["arm"][t, j] = -np.cumsum(unit[0::3])[NB - 1]    # about L5-S1
        if j == NB - 1:                                      # the L5-S1 ligament
            d = np.asarray(pts[1]) - np.asarray(pts[0])
            across[t] += f * d / np.linalg.norm(d)
    return gen


def jerk_penalty_of(problem: StepProblem, x: np.ndarray) -> float:
    """The translational-jerk term of the objective at the decision vectors ``x`` (n_steps,
    nx), W (0 without it): the objective minus it is eq. 5.18's metabolic power."""
    if "jerk_y" not in problem.pos:
        return 0.0
    w = problem.jerk_weight
    return float(sum(jerk_penalty(row[problem.pos["jerk_y"]], row[problem.pos["jerk_z"]], w)
                     for row in np.asarray(x, float)))


def reserve_cost_of(problem: StepProblem, x: np.ndarray) -> float:
    """The reserves' term of the objective at ``x`` (n_steps, nx), W (0 without them)."""
    if "reserve" not in problem.pos:
        return 0.0
    tau = np.asarray(x, float)[:, problem.pos["reserve"]]
    return float(problem.reserve_weight * np.sum(tau ** 2))


def to_dataset(problem: StepProblem, solution: CycleSolution, kin, *, synthetic: bool):
    """Per-subject results as an :class:`xarray.Dataset` (dims time, muscle, body, disc)."""
    import xarray as xr

    ev = evaluate_solution(problem, solution, kin)
    penalty = jerk_penalty_of(problem, solution.x)
    reserve_cost = reserve_cost_of(problem, solution.x)
    setup = problem.setup
    mus = setup.muscles
    groups = list(mus.group_names())
    fmax = setup.f_max_N
    group_act = np.zeros((ev["alpha"].shape[0], len(groups)))
    for g_i, g in enumerate(groups):
        idx = mus.group_index(g)
        group_act[:, g_i] = ev["alpha"][:, idx] @ fmax[idx] / fmax[idx].sum()
    time_s = np.asarray(kin["time"].values, float)
    q = ev["q"]
    ds = xr.Dataset(
        {
            "activation": (("time", "muscle"), ev["alpha"]),
            "tension_N": (("time", "muscle"), ev["tension"]),
            "muscle_length_m": (("time", "muscle"), ev["length"]),
            "moment_arm_m": (("time", "muscle", "disc"), ev["moment_arm"]),
            "group_activation": (("time", "group"), group_act),
            "theta_rad": (("time", "body"), q[:, 0::3]),
            "y_m": (("time", "body"), q[:, 1::3]),
            "z_m": (("time", "body"), q[:, 2::3]),
            "y_dot_m_s": (("time", "body"), ev["qd"][:, 1::3]),
            "z_dot_m_s": (("time", "body"), ev["qd"][:, 2::3]),
            "y_ddot_m_s2": (("time", "body"), ev["qdd"][:, 1::3]),
            "z_ddot_m_s2": (("time", "body"), ev["qdd"][:, 2::3]),
            "s1_compression_N": (("time",), ev["compression"], {
                "long_name": "S1 compression, static: muscle forces across S1 plus the trunk's "
                             "weight (Chapter 6's vector sum, Tables 6.4-6.5)"}),
            "s1_shear_N": (("time",), ev["shear"], {
                "long_name": "S1 shear, static (as s1_compression_N)"}),
            "s1_disc_compression_N": (("time",), ev["disc_compression"], {
                "long_name": "S1 compression: the L5-S1 disc's axial force, inertia included "
                             "(the static sum minus the superstructure's mass times "
                             "acceleration)"}),
            "s1_disc_shear_N": (("time",), ev["disc_shear"], {
                "long_name": "S1 shear: the L5-S1 disc's shear force, inertia included"}),
            "disc_shear_N": (("time", "disc"), ev["discs"][:, :, 0]),
            "disc_compression_N": (("time", "disc"), ev["discs"][:, :, 1]),
            "disc_moment_N_m": (("time", "disc"), ev["discs"][:, :, 2]),
            "eom_residual": (("time", "dof"), ev["residual"]),
            "iterations": (("time",), solution.iterations),
            "look_ahead_steps": (("time",), solution.look_ahead if solution.look_ahead
                                 is not None else np.ones(len(solution.solve_s), int)),
            "f_max_N": (("muscle",), fmax),
            "muscle_rest_length_m": (("muscle",), setup.rest_length_m),
            "muscle_mass_kg": (("muscle",), setup.mass_kg),
            "muscle_group": (("muscle",), np.array(mus.groups)),
        },
        coords={"time": time_s, "muscle": list(mus.names), "group": groups,
                "body": list(BODIES), "disc": list(DISCS), "dof": geo.dof_names()},
        attrs={
            "subject": setup.subject.id,
            "scheme": solution.scheme,
            "objective_W": solution.objective - penalty - reserve_cost,
            "jerk_penalty_W": penalty,
            "periodic": int(is_closed_cycle(kin) and solution.scheme == "simultaneous"),
            "ipopt_status": ",".join(sorted(set(solution.status))),
            "max_eom_residual": float(np.max(np.abs(ev["residual"]))),
            "synthetic": int(bool(synthetic)),
            "note": ("kinematics SYNTHETIC (trunkdyn.synth.cycles), matched to Tables 6.2-6.3"
                     if synthetic else "kinematics from a measured angle file"),
            "units": "SI; activation 0-1; group_activation = f_max-weighted mean of the "
                     "group's pairs",
        })
    b = problem.bounds
    for var, names, scale in (("translation_bounds_m", ("y_mm", "z_mm"), 1e-3),
                              ("acceleration_bounds_m_s2", ("ay_mm_s2", "az_mm_s2"), 1e-3)):
        ds[var] = (("coordinate", "body", "side"),
                   scale * np.array([np.array(b.pair(n)).T for n in names], float),
                   {"long_name": "the solve's bounds (the bound set's, in SI)"})
    ds = ds.assign_coords(coordinate=["y", "z"], side=["lower", "upper"])
    _options_to_dataset(ds, setup, ev)
    if "base" in kin:                              # the pelvis's prescribed motion
        ds = ds.assign(pelvis_motion=kin["base"].reset_coords(drop=True))
        ds.attrs["moving_pelvis"] = 1
    if "thorax_load" in kin:                       # head and arms of prescribed motion
        ds = ds.assign(thorax_load=kin["thorax_load"].reset_coords(drop=True))
        ds.attrs["head_arms_kg"] = kin.attrs["head_arms_kg"]
    if "hand_load" in kin:                         # a load in the hands
        ds = ds.assign(hand_load=kin["hand_load"].reset_coords(drop=True))
        ds.attrs["load_kg"] = float(kin.attrs.get("load_kg", 0.0))
        if "load_from_s" in kin.attrs:
            ds.attrs["load_from_s"] = float(kin.attrs["load_from_s"])
    if "reserve" in problem.pos:
        ds["reserve_torque_N_m"] = (("time", "disc"), -ev["reserve"],
                                    {"long_name": "reserve torque at the disc on the body above, "
                                                  "extension positive"})
        ds.attrs["reserve_cost_W"] = reserve_cost
        ds.attrs["reserve_weight_W_per_N2_m2"] = problem.reserve_weight
    return ds


def _options_to_dataset(ds, setup, ev) -> None:
    """The model options' variables and attributes, only when an option is on."""
    if setup.passive_tissues:
        ds["passive_tension_N"] = (("time", "muscle"), ev["passive_tension"])
        ds["ligament_tension_N"] = (("time", "disc"), ev["ligament_tension"])
        ds["ligament_moment_arm_l5s1_m"] = (("time", "disc"), ev["ligament_moment_arm"])
        ds.attrs["passive_tissues"] = 1
    if setup.sacral_slope_deg:
        ds.attrs["sacral_slope_deg"] = float(setup.sacral_slope_deg)
    if setup.subject.thorax_com_m is not None:
        ds.attrs["head_arms"] = 1
