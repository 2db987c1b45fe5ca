"""Stage functions of the muscle-force study (Chapters 4–6), called by the CLI and DVC.

- :func:`write_synthetic_cycles`: one SYNTHETIC angle file per modelled subject.
- :func:`rest_lengths_report`: disc rest lengths and standing S1 loads (Appendix C).
- :func:`muscle_forces`: a subject's cycle solved by one scheme → Dataset and summary.
- :func:`tables_6`: Tables 6.4 and 6.5 from the per-subject results, beside the
  dissertation's.
"""

from __future__ import annotations

import csv
import time
import tracemalloc
from pathlib import Path

import numpy as np

from .errors import InputError
from .io.atomic import atomic_path, write_text_atomic
from .model import anthropometry as an
from .model import geometry as geo
from .model import motion
from .params import load_params, model_options

__all__ = ["write_synthetic_cycles", "kinematics", "setup_for", "problem_for",
           "rest_lengths_report", "muscle_forces", "summary", "tables_6", "write_netcdf"]

PUBLISHED = Path(__file__).resolve().parents[2] / "data" / "published"


def write_netcdf(ds, path) -> None:
    """netCDF3 via scipy (byte-identical reruns), atomically."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")


def write_synthetic_cycles(out_dir, subjects=an.SUBJECT_IDS) -> list[str]:
    """Write ``<out>/sub<k>_angles.csv``: the SYNTHETIC cycle of each subject (150 Hz)."""
    from .synth.cycles import synthetic_cycle

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in subjects:
        path = out / f"sub{k}_angles.csv"
        motion.write_angle_file(synthetic_cycle(k), path)
        paths.append(str(path))
    return paths


def kinematics(subject: int, params: dict, angles=None):
    """The per-step kinematics of a subject: from an angle file, or its SYNTHETIC cycle."""
    from .synth.cycles import synthetic_cycle

    an.subject(subject)                                  # unknown subject → InputError
    ds = synthetic_cycle(subject) if angles is None else motion.read_angle_file(angles)
    n = model_options(params)["n_steps"]
    kin = motion.resample_cycle(ds, n_steps=n)
    kin.attrs["synthetic"] = int(ds.attrs.get("synthetic", 0))
    return kin


def setup_for(subject: int, params: dict, kin=None):
    """Model setup of a subject: disc rest lengths at the chosen posture, muscles."""
    from .model.muscles import myotorso_muscles
    from .model.statics import rest_lengths
    from .optimize.formulation import make_setup

    opt = model_options(params)
    s = an.subject(subject)
    posture = opt["rest_posture"][s.id - 1]
    q0 = geo.standing_q(s.disc_height)
    if posture != "upright":
        if kin is None:
            raise InputError(f"the {posture} rest posture needs the kinematics")
        theta = np.asarray(kin["theta"].values)
        # cycle_start: the cycle closes where it starts; mean: the cycle's mean posture
        q0[0::3] = theta[-1] if posture == "cycle_start" else theta.mean(0)
    rest = rest_lengths(s, opt["props"], opt["gravity"], q_standing=q0)
    muscles = myotorso_muscles(s, project_force=opt["project_force"])
    return make_setup(s, muscles, hill=opt["hill"], props=opt["props"],
                      gravity=opt["gravity"], rest=rest)


def problem_for(setup, kin, params: dict):
    """The translated per-step problem of a setup (:func:`setup_for`) for the kinematics
    ``kin``, with the bounds, cost and Ipopt options of ``params``."""
    from .optimize import schemes as sc

    opt = model_options(params)
    return sc.step_problem(setup, bounds=opt["bounds"], cost=opt["cost"],
                           dt=float(kin.attrs["step_s"]), options=opt["ipopt"])


def rest_lengths_report(subject: int, params: dict | None = None) -> dict:
    """Rest lengths (upright standing posture, as Appendix C) and standing S1 loads."""
    from .model.statics import rest_lengths, standing_loads

    params = load_params() if params is None else params
    opt = model_options(params)
    s = an.subject(subject)
    rest = rest_lengths(s, opt["props"], opt["gravity"])
    loads = standing_loads(s, rest, opt["props"], opt["gravity"])
    printed = {}
    for row in _published_rows("appendix_c_rest_lengths.csv"):
        printed[row["disc"]] = float(row[f"sub{subject}_mm"])
    loads_printed = {int(r["subject"]): r for r in _published_rows(
        "appendix_c_standing_loads.csv")}[subject]
    return {
        "subject": subject,
        "rest_lengths_mm": {d: float(rest[j, 1] * 1e3) for j, d in enumerate(an.DISCS)},
        "rest_shear_mm": {d: float(rest[j, 0] * 1e3) for j, d in enumerate(an.DISCS)},
        "rest_angle_rad": {d: float(rest[j, 2]) for j, d in enumerate(an.DISCS)},
        "standing_compression_N": loads["compression_N"],
        "standing_shear_N": loads["shear_N"],
        "appendix_c": {"rest_lengths_mm": printed,
                       "standing_compression_N": float(loads_printed["compression_N"]),
                       "standing_shear_N": float(loads_printed["shear_N"])},
    }


def _published_rows(name: str) -> list[dict]:
    lines = [ln for ln in (PUBLISHED / name).read_text().splitlines()
             if ln and not ln.startswith("#")]
    return list(csv.DictReader(lines))


def muscle_forces(subject: int, params: dict | None = None, *, scheme: str | None = None,
                  angles=None, n_steps: int | None = None, measure_memory: bool = False):
    """Solve one subject's cycle; returns (Dataset, summary dict).

    A step Ipopt cannot solve raises :class:`~trunkdyn.errors.SolverError` naming it.
    """
    from .optimize import schemes as sc

    params = load_params() if params is None else params
    if n_steps is not None:
        params = {**params, "muscle_forces": {**params["muscle_forces"], "n_steps": n_steps}}
    opt = model_options(params)
    scheme = opt["scheme"] if scheme is None else scheme
    if scheme not in sc.SCHEMES:
        raise InputError(f"unknown scheme {scheme!r}; choose one of {', '.join(sc.SCHEMES)}")
    if measure_memory:
        tracemalloc.start()
    kin = kinematics(subject, params, angles)
    setup = setup_for(subject, params, kin)
    t0 = time.perf_counter()
    problem = problem_for(setup, kin, params)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    if scheme == "per-step":
        from .parallel import show_progress

        sol = sc.solve_per_step(problem, kin, horizon=opt["look_ahead"],
                                progress=show_progress())
    else:
        sol = sc.solve_simultaneous(problem, kin)
    solve_s = time.perf_counter() - t0
    ds = sc.to_dataset(problem, sol, kin, synthetic=bool(kin.attrs.get("synthetic", 0)))
    ds.attrs["rest_posture"] = opt["rest_posture"][subject - 1]
    peak = None
    if measure_memory:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return ds, summary(ds, failed_steps=[], peak_python_bytes=peak,
                       timings={"solve_time_s": solve_s, "build_time_s": build_s})


#: Keys of the summary that depend on the machine, not on the inputs: printed by the
#: command line, kept out of the files (which are the same for the same inputs).
TIMING_KEYS = ("solve_time_s", "build_time_s", "peak_python_MiB")


def summary(ds, failed_steps=(), peak_python_bytes=None, timings=None) -> dict:
    """The JSON summary of a muscle-force Dataset (keys fixed by the CLI contract);
    ``timings`` (seconds, :data:`TIMING_KEYS`) are added when given."""
    groups = [str(g) for g in ds["group"].values]
    out = {
        "subject": int(ds.attrs["subject"]),
        "scheme": ds.attrs["scheme"],
        "synthetic": bool(ds.attrs["synthetic"]),
        "max_compression_N": float(ds["s1_compression_N"].max()),
        "max_shear_N": float(np.abs(ds["s1_shear_N"]).max()),
        "max_activation": {g: float(ds["group_activation"].sel(group=g).max())
                           for g in groups},
        "steps": int(ds.sizes["time"]),
        "failed_steps": list(failed_steps),
        "max_eom_residual": float(ds.attrs["max_eom_residual"]),
        "objective_W": float(ds.attrs["objective_W"]),
        "ipopt_status": ds.attrs["ipopt_status"],
    }
    out.update({k: float(v) for k, v in (timings or {}).items()})
    if peak_python_bytes is not None:
        out["peak_python_MiB"] = peak_python_bytes / 2 ** 20
    return out


def tables_6(result_paths, out_csv) -> list[dict]:
    """Tables 6.4 (maximum activation per group, %) and 6.5 (maximum compression and shear,
    N): the compendium's value beside the dissertation's for every subject."""
    import xarray as xr

    t64 = {int(r["subject"]): r for r in _published_rows("table_6_4.csv")}
    t65 = {int(r["subject"]): r for r in _published_rows("table_6_5.csv")}
    rows = []
    for path in result_paths:
        with xr.open_dataset(path, engine="scipy") as ds:
            ds = ds.load()
        sid = int(ds.attrs["subject"])
        for g in [str(v) for v in ds["group"].values]:
            printed = t64.get(sid, {}).get(f"{g}_pct")
            rows.append({"table": "6.4", "subject": sid, "quantity": f"{g} max activation %",
                         "trunkdyn": round(100 * float(ds["group_activation"].sel(group=g)
                                                       .max()), 2),
                         "dissertation": "" if printed in (None, "") else float(printed),
                         "synthetic_kinematics": int(ds.attrs["synthetic"])})
        present = {str(v) for v in ds["group"].values}
        for col in t64.get(sid, {}):
            g = col[:-4] if col.endswith("_pct") else None
            if g and g not in present:
                rows.append({"table": "6.4", "subject": sid, "quantity": f"{g} max activation %",
                             "trunkdyn": "absent from the muscle geometry",
                             "dissertation": float(t64[sid][col]),
                             "synthetic_kinematics": int(ds.attrs["synthetic"])})
        for name, var, col in (("max compression N", "s1_compression_N",
                                "max_compression_N"),
                               ("max shear N", "s1_shear_N", "max_shear_N")):
            val = float(np.abs(ds[var]).max())
            rows.append({"table": "6.5", "subject": sid, "quantity": name,
                         "trunkdyn": round(val, 2),
                         "dissertation": float(t65[sid][col]) if sid in t65 else "",
                         "synthetic_kinematics": int(ds.attrs["synthetic"])})
    header = ["table", "subject", "quantity", "trunkdyn", "dissertation",
              "synthetic_kinematics"]
    lines = ["# Tables 6.4 and 6.5: trunkdyn (SYNTHETIC kinematics unless stated) beside "
             "the dissertation", ",".join(header)]
    lines += [",".join(str(r[h]) for h in header) for r in rows]
    write_text_atomic(out_csv, "\n".join(lines) + "\n")
    return rows
