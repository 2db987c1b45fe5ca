"""Stage ``muscle_forces``: a subject's flexion-extension cycle solved for muscle
activations and S1 loads (Chapters 5-6; Pyomo + Ipopt through CasADi).

The subject's drive, model and problem come from :mod:`trunkdyn.optimize.assembly`, the
solve from :mod:`trunkdyn.optimize.schemes`, the summary from
:mod:`trunkdyn.optimize.results`; the stage writes the Dataset and the summary.
"""

from __future__ import annotations

import json
import os
import time
import tracemalloc

from ..config import DEFAULTS, Config
from ..io.results import write_outputs
from ..runtime.log import get_logger

_log = get_logger(__name__)

__all__ = ["muscle_forces", "anthropometry_of", "model_subject", "recordings_forces"]


def model_subject(subject: int | None = None, *, mass_kg=None, height_m=None,
                  torso_length_m=None, sex=None, subject_file=None):
    """The subject a command names: a Table 6.1 number, or a
    :class:`~trunkdyn.model.anthropometry.Subject` from body mass with stature or torso
    length (:func:`~trunkdyn.model.anthropometry.scaled_subject`) or from a subject file
    (:mod:`trunkdyn.io.subject_file`). Mixed or missing descriptions are an
    :class:`~trunkdyn.errors.InputError`."""
    from ..errors import InputError
    from ..model.anthropometry import scaled_subject

    own = {"height_m": height_m, "torso_length_m": torso_length_m, "sex": sex}
    given = [f"--{k.replace('_', '-')}" for k, v in own.items() if v is not None]
    if subject is not None:
        if given or mass_kg is not None or subject_file is not None:
            raise InputError(f"{', '.join(given) or '--mass-kg/--subject-file'}: for a "
                             "subject of its own (--mass-kg or --subject-file), not --subject")
        return subject
    if subject_file is not None:
        from ..io.subject_file import read_subject_file

        if given or mass_kg is not None:
            raise InputError("--subject-file gives the anthropometry; leave out --mass-kg, "
                             "--height-m, --torso-length-m and --sex")
        return scaled_subject(**read_subject_file(subject_file))
    if mass_kg is None:
        raise InputError("name a subject: --subject N (Table 6.1), --mass-kg with --height-m "
                         "(or --torso-length-m), or --subject-file")
    return scaled_subject(mass_kg, height_m, torso_length_m=torso_length_m, sex=sex or "male")


def anthropometry_of(s) -> dict | None:
    """Body mass (kg), torso length (m), the sex it was scaled for and the six bodies'
    masses (kg) and heights (m) of a subject made from its anthropometry; None for a
    Table 6.1 subject."""
    from ..model.anthropometry import preset_id

    if preset_id(s) is not None:
        return None
    d = s.as_dict()
    return {"total_mass_kg": float(s.total_mass_kg), "torso_length_m": float(s.torso_length_m),
            "sex": s.sex, "mass_kg": d["mass_kg"], "height_m": d["height_m"]}


def _movement(subject, config: Config, *, drive, angles, recording, standing, markers, sex):
    """The drive of :func:`muscle_forces` (read from its file, or made from a recording)
    and the sex of the subject's segments: ``sex``, else the one the subject was scaled
    for, else male."""
    from ..model.anthropometry import Subject

    if sex is None:
        sex = (subject.sex if isinstance(subject, Subject) else None) or "male"
    if recording is not None:
        from ..drive import drive_of
        from ..errors import InputError

        if drive is not None or angles is not None:
            raise InputError("give the movement once: a recording, a drive or an angle file")
        drive = drive_of(recording, standing=standing, markers=markers,
                         max_gap_s=config.preprocess.max_gap_s,
                         rigid_tolerance_mm=config.preprocess.rigid_tolerance_mm, sex=sex)
    if isinstance(drive, (str, os.PathLike)):
        from ..io.drive import read_drive_file

        drive = read_drive_file(drive)
    return drive, sex


def muscle_forces(subject, config: Config = DEFAULTS, *, angles=None, drive=None,
                  load_kg: float = 0.0, load_from_s: float | None = None,
                  reserves: bool | None = None,
                  head_arms: bool | None = None, recording=None,
                  standing=None, markers=None, sex: str | None = None,
                  measure_memory: bool = False, out=None, summary=None, sto=None):
    """Solve one subject's cycle by ``config.muscle_forces.scheme``: a Table 6.1 subject by
    number, or a :class:`~trunkdyn.model.anthropometry.Subject` made from its anthropometry
    (:func:`~trunkdyn.model.anthropometry.scaled_subject`, with its measured ``angles``;
    its Dataset and summary carry ``anthropometry``), on the SYNTHETIC cycle, measured
    ``angles`` or a ``drive`` (a movement on a moving pelvis, :mod:`trunkdyn.io.drive`;
    ``load_kg`` held in its hands, from ``load_from_s`` if given; or a ``recording``, .c3d
    with its ``standing`` trial and ``markers`` map, or OpenSim's .mot, made into a drive
    by :func:`trunkdyn.drive.drive_of`, ``sex`` for its lumbar joint centre; by default the
    sex the subject was scaled for, else male). ``reserves`` (default
    ``muscle_forces.reserves``) adds a heavily weighted reserve torque at each disc
    (:func:`~trunkdyn.optimize.formulation.reserve_forces`), so that a measured movement
    the muscles cannot carry still solves and says how much they lack
    (``reserve_share_peak``). ``head_arms`` (default: for a drive, else
    ``model.head_arms``) adds head and arms: as bodies of prescribed motion where the drive
    carries their centres of mass (:func:`~trunkdyn.optimize.assembly.prescribed_head_arms`;
    ``sex`` for their masses), else joined to the thorax
    (:func:`~trunkdyn.model.anthropometry.with_head_arms`): a measured body has them.
    Returns (Dataset, summary dict), the summary with the machine's timings
    (:data:`~trunkdyn.optimize.results.TIMING_KEYS`). The Dataset goes to ``out`` (netCDF) and the summary without
    its timings to ``summary`` (JSON, the same for the same inputs), each atomically,
    where given; with ``sto`` (a directory) the activations, muscle forces and coordinates
    also go there as OpenSim Storage files (:func:`trunkdyn.io.opensim.write_cycle`), named
    in the summary's ``sto_files``.

    A step Ipopt cannot solve raises :class:`~trunkdyn.errors.SolverError` naming it.
    """
    from ..optimize import assembly, results, schemes as sc

    config = config.resolved()
    mf = config.muscle_forces
    drive, sex = _movement(subject, config, drive=drive, angles=angles, recording=recording,
                           standing=standing, markers=markers, sex=sex)
    if head_arms is None:
        head_arms = True if drive is not None else config.model.head_arms
    # a drive with the centres of head and arms moves them; else the thorax carries them
    moved = assembly.prescribed_head_arms(subject, drive, sex) if head_arms else None
    joined = bool(head_arms and moved is None)
    if joined != config.model.head_arms:           # the profile's field too (Model.resolved)
        config = config.updated({"model": {"head_arms": joined,
                                           "anatomical": {"head_arms": joined}}}).resolved()
        mf = config.muscle_forces
    if measure_memory:
        tracemalloc.start()
    kin = assembly.cycle_kinematics(subject, mf.n_steps, angles, drive, load_kg=load_kg,
                                    load_from_s=load_from_s,
                                    gravity=config.model.gravity_m_s2, head_arms_kg=moved)
    setup = assembly.setup_for(subject, config.model, kin)
    t0 = time.perf_counter()
    problem = assembly.problem_for(setup, kin, mf, reserves=reserves)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    if mf.scheme == "per-step":
        from ..runtime.progress import show_progress

        sol = mf.feed(sc.solve_per_step, problem, kin, progress=show_progress())
    else:
        sol = sc.solve_simultaneous(problem, kin)
    solve_s = time.perf_counter() - t0
    ds = sc.to_dataset(problem, sol, kin, synthetic=bool(kin.attrs.get("synthetic", 0)))
    ds.attrs["head_arms"] = ("prescribed motion from the drive" if moved is not None else
                             "joined to the thorax" if config.model.head_arms else "none")
    ds.attrs.update(assembly.rest_posture_attrs(subject, config.model,
                                                moving=drive is not None))
    custom = anthropometry_of(setup.subject)
    if custom is not None:
        ds.attrs["anthropometry"] = json.dumps(custom)
    peak = None
    if measure_memory:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    _log.debug("subject %s: %d steps by the %s scheme, problem built in %.2f s, solved in "
               "%.2f s (%s)", setup.subject.id, ds.sizes["time"], mf.scheme, build_s, solve_s,
               ds.attrs["ipopt_status"])
    summ = results.summary(ds, failed_steps=[], peak_python_bytes=peak,
                           timings={"solve_time_s": solve_s, "build_time_s": build_s})
    if custom is not None:
        summ["anthropometry"] = custom
    if sto is not None:
        from ..io.opensim import write_cycle

        summ["sto_files"] = [str(p) for p in write_cycle(ds, sto)]
    write_outputs(ds, summ, out, summary, results.TIMING_KEYS)
    return ds, summ


def _one_recording(row: dict, *, directory: str, config: Config, out_dir) -> dict:
    """One row of a subjects table through :func:`muscle_forces` (a worker's task)."""
    from pathlib import Path

    from ..model.anthropometry import scaled_subject

    src = Path(directory) / row["file"]
    stem = Path(row["file"]).stem
    out = summ_path = None
    if out_dir is not None:
        out, summ_path = Path(out_dir) / f"{stem}.nc", Path(out_dir) / f"{stem}.json"
    subject = scaled_subject(row["mass_kg"], row["height_m"], sex=row["sex"])
    _, summ = muscle_forces(subject, config, recording=src,
                            standing=None if row["standing"] is None
                            else Path(directory) / row["standing"],
                            load_kg=row["load_kg"], load_from_s=row["load_from_s"],
                            sex=row["sex"], out=out,
                            summary=summ_path)
    return {"recording": str(src), **summ}


def recordings_forces(directory, config: Config = DEFAULTS, *, out_dir=None,
                      scheduler_address: str | None = None, workers: int | None = None,
                      progress: bool = False) -> list[dict]:
    """Every recording of a lab's directory through the model on its moving pelvis, in
    parallel (:func:`trunkdyn.runtime.parallel.map_items`: a local Dask cluster of
    ``workers``, default ``compute.workers``, or the scheduler at ``scheduler_address``).

    The directory holds the recordings and ``subjects.csv``
    (:func:`trunkdyn.io.subject_file.read_subjects_table`: file, mass_kg, height_m, sex,
    load_kg, load_from_s, standing). Each is solved as :func:`muscle_forces` with its subject scaled
    from its anthropometry; with ``out_dir`` its Dataset and summary are written there as
    ``<file stem>.nc`` and ``.json``. Returns the summaries, in the table's order, each with
    ``recording``."""
    from functools import partial
    from pathlib import Path

    from ..io.subject_file import read_subjects_table
    from ..runtime import parallel

    rows = read_subjects_table(Path(directory) / "subjects.csv")
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    task = partial(_one_recording, directory=str(directory), config=config,
                   out_dir=None if out_dir is None else str(out_dir))
    return parallel.map_items(task, rows,
                              scheduler_address=scheduler_address
                              or parallel.scheduler_address(config.compute),
                              workers=config.compute.workers if workers is None else workers,
                              progress=progress, label="recordings")
