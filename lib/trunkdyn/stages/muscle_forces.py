"""Stage ``muscle_forces``: a subject's flexion-extension cycle solved for muscle
activations and S1 loads (Chapters 5-6; Pyomo + Ipopt through CasADi).

The subject's drive, model and problem come from :mod:`trunkdyn.optimize.assembly`, the
solve from :mod:`trunkdyn.optimize.schemes`, the summary from
:mod:`trunkdyn.optimize.results`; the stage writes the Dataset and the summary.
"""

from __future__ import annotations

import time
import tracemalloc

from ..config import DEFAULTS, Config
from ..io.results import write_outputs
from ..runtime.log import get_logger

_log = get_logger(__name__)

__all__ = ["muscle_forces"]


def muscle_forces(subject: int, config: Config = DEFAULTS, *, angles=None,
                  measure_memory: bool = False, out=None, summary=None, sto=None):
    """Solve one subject's cycle by ``config.muscle_forces.scheme``; returns (Dataset,
    summary dict), the summary with the machine's timings (:data:`~trunkdyn.optimize.
    results.TIMING_KEYS`). The Dataset goes to ``out`` (netCDF) and the summary without
    its timings to ``summary`` (JSON, the same for the same inputs), each atomically,
    where given; with ``sto`` (a directory) the activations, muscle forces and coordinates
    also go there as OpenSim Storage files (:func:`trunkdyn.io.opensim.write_cycle`), named
    in the summary's ``sto_files``.

    A step Ipopt cannot solve raises :class:`~trunkdyn.errors.SolverError` naming it.
    """
    from ..optimize import assembly, results, schemes as sc

    config = config.resolved()
    mf = config.muscle_forces
    if measure_memory:
        tracemalloc.start()
    kin = assembly.cycle_kinematics(subject, mf.n_steps, angles)
    setup = assembly.setup_for(subject, config.model, kin)
    t0 = time.perf_counter()
    problem = assembly.problem_for(setup, kin, mf)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    if mf.scheme == "per-step":
        from ..runtime.progress import show_progress

        sol = mf.feed(sc.solve_per_step, problem, kin, progress=show_progress())
    else:
        sol = sc.solve_simultaneous(problem, kin)
    solve_s = time.perf_counter() - t0
    ds = sc.to_dataset(problem, sol, kin, synthetic=bool(kin.attrs.get("synthetic", 0)))
    ds.attrs["rest_posture"] = config.model.rest_posture[subject - 1]
    peak = None
    if measure_memory:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    _log.debug("subject %d: %d steps by the %s scheme, problem built in %.2f s, solved in "
               "%.2f s (%s)", subject, ds.sizes["time"], mf.scheme, build_s, solve_s,
               ds.attrs["ipopt_status"])
    summ = results.summary(ds, failed_steps=[], peak_python_bytes=peak,
                           timings={"solve_time_s": solve_s, "build_time_s": build_s})
    if sto is not None:
        from ..io.opensim import write_cycle

        summ["sto_files"] = [str(p) for p in write_cycle(ds, sto)]
    write_outputs(ds, summ, out, summary, results.TIMING_KEYS)
    return ds, summ
