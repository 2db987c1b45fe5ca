"""Starting points of the per-step NLP: parameter vectors and consistent initial guesses.

Each start is consistent with the model's defining constraints (body origins by the chain
of eq. 5.3, muscle wrenches of the activations), so Ipopt starts on those equalities and
moves only the activations and translations:

- :func:`initial_guess`: standing translations at rest and low activation (Appendix B);
- :func:`predicted_start`: the previous step's solution advanced by Newmark's rule
  (Appendix B's guess for the next step);
- :func:`start_from_dataset`: a solved cycle on disk (a weaker or constrained model starts
  from the fresh optimum).

``problem`` is always a :class:`~trunkdyn.optimize.schemes.StepProblem` (not imported
here: the schemes import their starts).
"""

from __future__ import annotations

import numpy as np

from ..errors import ComputeError, InputError
from ..model import geometry as geo
from .formulation import STATE

__all__ = ["step_params", "set_previous", "cycle_params", "base_arrays", "hand_arrays",
           "kinematics_arrays", "chain_origins", "initial_guess", "start_from_dataset",
           "predicted_start"]


def step_params(problem, theta, theta_dot, theta_ddot, prev=None, base=None,
                hand=None) -> np.ndarray:
    """The per-step NLP's parameter vector: the step's rotations and their rates, for a
    problem on a moving pelvis the pelvis's motion ``base`` at the step
    (:data:`trunkdyn.model.eom.BASE_NAMES`; required there, refused elsewhere) and, for a
    step linked to its predecessor by Newmark's rule, the previous step's translational
    state ``prev`` (a decision vector of that step). ``hand``: a load held in the hands
    (p_y, p_z, F_y, F_z, pelvis frame; :func:`~.formulation.hand_wrench`), none if None.
    """
    p = np.zeros(len(problem.nlp.params))
    pos = problem.pos
    p[pos["theta"]], p[pos["theta_dot"]], p[pos["theta_ddot"]] = theta, theta_dot, theta_ddot
    if ("base" in pos) != (base is not None):
        raise ComputeError("the pelvis's motion is given for a problem on a fixed pelvis"
                           if base is not None else
                           "a problem on a moving pelvis needs the pelvis's motion (base)")
    if base is not None:
        p[pos["base"]] = base
        p[pos["hand"]] = np.zeros(4) if hand is None else hand
    elif hand is not None:
        raise ComputeError("a load in the hands needs a problem on a moving pelvis (a drive)")
    if prev is not None:
        set_previous(problem, p, prev)
    return p


def set_previous(problem, p: np.ndarray, prev) -> None:
    """Write the previous step's translational state (from its decision vector ``prev``)
    into the parameter vector ``p`` of the step linked to it by Newmark's rule."""
    pos = problem.pos
    for name in STATE:
        p[pos[f"prev_{name}"]] = prev[pos[name]]


def cycle_params(problem, kin) -> np.ndarray:
    """Every step's parameter vector (:func:`step_params`), shape (n_steps, n_p): the
    rotations and their rates of ``kin`` and, where the kinematics carry them, the pelvis's
    motion and the load at the thorax (:func:`base_arrays`, :func:`hand_arrays`); the
    linked previous-state entries are left at zero for the chain to fill."""
    th, thd, thdd = kinematics_arrays(kin)
    base, hand = base_arrays(kin), hand_arrays(kin)
    return np.array([step_params(problem, th[t], thd[t], thdd[t],
                                 base=None if base is None else base[t],
                                 hand=None if hand is None else hand[t])
                     for t in range(th.shape[0])])


def base_arrays(kin):
    """The pelvis's motion at each step, shape (n_steps, 5) (:data:`trunkdyn.model.eom.
    BASE_NAMES`), of kinematics on a moving pelvis; None on a fixed one."""
    return np.asarray(kin["base"].values, float) if "base" in kin else None


def hand_arrays(kin):
    """What presses on the thorax through the shoulders and neck at each step, shape
    (n_steps, 4): a point and a force in the pelvis frame (m, N) — head, arms and the load
    together where the kinematics move head and arms (``thorax_load``), else the load in
    the hands (``hand_load``; :func:`trunkdyn.model.motion.resample_drive`); None without
    either."""
    for name in ("thorax_load", "hand_load"):
        if name in kin:
            return np.asarray(kin[name].values, float)
    return None


def kinematics_arrays(kin):
    """The cycle's trunk and lumbar angles θ, θ̇, θ̈ (rad, rad/s, rad/s²) as float arrays,
    shape (n_steps, 6) each."""
    return (np.asarray(kin["theta"].values, float), np.asarray(kin["theta_dot"].values, float),
            np.asarray(kin["theta_ddot"].values, float))


def chain_origins(q, qd, heights) -> tuple[np.ndarray, np.ndarray]:
    """Body origins (eq. 5.3) and their velocities, shape (6, 2) each; the velocities by a
    central difference of the chain along q̇ (for starting points, not for results)."""
    eps = 1e-7
    o = np.array(geo.origins(q, heights))
    od = (np.array(geo.origins(q + eps * qd, heights))
          - np.array(geo.origins(q - eps * qd, heights))) / (2 * eps)
    return o, od


def _consistent_wrench(problem, x: np.ndarray, theta, theta_dot) -> None:
    """Set the muscle-wrench variables of ``x`` (in place) to the wrench of its activations
    and translations: the defining constraints read W − Σ_k α_k f_k w_k = 0."""
    from ..model.eom import FIXED_BASE

    p = step_params(problem, theta, theta_dot, np.zeros_like(np.asarray(theta, float)),
                    base=FIXED_BASE if "base" in problem.pos else None)   # wrench rows only
    _, g = problem.nlp.evaluate(x, p)
    x[problem.pos["muscle_wrench"]] -= g[problem.pos["wrench_def"]]


def initial_guess(problem, kin) -> np.ndarray:
    """A consistent starting point per step, shape (n_steps, nx): standing translations at
    rest, low activation, body origins and their velocities from the chain (eq. 5.3) at
    the step's rotations, and the muscle wrenches of that state."""
    th, thd, _ = kinematics_arrays(kin)
    s = problem.setup.subject
    lo, hi = problem.nlp.lbx, problem.nlp.ubx
    p = problem.pos
    out = np.tile(np.nan_to_num(problem.nlp.var_values()), (th.shape[0], 1))
    z_mm = np.clip(s.disc_height * 1e3, lo[p["z_mm"]], hi[p["z_mm"]])
    for t in range(th.shape[0]):
        x = out[t]
        x[p["alpha"]] = 0.02
        for name in STATE:
            x[p[name]] = 0.0
        x[p["z_mm"]] = z_mm
        q = np.zeros(geo.N_DOF)
        q[2::3] = z_mm * 1e-3
        q[0::3] = th[t]
        qd = np.zeros(geo.N_DOF)
        qd[0::3] = thd[t]
        o, od = chain_origins(q, qd, s.height)
        x[p["origin"]], x[p["origin_dot"]] = o.ravel(), od.ravel()
        _consistent_wrench(problem, x, th[t], thd[t])
    return out


def start_from_dataset(problem, ds, kin) -> np.ndarray:
    """A starting point per step, shape (n_steps, nx), from a solved cycle ``ds`` of the
    same subject and kinematics (the variables of
    :func:`~trunkdyn.optimize.schemes.to_dataset`): its activations and
    translations (and reserve torques, where both have them), the body origins and their
    velocities from the chain (eq. 5.3) at those postures, and the muscle wrenches of
    ``problem``'s own muscles in that state (so a weaker model,
    :mod:`trunkdyn.model.fatigue`, starts from the fresh cycle's postures and activations,
    with its own, smaller forces)."""
    th, thd, _ = kinematics_arrays(kin)
    if ds.sizes.get("time") != th.shape[0] or ds.sizes.get("muscle") != len(problem.pos["alpha"]):
        raise InputError(f"a solved cycle of {ds.sizes.get('time')} steps and "
                         f"{ds.sizes.get('muscle')} muscles cannot start a problem of "
                         f"{th.shape[0]} steps and {len(problem.pos['alpha'])} muscles")
    p = problem.pos
    out = initial_guess(problem, kin)
    mm = {"y_mm": "y_m", "z_mm": "z_m", "vy_mm_s": "y_dot_m_s", "vz_mm_s": "z_dot_m_s",
          "ay_mm_s2": "y_ddot_m_s2", "az_mm_s2": "z_ddot_m_s2"}
    for t in range(th.shape[0]):
        x = out[t]
        x[p["alpha"]] = ds["activation"].values[t]
        if "reserve" in p and "reserve_torque_N_m" in ds:   # stored extension positive
            x[p["reserve"]] = -ds["reserve_torque_N_m"].values[t]
        for name, var in mm.items():
            x[p[name]] = 1e3 * ds[var].values[t]
        x[:] = _on_the_chain(problem, x, th[t], thd[t],
                             (ds["y_m"].values[t], ds["z_m"].values[t]),
                             (ds["y_dot_m_s"].values[t], ds["z_dot_m_s"].values[t]))
    if "jerk_y" in p:                    # the jerks of those accelerations
        closed = bool(int(ds.attrs.get("periodic", 0)))
        for c, var in (("y", "y_ddot_m_s2"), ("z", "z_ddot_m_s2")):
            a = 1e3 * np.asarray(ds[var].values, float)
            before = np.roll(a, 1, axis=0) if closed else np.vstack([np.zeros_like(a[:1]), a[:-1]])
            out[:, p[f"jerk_{c}"]] = (a - before) / problem.dt
    return out


def predicted_start(problem, x_prev: np.ndarray, theta, theta_dot) -> np.ndarray:
    """Appendix B's initial guess for a step: the previous solution, with the translations
    advanced by Newmark's rule at constant acceleration (so the start satisfies the links)
    and the body origins and muscle wrenches recomputed at the new rotations."""
    p = problem.pos
    dt = problem.dt
    x = np.array(x_prev, float)
    for c in ("y", "z"):
        pos, vel, acc = p[f"{c}_mm"], p[f"v{c}_mm_s"], p[f"a{c}_mm_s2"]
        x[pos] = x_prev[pos] + dt * x_prev[vel] + dt ** 2 / 2 * x_prev[acc]
        x[vel] = x_prev[vel] + dt * x_prev[acc]
    return _on_the_chain(problem, x, theta, theta_dot,
                         (1e-3 * x[p["y_mm"]], 1e-3 * x[p["z_mm"]]),
                         (1e-3 * x[p["vy_mm_s"]], 1e-3 * x[p["vz_mm_s"]]))


def _on_the_chain(problem, x, theta, theta_dot, translations_m, rates_m_s) -> np.ndarray:
    """``x`` with the body origins and their velocities of the chain (eq. 5.3) at the
    given rotations and translations (y, z of the six bodies, m and m/s), clipped to the
    bounds, and the muscle wrenches of that state."""
    q, qd = np.zeros(geo.N_DOF), np.zeros(geo.N_DOF)
    q[0::3], qd[0::3] = theta, theta_dot
    q[1::3], q[2::3] = translations_m
    qd[1::3], qd[2::3] = rates_m_s
    o, od = chain_origins(q, qd, problem.setup.subject.height)
    p = problem.pos
    x[p["origin"]], x[p["origin_dot"]] = o.ravel(), od.ravel()
    x = np.clip(x, problem.nlp.lbx, problem.nlp.ubx)
    _consistent_wrench(problem, x, theta, theta_dot)
    return x
