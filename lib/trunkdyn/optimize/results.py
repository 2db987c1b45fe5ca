"""The key figures of a solved cycle's Dataset (:func:`trunkdyn.optimize.schemes.to_dataset`).

- :func:`summary`: the JSON summary of a muscle-force cycle (S1 loads, activations,
  Ipopt's status, the moment shares at peak flexion); the keys are the command line's
  contract (``trunkdyn muscle-forces --json``).
- :func:`l5s1_balance`: the moment balance about L5-S1 at peak flexion (or any step):
  each source's moment, the disc's couple included, and its share of the demand.
- :func:`reserve_shares`: the net L5-S1 moment and the reserves' share of it and of the
  muscles' moment at every disc.
"""

from __future__ import annotations

import numpy as np

__all__ = ["summary", "l5s1_balance", "reserve_shares", "translation_smoothness",
           "bounds_in_force",
           "extensor_recruitment", "flexion_relaxation", "EXTENSORS", "TIMING_KEYS"]

#: Keys of the summary that depend on the machine, not on the inputs: printed by the
#: command line, kept out of the files (which are the same for the same inputs).
TIMING_KEYS = ("solve_time_s", "build_time_s", "peak_python_MiB")


def _group_columns(ds) -> dict:
    groups = [str(g) for g in ds["muscle_group"].values]
    return {g: np.array([i for i, x in enumerate(groups) if x == g])
            for g in dict.fromkeys(groups)}


def l5s1_balance(ds, step: int | None = None) -> dict:
    """The moment balance about L5–S1 at peak flexion (or ``step``): the moment each source
    supplies (extension positive) and its share of the demand
    (:func:`trunkdyn.model.moments.moment_shares`), with the step and its time.

    The sources are the muscle groups (their active tension; with the passive tissues
    their passive tension and the ligaments under ``passive``) and the L5–S1 disc: its
    spring-and-damper moment and the couple of its shear and axial forces
    (:func:`trunkdyn.model.moments.disc_couple`, from the deformations at the step's
    posture). With the equations of motion satisfied the sum is the moment of gravity and
    inertia of the bodies above L5–S1 (:func:`trunkdyn.model.newton_euler.level_demand`).
    """
    from ..model import discs as dk
    from ..model import moments as mo

    t = mo.peak_flexion_step(ds["theta_rad"].values) if step is None else int(step)
    arm = ds["moment_arm_m"].sel(disc="L5-S1").values[t]
    passive = None
    if "passive_tension_N" in ds:                        # model.passive_tissues
        passive = float(ds["passive_tension_N"].values[t] @ arm
                        + ds["ligament_tension_N"].values[t]
                        @ ds["ligament_moment_arm_l5s1_m"].values[t])
    l5 = {v: float(ds[v].sel(body="L5").values[t]) for v in ("theta_rad", "y_m", "z_m")}
    lx, ly, _ = dk.deformation(0.0, l5["theta_rad"], l5["y_m"], l5["z_m"])
    disc = {v: float(ds[v].sel(disc="L5-S1").values[t])
            for v in ("disc_moment_N_m", "disc_shear_N", "disc_compression_N")}
    out = mo.moment_shares([str(g) for g in ds["muscle_group"].values],
                           ds["tension_N"].values[t], arm, disc["disc_moment_N_m"],
                           passive_N_m=passive,
                           disc_couple_N_m=float(mo.disc_couple(disc["disc_shear_N"],
                                                                disc["disc_compression_N"],
                                                                lx, ly)))
    out.update(step=t, time_s=float(ds["time"].values[t]))
    return out


#: The lumbar extensor groups whose activity flexion-relaxation concerns: the erector
#: spinae (thoracic ES, LTpL, ILpL) and multifidus, under Kippers & Parker's (1984) surface
#: electrodes over the lumbar erector spinae.
EXTENSORS: tuple[str, ...] = ("ES", "LTpL", "ILpL", "MF")


def flexion_relaxation(ds) -> dict:
    """The extensors' activity at a movement's deepest lumbar flexion.

    Kippers & Parker (1984, Spine 9: 740) found the lumbar erector spinae silent from 89 %
    of the maximal lumbar flexion on (48 ± 6° of 54°), later with a load in the hands;
    Gupta (2001, J Biomech) from 84 %. Here: the step of the largest flexion of L1 on the
    pelvis before the hands take their load (``load_from_s``; the whole movement without
    one), the f_max-weighted activation of :data:`EXTENSORS` there and at its largest over
    the movement, and the passive tissues' share of the L5/S1 moment there
    (:func:`l5s1_balance`).
    """
    times = ds["time"].values
    flexion = np.degrees(ds["theta_rad"].sel(body="L1").values)
    t_load = ds.attrs.get("load_from_s")
    before = times < float(t_load) if t_load is not None else np.ones(times.size, bool)
    if not before.any():
        before = np.ones(times.size, bool)
    step = int(np.flatnonzero(before)[np.argmax(flexion[before])])
    pick = np.isin([str(g) for g in ds["muscle_group"].values], EXTENSORS)
    f_max = ds["f_max_N"].values[pick]
    mean = ds["activation"].values[:, pick] @ f_max / f_max.sum()
    bal = l5s1_balance(ds, step)
    return {"step": step, "time_s": float(times[step]),
            "lumbar_flexion_deg": float(flexion[step]),
            "extensor_activation": float(mean[step]),
            "extensor_activation_peak": float(mean.max()),
            "passive_share": float(bal["share"].get("passive", 0.0)),
            "demand_N_m": float(bal["demand_N_m"])}


def summary(ds, failed_steps=(), peak_python_bytes=None, timings=None) -> dict:
    """The JSON summary of a muscle-force Dataset (keys fixed by the CLI contract);
    ``timings`` (seconds, :data:`TIMING_KEYS`) are added when given.

    ``max_compression_N`` and ``max_shear_N`` are the L5–S1 disc's force with inertia
    (``s1_disc_compression_N``, ``s1_disc_shear_N``); ``max_compression_static_N`` and
    ``max_shear_static_N`` the static sum of Chapter 6 (muscle forces across S1 plus the
    trunk's weight), which is what Table 6.5 of the dissertation reports.
    ``translation_smoothness`` is :func:`translation_smoothness`, ``bounds_in_force``
    :func:`bounds_in_force` (where the Dataset carries its bounds).
    """
    groups = [str(g) for g in ds["group"].values]
    out = {
        "subject": int(ds.attrs["subject"]),
        "scheme": ds.attrs["scheme"],
        "synthetic": bool(ds.attrs["synthetic"]),
        "max_compression_N": float(ds["s1_disc_compression_N"].max()),
        "max_shear_N": float(np.abs(ds["s1_disc_shear_N"]).max()),
        "max_compression_static_N": float(ds["s1_compression_N"].max()),
        "max_shear_static_N": float(np.abs(ds["s1_shear_N"]).max()),
        "max_activation": {g: float(ds["group_activation"].sel(group=g).max())
                           for g in groups},
        "steps": int(ds.sizes["time"]),
        "failed_steps": list(failed_steps),
        "max_eom_residual": float(ds.attrs["max_eom_residual"]),
        "objective_W": float(ds.attrs["objective_W"]),
        "ipopt_status": ds.attrs["ipopt_status"],
    }
    if all(v in ds for v in ("tension_N", "activation", "moment_arm_m")):  # a full result
        out.update({
            "min_tension_N": float(ds["tension_N"].min()),
            "max_fascicle_activation": {g: float(ds["activation"].values[:, idx].max())
                                        for g, idx in _group_columns(ds).items()},
            "moment_share_peak": l5s1_balance(ds)["share"],
            "translation_smoothness": translation_smoothness(ds)})
    if "translation_bounds_m" in ds:
        out["bounds_in_force"] = bounds_in_force(ds)
    if ds.attrs.get("moving_pelvis"):
        tilt = np.degrees(ds["pelvis_motion"].sel(pelvis_dof="phi").values)
        out["moving_pelvis"] = True
        out["pelvis_tilt_range_deg"] = [float(tilt.min()), float(tilt.max())]
        out["load_kg"] = float(ds.attrs.get("load_kg", 0.0))
        t_load = ds.attrs.get("load_from_s")
        out["load_from_s"] = None if t_load is None else float(t_load)
        if all(v in ds for v in ("tension_N", "activation", "moment_arm_m")):
            out["flexion_relaxation"] = flexion_relaxation(ds)
    if all(v in ds for v in ("tension_N", "activation", "moment_arm_m")):
        out.update(reserve_shares(ds))
    out.update({k: float(v) for k, v in (timings or {}).items()})
    if peak_python_bytes is not None:
        out["peak_python_MiB"] = peak_python_bytes / 2 ** 20
    return out


def _ratio(a, b) -> float:
    """a / b, 0 where both are 0 (nothing to share)."""
    return 0.0 if float(b) == 0.0 and float(a) == 0.0 else float(a) / float(b)


def reserve_shares(ds) -> dict:
    """The net moment about L5–S1 and what the reserves supply of it and at every disc.

    ``peak_l5s1_moment_Nm`` (and its time) is the largest net extension moment about
    L5–S1 that muscles, discs, passive tissues and the reserve together supply
    (:func:`l5s1_balance`'s demand plus the reserve torque). With reserves
    (``reserve_torque_N_m``): ``reserve_share_peak``, the largest reserve torque at L5–S1
    over the largest net moment there; ``reserve_peak_Nm``, each disc's largest reserve
    torque; ``reserve_share_by_disc``, that torque over the largest moment the muscles and
    the reserve supply together at the disc (Σ tension × moment arm + reserve; the two
    peaks at their own steps), the share of the muscles' moment the reserves stand in for
    where the L5–S1 balance does not reach (0 where neither acts).
    """
    tissues = np.array([l5s1_balance(ds, t)["demand_N_m"] for t in range(ds.sizes["time"])])
    has = "reserve_torque_N_m" in ds
    reserve = (ds["reserve_torque_N_m"].sel(disc="L5-S1").values if has
               else np.zeros_like(tissues))
    net = tissues + reserve                   # what muscles, discs, tissues, reserves supply
    out = {"peak_l5s1_moment_Nm": float(net.max()),
           "peak_l5s1_moment_time_s": float(ds["time"].values[int(np.argmax(net))])}
    if has:
        tau = ds["reserve_torque_N_m"].values                      # (time, disc)
        muscles = np.einsum("tm,tmd->td", ds["tension_N"].values, ds["moment_arm_m"].values)
        discs = [str(d) for d in ds["disc"].values]
        peak_tau, peak_all = np.abs(tau).max(0), np.abs(muscles + tau).max(0)
        out["reserve_share_peak"] = _ratio(np.abs(reserve).max(), np.abs(net).max())
        out["reserve_peak_Nm"] = dict(zip(discs, peak_tau.tolist()))
        out["reserve_share_by_disc"] = {d: _ratio(a, b)
                                        for d, a, b in zip(discs, peak_tau, peak_all)}
    return out


def translation_smoothness(ds) -> dict:
    """How smooth a solved cycle's translations are: for each direction the largest share,
    over the bodies, of the steps at which the step-to-step change of the acceleration
    reverses its sign (an alternation from step to step reverses it at every step; a
    smooth curve at its extrema only), the largest acceleration (mm/s²), and the demand
    about L5–S1 at the first and the last step (N·m; for a closed cycle adjacent phases).
    A closed cycle (``periodic`` attribute) counts the change from the last step to the
    first as well, and ``demand_at_end_N_m`` is the demand the last three steps extrapolate
    to the cycle's end (quadratically, D_N = 3 D_{N−1} − 3 D_{N−2} + D_{N−3}), where state
    and posture are those of step 0: a jump of the demand where the cycle closes (as the
    alternating accelerations of a cycle forced to rest at step 0 made) shows as a gap
    between it and ``demand_first_N_m``; on a smooth cycle the gap is the extrapolation's
    error, far below the change from step to step. None for an open cycle."""
    closed = bool(int(ds.attrs.get("periodic", 0)))
    out = {}
    for key, var in (("y", "y_ddot_m_s2"), ("z", "z_ddot_m_s2")):
        a = 1e3 * np.asarray(ds[var].values, float)
        d = np.diff(np.vstack([a, a[:1]]) if closed else a, axis=0)
        flips = np.sign(d[1:]) * np.sign(d[:-1]) < 0
        if closed:
            flips = np.vstack([flips, np.sign(d[:1]) * np.sign(d[-1:]) < 0])
        out[f"reversal_share_{key}"] = float(flips.sum(axis=0).max() / a.shape[0])
        out[f"max_acceleration_{key}_mm_s2"] = float(np.abs(a).max())
    n = ds.sizes["time"]
    out["demand_first_N_m"] = l5s1_balance(ds, 0)["demand_N_m"]
    out["demand_last_N_m"] = l5s1_balance(ds, n - 1)["demand_N_m"]
    out["demand_at_end_N_m"] = None
    if closed and n >= 3:
        d3, d2 = (l5s1_balance(ds, n - j)["demand_N_m"] for j in (3, 2))
        out["demand_at_end_N_m"] = 3.0 * out["demand_last_N_m"] - 3.0 * d2 + d3
    return out


def bounds_in_force(ds, tol: float = 1e-9) -> dict:
    """Where a solved cycle's translations or their accelerations lie on a bound of the
    solve (the Dataset's ``translation_bounds_m`` and ``acceleration_bounds_m_s2``): for
    each coordinate (``y``, ``z``, ``ay``, ``az``) and body with any, the number of steps
    within ``tol`` (m or m/s²; Ipopt relaxes bounds by 1e-8 of their size) of its lower or
    upper bound, ``{"y": {"L5": 16}, ...}``; an empty dict where none is. A bound in force
    shapes the optimum: the solution would move if it were wider."""
    out = {}
    pairs = (("y", "y_m", "translation_bounds_m", "y"), ("z", "z_m", "translation_bounds_m", "z"),
             ("ay", "y_ddot_m_s2", "acceleration_bounds_m_s2", "y"),
             ("az", "z_ddot_m_s2", "acceleration_bounds_m_s2", "z"))
    bodies = [str(b) for b in ds["body"].values]
    for key, var, bvar, coord in pairs:
        x = np.asarray(ds[var].values, float)
        lo = np.asarray(ds[bvar].sel(coordinate=coord, side="lower").values, float)
        hi = np.asarray(ds[bvar].sel(coordinate=coord, side="upper").values, float)
        on = (x <= lo + tol) | (x >= hi - tol)
        steps = {b: int(n) for b, n in zip(bodies, on.sum(axis=0)) if n}
        if steps:
            out[key] = steps
    return out


def extensor_recruitment(ds, stress_Pa: float, cost_W_kg: float, step: int | None = None,
                         full: float = 0.999) -> dict:
    """Why the solution recruits the extensors it does, at peak flexion (or ``step``).

    Per extensor group (:data:`trunkdyn.model.moments.EXTENSORS`): its share of the
    extensors' moment about L5–S1, of their maximal force and of their physiological
    cross-section (f_max / σ, eq. 5.10; the same shares as the forces at one σ), the
    fascicles at full activation (α ≥ ``full``) and the *price* of its fascicles: the
    metabolic power per N·m of extension moment at low activation, m_k · a π/2 /
    (f_max,k r_k) in W per N·m (eq. 5.18's slope at α = 0, ``cost_W_kg`` = a; the muscle
    mass m_k = ρ PCSA_k L_o,k, so the price is ρ a π/2 L_o,k / (σ r_k): short fascicles on
    long moment arms are cheap). Returns ``{group: {...}}`` and, per fascicle with an
    extension arm of at least 1 mm about L5–S1, its price (``price_W_per_N_m``)."""
    from ..model import moments as mo

    t = mo.peak_flexion_step(ds["theta_rad"].values) if step is None else int(step)
    groups = np.array([str(g) for g in ds["muscle_group"].values])
    arm = np.asarray(ds["moment_arm_m"].sel(disc="L5-S1").values[t], float)
    tension = np.asarray(ds["tension_N"].values[t], float)
    alpha = np.asarray(ds["activation"].values[t], float)
    fmax = np.asarray(ds["f_max_N"].values, float)
    mass = np.asarray(ds["muscle_mass_kg"].values, float)
    ext = np.isin(groups, mo.EXTENSORS)
    moment = tension * arm
    # a fascicle with an extension arm about L5-S1 (at least 1 mm: those that end above it
    # have none, up to rounding)
    lever = arm >= 1e-3
    price = np.where(lever, mass * cost_W_kg * np.pi / 2 / (fmax * np.maximum(arm, 1e-3)),
                     np.inf)
    total_m, total_f = moment[ext].sum(), fmax[ext].sum()
    table = {}
    for g in mo.EXTENSORS:
        sel = groups == g
        if not sel.any():
            continue
        crossing = sel & lever
        table[g] = {"moment_share": float(moment[sel].sum() / total_m) if total_m else 0.0,
                    "max_force_share": float(fmax[sel].sum() / total_f),
                    "pcsa_share": float((fmax[sel] / stress_Pa).sum() / (total_f / stress_Pa)),
                    "pcsa_cm2": float(fmax[sel].sum() / stress_Pa * 1e4),
                    "fascicles": int(sel.sum()),
                    "at_full_activation": int((alpha[sel] >= full).sum()),
                    "median_price_W_per_N_m": float(np.median(price[crossing]))
                    if crossing.any() else None}
    fascicles = {str(m): float(price[k]) for k, m in enumerate(ds["muscle"].values)
                 if ext[k] and np.isfinite(price[k])}
    return {"step": t, "groups": table, "price_W_per_N_m": fascicles}
