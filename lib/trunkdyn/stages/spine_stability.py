"""Stage ``spine_stability``: a subject's cycle solved with the configured extensor
strength (``model.strength``), optionally under the stability constraint
(``model.stability_margin``), and the mechanical stability at every step (spine stability
and the fatigued trunk, notebook 06b).

- :func:`stability_along`: the Hessian's eigen-analysis at every step of a solved cycle
  (:mod:`trunkdyn.model.stiffness`).
- :func:`spine_stability`: both → (Dataset, summary); :func:`summary` the JSON keys;
  :func:`compare` two summaries (fatigued − fresh, constrained − unconstrained).
"""

from __future__ import annotations

import time

import numpy as np

from ..config import DEFAULTS, Config
from ..errors import SolverError

__all__ = ["stability_along", "spine_stability", "analyse_cycle", "summary", "compare",
           "co_activation", "TIMING_KEYS", "STABILITY_VARIABLES"]

#: Keys of the summary that depend on the machine (printed, not written).
TIMING_KEYS = ("solve_time_s", "build_time_s", "unconstrained_solve_time_s")
#: The variables :func:`stability_along` adds to the muscle-force Dataset.
STABILITY_VARIABLES = ("stability_index_N_m_rad", "min_eigenvalue_si", "weakest_level",
                       "weakest_mode", "weakest_dof")


def _q_of(ds) -> np.ndarray:
    n = ds.sizes["time"]
    q = np.zeros((n, 18))
    q[:, 0::3], q[:, 1::3], q[:, 2::3] = (ds[v].values for v in ("theta_rad", "y_m", "z_m"))
    return q


def stability_along(setup, ds, gain: float | None = None) -> dict:
    """Eigen-analysis (:func:`trunkdyn.model.stiffness.analyse`) at every step of a solved
    cycle ``ds`` (its postures and tensions); arrays over time."""
    from ..model import stiffness as sk

    hm = sk.HessianModel(setup)
    q, tension = _q_of(ds), ds["tension_N"].values
    res = [sk.analyse(hm.hessian(q[t], tension[t], gain)) for t in range(len(q))]
    return {"stability_index_N_m_rad": np.array([r.index_N_m_rad for r in res]),
            "min_eigenvalue_si": np.array([r.min_eig_si for r in res]),
            "weakest_level": np.array([r.level for r in res]),
            "weakest_mode": np.array([r.mode for r in res]),
            "weakest_dof": np.array([r.weakest_dof for r in res]),
            "translational_pd": np.array([r.translational_pd for r in res])}


def co_activation(ds) -> dict:
    """f_max-weighted mean activation over the cycle of the extensors and of the flexors
    (:data:`trunkdyn.model.moments.EXTENSORS`, :data:`~trunkdyn.model.moments.FLEXORS`)."""
    from ..model.moments import EXTENSORS, FLEXORS

    groups = np.asarray([str(g) for g in ds["muscle_group"].values])
    f, a = ds["f_max_N"].values, ds["activation"].values
    out = {}
    for name, members in (("extensors", EXTENSORS), ("flexors", FLEXORS)):
        sel = np.isin(groups, members)
        out[name] = float((a[:, sel] @ f[sel]).mean() / f[sel].sum())
    return out


#: Ipopt's iteration limit of a weaker-muscle cycle continued from the fresh optimum
#: (trunkdyn choice; the fresh cycle keeps :data:`~trunkdyn.optimize.ipopt.IPOPT_OPTIONS`' 500).
CONTINUATION_MAX_ITER = 3000
#: Ipopt options of a weaker-muscle cycle started from the fresh optimum (``solved``): the
#: monotone barrier from 1e-2, since the start is close to the solution (trunkdyn choice,
#: measured over the ten weaker cycles: fewer iterations in all than from the default
#: start with the adaptive barrier, at optima within 0.11 W; benchmarks/README.md,
#: "Starting the fatigued cycles from the fresh optimum").
CONTINUATION_OPTIONS = {"ipopt.max_iter": CONTINUATION_MAX_ITER,
                        "ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-2}


#: Ipopt options of each frozen stability-constrained solve (trunkdyn choice): the weaker
#: cycles' iteration limit, since Ipopt's 500
#: (:data:`~trunkdyn.optimize.ipopt.IPOPT_OPTIONS`) stopped fatigued constrained cycles
#: just short of the margin (docs/decisions.md, "Weaker-muscle cycles: continuation and
#: iteration limits").
CONSTRAINED_OPTIONS = {"ipopt.max_iter": CONTINUATION_MAX_ITER}


def _solve(subject, config: Config, setup, kin, margin=None, x0=None, options=None,
           start=None):
    from ..optimize import schemes as sc, starts
    from ..optimize.assembly import problem_for

    config = config.resolved()
    mf = config.muscle_forces
    t0 = time.perf_counter()
    problem = problem_for(setup, kin, mf)
    if start is not None:
        x0 = starts.start_from_dataset(problem, start, kin)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    if margin is None:
        if mf.scheme == "per-step":
            sol = mf.feed(sc.solve_per_step, problem, kin)
        else:
            sol = sc.solve_simultaneous(problem, kin, x0=x0, options=options)
    else:
        from ..optimize.stability_constraint import solve_constrained

        sol = solve_constrained(problem, kin, margin, x0=x0, options=CONSTRAINED_OPTIONS)
    return problem, sol, build, time.perf_counter() - t0


def _stored_cycle(path, subject: int, n_steps: int):
    """The fresh, unconstrained cycle the ``muscle_forces`` stage solved (its netCDF), of
    the same subject and steps."""
    import xarray as xr

    from ..errors import InputError

    try:
        ds = xr.load_dataset(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"is not a readable muscle-force netCDF ({exc})", source=str(path)) from None
    if int(ds.attrs.get("subject", -1)) != subject or ds.sizes.get("time") != n_steps:
        raise InputError(f"holds subject {ds.attrs.get('subject')} over {ds.sizes.get('time')} "
                         f"steps, not subject {subject} over {n_steps}", source=str(path))
    return ds


def spine_stability(subject: int, config: Config = DEFAULTS, *, constrained: bool = False,
                    angles=None, solved=None, out=None, summary=None):
    """:func:`analyse_cycle`, its Dataset written to ``out`` (netCDF) and its summary
    without the timings to ``summary`` (JSON), each atomically where given; returns
    (Dataset, summary dict)."""
    from ..io.results import write_outputs
    from ..runtime.log import get_logger

    ds, summ = analyse_cycle(subject, config, constrained=constrained, angles=angles,
                             solved=solved)
    get_logger(__name__).debug(
        "subject %d, strength %g%s: %s; timings %s", subject, config.model.strength.factor,
        ", constrained" if constrained else "", summ["ipopt_status"],
        {k: round(v, 2) for k, v in summ.items() if k in TIMING_KEYS})
    write_outputs(ds, summ, out, summary, TIMING_KEYS)
    return ds, summ


def analyse_cycle(subject: int, config: Config = DEFAULTS, *, constrained: bool = False,
                  angles=None, solved=None):
    """Solve a subject's cycle with ``model.strength`` (and, if ``constrained``, the
    stability constraint of ``model.stability_margin``) and analyse its stability.

    ``solved``: a netCDF of the subject's unconstrained optimum, either the fresh one (the
    ``muscle_forces`` stage's) or one at the configured strength (a ``spine_stability``
    stage's weaker cycle). At its own strength it is that strength's unconstrained
    solution: analysed, not solved again, without ``constrained``, and the constrained
    cycle's start with it. A fresh optimum at a reduced strength is where Ipopt starts the
    weaker cycle (:func:`trunkdyn.optimize.starts.start_from_dataset`): the weaker
    muscles' cycle is a continuation of the fresh one. A stored cycle at another strength
    or of other groups, or a constrained one, is an :class:`~trunkdyn.errors.InputError`.

    Returns (Dataset, summary dict). A cycle Ipopt cannot solve raises
    :class:`~trunkdyn.errors.SolverError` (for the constrained cycle: naming the step whose
    margin is furthest from reached).
    """
    from ..optimize import schemes as sc
    from ..optimize.assembly import cycle_kinematics, setup_for, strength_setup

    config = config.resolved()
    mf = config.muscle_forces
    kin = cycle_kinematics(subject, mf.n_steps, angles)
    stored = None if solved is None else _stored_cycle(solved, subject,
                                                       int(kin.sizes["time"]))
    setup = strength_setup(setup_for(subject, config.model, kin), config.model.strength)
    if stored is not None and _stored_strength(stored, config.model.strength, solved):
        if not constrained:
            return _with_stability(stored, setup, config, subject, False, None, {})
        # the stored optimum is the unconstrained solution: only the constraint is solved
        problem, sol, build, solve_s = _solve(subject, config, setup, kin,
                                              config.model.stability_margin, start=stored)
        timings = {"build_time_s": build, "solve_time_s": solve_s,
                   "unconstrained_solve_time_s": 0.0}
    else:
        problem, sol, timings = _unconstrained(subject, config, setup, kin, stored)
        if constrained:
            timings["unconstrained_solve_time_s"] = timings["solve_time_s"]
            problem, sol, build, solve_s = _solve(subject, config, setup, kin,
                                                  config.model.stability_margin, x0=sol.x)
            timings.update(build_time_s=timings["build_time_s"] + build, solve_time_s=solve_s)
    ds = sc.to_dataset(problem, sol, kin, synthetic=bool(kin.attrs.get("synthetic", 0)))
    return _with_stability(ds, setup, config, subject, constrained, sol, timings)


def _stored_strength(ds, strength, path) -> bool:
    """Whether the stored unconstrained cycle ``ds`` is at ``strength`` (True) or fresh
    (False); an InputError if it is constrained or at another reduced strength."""
    from ..errors import InputError

    if int(ds.attrs.get("constrained", 0)):
        raise InputError("holds a stability-constrained cycle; --solved takes an "
                         "unconstrained optimum", source=str(path))
    factor = float(ds.attrs.get("strength_factor", 1.0))
    if factor == 1.0:
        return strength.factor == 1.0
    groups = [g for g in str(ds.attrs.get("strength_groups", "")).split(",") if g]
    if factor != strength.factor or groups != list(strength.groups):
        raise InputError(f"holds a cycle at strength {factor:g} of {'+'.join(groups)}, "
                         f"neither the fresh cycle nor strength {strength.factor:g} of "
                         f"{'+'.join(strength.groups)}", source=str(path))
    return True


def _unconstrained(subject, config: Config, setup, kin, fresh_ds):
    """The cycle with ``setup``'s strength, from the fresh optimum ``fresh_ds`` if given;
    from the default start otherwise, and, if that fails at a reduced strength, once more
    from a fresh solve (a continuation, for a weaker cycle that stops at Ipopt's iteration
    limit from the default start: docs/decisions.md, "Weaker-muscle cycles: continuation
    and iteration limits")."""
    from ..optimize.assembly import setup_for

    config = config.resolved()
    mf = config.muscle_forces
    weaker = config.model.strength.factor != 1.0
    try:
        problem, sol, build, solve_s = _solve(
            subject, config, setup, kin, start=fresh_ds,
            options=CONTINUATION_OPTIONS if fresh_ds is not None else None)
    except SolverError:
        if not weaker or mf.scheme == "per-step" or fresh_ds is not None:
            raise
        _, fresh, build0, solve0 = _solve(subject, config, setup_for(subject, config.model, kin), kin)
        problem, sol, build, solve_s = _solve(subject, config, setup, kin, x0=fresh.x,
                                              options=CONTINUATION_OPTIONS)
        build, solve_s = build + build0, solve_s + solve0
    return problem, sol, {"build_time_s": build, "solve_time_s": solve_s}


def _with_stability(ds, setup, config: Config, subject: int, constrained: bool, sol,
                    timings: dict):
    from ..optimize.assembly import rest_posture_attrs

    stab = stability_along(setup, ds)
    dims = {"weakest_mode": ("time", "body")}
    for name in STABILITY_VARIABLES:
        ds[name] = dims.get(name, ("time",)), stab[name]
    ds.attrs.update(strength_factor=float(config.model.strength.factor),
                    strength_groups=",".join(config.model.strength.groups),
                    constrained=int(constrained),
                    stability_margin_N_m_rad=float(config.model.stability_margin),
                    stiffness_gain=float(setup.hill.stiffness_gain),
                    constraint_refreezes=int(getattr(sol, "refreezes", 0)),
                    constraint_margin_raised_by_N_m_rad=float(getattr(sol, "margin_raised_by",
                                                                      0.0)),
                    **rest_posture_attrs(subject, config.model))
    return ds, summary(ds, timings)


def summary(ds, timings: dict | None = None) -> dict:
    """The JSON summary of a spine-stability Dataset: the cycle's strength and margin, its
    stability index at every step and the weakest one, metabolic power, S1 loads,
    activations and co-activation, and how the solve went."""
    from ..model.anthropometry import DISCS

    index = ds["stability_index_N_m_rad"].values
    worst = int(np.argmin(index))
    margin = float(ds.attrs["stability_margin_N_m_rad"])
    out = {
        "subject": int(ds.attrs["subject"]),
        "synthetic": bool(ds.attrs["synthetic"]),
        "strength": float(ds.attrs["strength_factor"]),
        "strength_groups": ds.attrs["strength_groups"].split(","),
        "constrained": bool(ds.attrs["constrained"]),
        "stability_margin_N_m_rad": margin,
        "steps": int(ds.sizes["time"]),
        "min_eigenvalue": [float(v) for v in index],
        "unstable_steps": [int(t) for t in np.flatnonzero(index < 0)],
        "weakest_step": worst,
        "weakest_level": DISCS[int(ds["weakest_level"].values[worst])],
        "min_stability_index_N_m_rad": float(index[worst]),
        "objective_W": float(ds.attrs["objective_W"]),
        "max_compression_N": float(ds["s1_disc_compression_N"].max()),
        "max_shear_N": float(np.abs(ds["s1_disc_shear_N"]).max()),
        "max_compression_static_N": float(ds["s1_compression_N"].max()),
        "max_shear_static_N": float(np.abs(ds["s1_shear_N"]).max()),
        "mean_activation": {str(g): float(ds["group_activation"].sel(group=g).mean())
                            for g in ds["group"].values},
        "co_activation": co_activation(ds),
        "max_eom_residual": float(ds.attrs["max_eom_residual"]),
        "ipopt_status": ds.attrs["ipopt_status"],
        "constraint_refreezes": int(ds.attrs.get("constraint_refreezes", 0)),
        "constraint_margin_raised_by_N_m_rad": float(
            ds.attrs.get("constraint_margin_raised_by_N_m_rad", 0.0)),
    }
    out.update({k: float(v) for k, v in (timings or {}).items()})
    return out


def compare(base: dict, other: dict) -> dict:
    """``other`` − ``base`` of two summaries (:func:`summary`): metabolic power, S1 loads,
    the smallest stability index, co-activation and each group's mean activation."""
    keys = ("objective_W", "max_compression_N", "max_shear_N", "min_stability_index_N_m_rad")
    out = {f"delta_{k}": other[k] - base[k] for k in keys}
    out["delta_co_activation"] = {k: other["co_activation"][k] - v
                                  for k, v in base["co_activation"].items()}
    out["delta_mean_activation"] = {g: other["mean_activation"][g] - v
                                    for g, v in base["mean_activation"].items()}
    out["delta_unstable_steps"] = len(other["unstable_steps"]) - len(base["unstable_steps"])
    return out
