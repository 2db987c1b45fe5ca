"""The commands of the trunk model (Chapters 4-6): the SYNTHETIC cycles, rest lengths,
muscle forces, moment arms, Tables 6.4-6.5, spine stability, reflex stability and the two
experiments (model options, Appendix B's penalty formulation).

Each command is ``(help, add_options, run)`` in :data:`COMMANDS`; ``run(args)`` reads the
configuration (``--params`` with the command's overrides), calls one function of
:mod:`trunkdyn.stages` (which writes the files) and returns ``(payload, text)``.
"""

from __future__ import annotations

import argparse

import os

from .options import add_params, config_for

__all__ = ["COMMANDS"]

#: Options of ``muscle-forces`` that override single fields: dest → (section, field).
_MUSCLE_FIELDS = {"scheme": ("muscle_forces", "scheme"), "steps": ("muscle_forces", "n_steps"),
                  "bound_set": ("muscle_forces", "bound_set"), "profile": ("model", "profile")}

#: Options of ``spine-stability`` that override single fields.
_STABILITY_FIELDS = {"steps": ("muscle_forces", "n_steps"), "profile": ("model", "profile"),
                     "strength": ("model", "strength", "factor"),
                     "margin": ("model", "stability_margin")}


#: The model profile option of the model commands.
_PROFILE_FIELDS = {"profile": ("model", "profile")}


def _add_profile_option(p) -> None:
    p.add_argument("--profile", choices=("dissertation", "anatomical"), default=None,
                   help="model.profile: the dissertation's model (default) or the anatomical "
                        "one (model.anatomical: sacral slope, head and arms, passive tissues, "
                        "in-vitro disc springs)")


def _single_threaded_blas() -> None:
    """One BLAS/OpenMP thread unless the user says otherwise: Ipopt's MUMPS runs on small
    sparse blocks, where threaded BLAS only adds system time (benchmarks/README.md); the
    solves' own threads are trunkdyn's (:func:`trunkdyn.optimize.cycle_nlp.evaluation_threads`)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _args_synth_cycles(p):
    p.add_argument("--out", required=True, help="output directory (sub<k>_angles.csv)")


def _run_synth_cycles(args):
    from ..stages.synth_cycles import synthetic_cycles

    paths = synthetic_cycles(args.out)
    return {"files": paths, "synthetic": True}, "SYNTHETIC cycles: " + ", ".join(paths)


def _args_rest_lengths(p):
    p.add_argument("--subject", required=True, type=int, help="model subject 1-5 (Table 6.1)")
    add_params(p, "model")
    _add_profile_option(p)
    p.add_argument("--out", default=None, help="write the JSON report here")


def _run_rest_lengths(args):
    from ..stages.rest_lengths import rest_lengths

    report = rest_lengths(args.subject, config_for(args, _PROFILE_FIELDS).model, out=args.out)
    text = "\n".join(f"{d}: {v:.3f} mm (Appendix C {report['appendix_c']['rest_lengths_mm'][d]:.2f})"
                     for d, v in report["rest_lengths_mm"].items())
    text += (f"\nstanding S1 compression {report['standing_compression_N']:.2f} N, "
             f"shear {report['standing_shear_N']:.2f} N")
    return report, text


def _args_muscle_forces(p):
    from ..config import DEFAULTS

    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--subject", type=int, help="model subject 1-5 (Table 6.1)")
    who.add_argument("--mass-kg", type=float, default=None,
                     help="a subject of its own: body mass, kg (with --height-m or "
                          "--torso-length-m, and --angles); Table 6.1's proportions")
    who.add_argument("--subject-file", default=None, metavar="SUBJECT_YAML",
                     help="a subject of its own from a file: mass_kg, height_m (or "
                          "torso_length_m), sex")
    who.add_argument("--recordings", default=None, metavar="DIR",
                     help="every recording of a directory with its subjects.csv (file, "
                          "mass_kg, height_m, sex, load_kg, load_from_s, standing), in "
                          "parallel; --out is then a directory")
    p.add_argument("--workers", type=int, default=None,
                   help="with --recordings: local worker processes (default: params "
                        "compute.workers)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="with --recordings: a running Dask scheduler (default: "
                        "$TRUNKDYN_SCHEDULER, else params compute.scheduler_address)")
    p.add_argument("--height-m", type=float, default=None, help="with --mass-kg: stature, m")
    p.add_argument("--torso-length-m", type=float, default=None,
                   help="with --mass-kg: measured torso length (C7 to the mid-hip joint "
                        "centre), m, instead of one from the stature")
    p.add_argument("--sex", choices=("male", "female"), default=None,
                   help="with --mass-kg: de Leva's trunk-to-stature ratio, and for a recording "
                        "or drive the masses of the head and arms it moves and the lumbar joint "
                        "centre (default male)")
    p.add_argument("--scheme", choices=("per-step", "simultaneous"), default=None,
                   help=f"solution scheme (default: params.yaml, {DEFAULTS.muscle_forces.scheme})")
    p.add_argument("--angles", default=None,
                   help="CSV of time, trunk and lumbar angle with units in the header "
                        "(default: the subject's SYNTHETIC cycle; needed for a subject of "
                        "its own)")
    p.add_argument("--drive", default=None, metavar="DRIVE_CSV",
                   help="a movement on a moving pelvis: a drive file of trunkdyn cycle "
                        "(pelvis tilt and position, trunk and lumbar angles, hands)")
    p.add_argument("--recording", default=None, metavar="FILE",
                   help="a measured movement: .c3d with anatomical markers (or OpenSim "
                        ".mot), made into a drive as by trunkdyn cycle; it and --drive take "
                        "the model of params recordings (the anatomical profile, 100 N/cm^2 "
                        "muscles) unless --profile says otherwise")
    p.add_argument("--standing", default=None, metavar="C3D",
                   help="with --recording: the subject's standing trial (reference posture)")
    p.add_argument("--markers", default=None, metavar="MAP_YAML",
                   help="with --recording: a marker map (ROLE: label lines)")
    p.add_argument("--load-kg", type=float, default=0.0,
                   help="with --drive: a mass held in the hands, kg (needs the drive's hands)")
    p.add_argument("--load-from-s", type=float, default=None, metavar="T",
                   help="with --load-kg: the time (s, the recording's clock) the hands take "
                        "the load; before it they hold nothing (default: the whole movement)")
    p.add_argument("--head-arms", action=argparse.BooleanOptionalAction, default=None,
                   help="head and arms: moving as their markers say where the drive has "
                        "their centres of mass, else joined to the thorax (default: with "
                        "--drive or --recording; otherwise params model.head_arms)")
    p.add_argument("--reserves", action=argparse.BooleanOptionalAction, default=None,
                   help="a heavily weighted reserve torque at each disc (default: params "
                        "muscle_forces.reserves, on), reported as reserve_share_peak")
    add_params(p, "model, muscle_forces")
    _add_profile_option(p)
    p.add_argument("--bound-set", choices=("appendix_b", "relaxed"), default=None,
                   help="bounds of the translations (default: params.yaml, "
                        f"{DEFAULTS.muscle_forces.bound_set})")
    p.add_argument("--steps", type=int, default=None,
                   help=f"time steps per cycle (default {DEFAULTS.muscle_forces.n_steps}; "
                        f"over a measured movement {DEFAULTS.recordings.n_steps}, params "
                        "recordings)")
    p.add_argument("--out", default=None, help="write the per-subject netCDF here")
    p.add_argument("--summary", default=None, help="write the JSON summary here")
    p.add_argument("--sto", default=None, metavar="DIR",
                   help="also write activations, muscle forces (N) and coordinates as "
                        "OpenSim Storage files (.sto, .mot) into DIR")


def _model_subject(args):
    """``--subject N``, or the Subject of ``--mass-kg``/``--height-m`` or ``--subject-file``."""
    from ..stages.muscle_forces import model_subject

    return model_subject(args.subject, mass_kg=args.mass_kg, height_m=args.height_m,
                         torso_length_m=args.torso_length_m, sex=args.sex,
                         subject_file=args.subject_file)


def _run_recordings(args, config):
    from ..stages.muscle_forces import recordings_forces

    rows = recordings_forces(args.recordings, config, out_dir=args.out,
                             scheduler_address=args.scheduler, workers=args.workers)
    text = "\n".join(f"{r['recording']}: peak L5/S1 moment {r['peak_l5s1_moment_Nm']:.1f} N·m, "
                     f"max compression {r['max_compression_N']:.0f} N, reserves "
                     f"{100 * r['reserve_share_peak']:.0f} % of the peak" for r in rows)
    return {"recordings": rows}, text


def _run_muscle_forces(args):
    measured = any(v is not None for v in (args.recording, args.drive, args.recordings))
    config = config_for(args, _MUSCLE_FIELDS,
                        prepare=(lambda c: c.for_recordings()) if measured else None)
    _single_threaded_blas()
    from ..stages.muscle_forces import muscle_forces

    if args.recordings is not None:
        return _run_recordings(args, config)
    _, summ = muscle_forces(_model_subject(args), config, angles=args.angles,
                            drive=args.drive, load_kg=args.load_kg,
                            load_from_s=args.load_from_s, reserves=args.reserves,
                            head_arms=args.head_arms,
                            recording=args.recording, standing=args.standing,
                            markers=args.markers, sex=args.sex, out=args.out,
                            summary=args.summary, sto=args.sto)
    who = (f"subject {summ['subject']}" if "anthropometry" not in summ else
           f"a subject of {summ['anthropometry']['total_mass_kg']:g} kg, torso "
           f"{summ['anthropometry']['torso_length_m']:.3f} m")
    text = (f"{who} ({summ['scheme']}, {summ['steps']} steps"
            f"{', SYNTHETIC kinematics' if summ['synthetic'] else ''}): max compression "
            f"{summ['max_compression_N']:.1f} N, max shear {summ['max_shear_N']:.1f} N, "
            f"EOM residual {summ['max_eom_residual']:.1e}, solved in "
            f"{summ['solve_time_s']:.1f} s\n"
            + "  ".join(f"{g} {100 * a:.0f}%" for g, a in summ["max_activation"].items()))
    return summ, text


def _args_tables_6(p):
    p.add_argument("results", help="directory of sub<k>.nc (muscle-forces outputs)")
    p.add_argument("--params", default=None, help="params.yaml: only model.subjects")
    p.add_argument("--out", required=True, help="output CSV")


def _run_tables_6(args):
    config = config_for(args)
    from ..stages.tables import result_paths, tables_6

    rows = tables_6(result_paths(args.results, config.model.subjects), args.out)
    return {"rows": rows}, f"{len(rows)} rows → {args.out}"


def _args_moment_arms(p):
    p.add_argument("--subject", required=True, type=int, help="model subject 1-5 (Table 6.1)")
    p.add_argument("--angles", default=None,
                   help="CSV of time, trunk and lumbar angle (default: the SYNTHETIC cycle)")
    p.add_argument("--solved", default=None, metavar="NETCDF",
                   help="a solved cycle of this subject (muscle-forces --out): its translations "
                        "in place of the standing ones, and its moment balance about L5-S1 at "
                        "peak flexion")
    add_params(p, "model")
    _add_profile_option(p)


def _run_moment_arms(args):
    config = config_for(args, _PROFILE_FIELDS)
    from ..stages.moment_arms import moment_arms

    out = moment_arms(args.subject, config.model, angles=args.angles, solved=args.solved)
    lines = [f"subject {out['subject']}: moment arms about L5-S1, cm (extension +), upright → "
             f"peak flexion (thorax {out['peak_flexion_deg']['thorax']:.1f} deg)"]
    for g, up in out["upright"].items():
        a, b = up["mean_m"]["L5-S1"], out["peak_flexion"][g]["mean_m"]["L5-S1"]
        if a is not None:
            lines.append(f"  {g:5s} {100 * a:7.1f} → {100 * b:7.1f}")
    return out, "\n".join(lines)


def _args_spine_stability(p):
    from ..config import DEFAULTS

    m = DEFAULTS.model
    p.add_argument("--subject", required=True, type=int, help="model subject 1-5 (Table 6.1)")
    p.add_argument("--strength", type=float, default=None, metavar="F",
                   help="maximal force of model.strength.groups as a fraction in (0, 1] "
                        f"(default: params.yaml, {m.strength.factor}; Ch. 3: "
                        f"{m.strength.fatigued_factor} fatigued, {m.strength.recovered_factor} "
                        "recovered)")
    p.add_argument("--constrained", action="store_true",
                   help="keep the stability index >= model.stability_margin at every step")
    p.add_argument("--margin", type=float, default=None, metavar="N_M_RAD",
                   help=f"model.stability_margin, N*m/rad (default {m.stability_margin})")
    p.add_argument("--angles", default=None,
                   help="CSV of time, trunk and lumbar angle (default: the SYNTHETIC cycle)")
    add_params(p, "model, muscle_forces")
    _add_profile_option(p)
    p.add_argument("--steps", type=int, default=None,
                   help=f"time steps per cycle (default {DEFAULTS.muscle_forces.n_steps})")
    p.add_argument("--solved", default=None, metavar="NETCDF",
                   help="an unconstrained cycle of this subject: the muscle-forces stage's "
                        "(fresh) or a spine-stability stage's at --strength. At its own "
                        "strength it is analysed, not solved again (and the start of "
                        "--constrained); otherwise Ipopt starts from it")
    p.add_argument("--out", default=None, help="write the netCDF here")
    p.add_argument("--summary", default=None, help="write the JSON summary here")


def _run_spine_stability(args):
    config = config_for(args, _STABILITY_FIELDS)
    _single_threaded_blas()
    from ..stages.spine_stability import spine_stability

    _, summ = spine_stability(args.subject, config, constrained=args.constrained,
                              angles=args.angles, solved=args.solved, out=args.out,
                              summary=args.summary)
    co = summ["co_activation"]
    text = (f"subject {summ['subject']}, strength {summ['strength']:g} of "
            f"{'+'.join(summ['strength_groups'])}"
            f"{', constrained to index >= %g N*m/rad' % summ['stability_margin_N_m_rad'] if summ['constrained'] else ''}"
            f"{' (SYNTHETIC kinematics)' if summ['synthetic'] else ''}: metabolic power "
            f"{summ['objective_W']:.1f} W, S1 compression {summ['max_compression_N']:.1f} N, "
            f"shear {summ['max_shear_N']:.1f} N\n"
            f"stability index min {summ['min_stability_index_N_m_rad']:.2f} N*m/rad at step "
            f"{summ['weakest_step']} ({summ['weakest_level']}); unstable steps "
            f"{len(summ['unstable_steps'])} of {summ['steps']}; mean activation extensors "
            f"{100 * co['extensors']:.1f}%, flexors {100 * co['flexors']:.1f}%; "
            + (f"solved in {summ['solve_time_s']:.1f} s" if "solve_time_s" in summ
               else f"the stored cycle of {args.solved}"))
    return summ, text


def _args_reflex_stability(p):
    p.add_argument("--cycles", required=True, metavar="DIR",
                   help="the spine-stability stages' netCDFs (sub<N>_s<F>.nc)")
    p.add_argument("--angles-dir", default=None, metavar="DIR",
                   help="the cycles' angle files (sub<N>_angles.csv; default: the SYNTHETIC "
                        "cycles)")
    p.add_argument("--subjects", type=int, nargs="+", default=None,
                   help="model subjects (default: params.yaml, model.subjects)")
    p.add_argument("--strengths", type=float, nargs="+", default=None, metavar="F",
                   help="strengths of model.strength.groups (default: 1, the recovered and "
                        "the fatigued factor of params.yaml)")
    add_params(p, "model, reflex, compute")
    p.add_argument("--out", default=None, help="write the netCDF here")
    p.add_argument("--summary", default=None, help="write the JSON summary here")


def _run_reflex_stability(args):
    config = config_for(args)
    _single_threaded_blas()
    from ..stages.reflex_stability import reflex_stability

    _, summ = reflex_stability(args.cycles, config, subjects=args.subjects,
                               strengths=args.strengths, angles_dir=args.angles_dir,
                               out=args.out, summary_path=args.summary)
    lines = [f"largest Floquet exponent (1/s) at the reflex latency {summ['latency_s'] * 1e3:.0f} "
             f"ms, reflex gain {summ['stiffness_ratio']:g} x qF/L"
             + (" (SYNTHETIC kinematics)" if summ["synthetic"] else "") + ":"]
    for c in summ["cycles"]:
        margin = c["delay_margin_s"]
        lines.append(f"  subject {c['subject']} strength {c['strength']:g}: "
                     f"{c['exponent_at_latency_per_s']:+.3f} "
                     f"({'stable' if c['stable_at_latency'] else 'unstable'}; open loop "
                     f"{c['open_loop_exponent_per_s']:+.3f}; delay margin "
                     + ("beyond the sweep" if margin is None else f"{margin * 1e3:.1f} ms")
                     + ")")
    return summ, "\n".join(lines)


def _add_experiment_options(p, subjects_default, subjects_help: str) -> None:
    """The options of the two experiments: subjects, parameters, the table's path."""
    p.add_argument("--subjects", type=int, nargs="+", default=subjects_default,
                   help=f"model subjects (default: {subjects_help})")
    add_params(p, "model, muscle_forces")
    p.add_argument("--out", default=None, help="write the table here (CSV)")


def _args_model_options(p):
    _add_experiment_options(p, None, "params.yaml, model.subjects")


def _run_model_options(args):
    config = config_for(args)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from ..stages.model_options import model_options

    rows = model_options(args.subjects, config, out=args.out)
    text = "\n".join(
        f"subject {r['subject']} {r['option']:16s} " + (
            f"max compression {r['max_compression_N']:7.1f} N at {r['time_of_max_s']:.2f} s, "
            f"shear {r['max_shear_N']:6.1f} N, power {r['mean_power_W']:.2f} W"
            if r["solved"] else "not solved: " + r["message"]) for r in rows)
    return {"rows": rows}, text


def _args_penalty(p):
    _add_experiment_options(p, [1, 2, 3, 4, 5], "all five")
    p.add_argument("--steps", type=int, default=None,
                   help="time steps per cycle (default: params.yaml, muscle_forces.n_steps)")


def _run_penalty(args):
    config = config_for(args)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from ..stages.penalty import penalty_experiment

    rows = penalty_experiment(args.subjects, config, n_steps=args.steps, out=args.out)
    text = "\n".join(
        f"subject {r['subject']}: max compression {r['max_compression_N']:.1f} N at "
        f"{r['time_of_max_s']:.2f} s (Table 6.5: {r['table_6_5_compression_N']:.1f} N), "
        f"EOM residual <= {r['max_eom_residual_N']:.2g} N, {r['solved_steps']}/{r['steps']} "
        "steps solved" for r in rows)
    return {"rows": rows}, text


#: The family's commands: name → (help, options, run).
COMMANDS = {
    "synth-cycles": ("write the SYNTHETIC flexion-extension cycle of each model subject",
                     _args_synth_cycles, _run_synth_cycles),
    "rest-lengths": ("disc rest lengths and standing S1 loads of a model subject (Appendix C)",
                     _args_rest_lengths, _run_rest_lengths),
    "muscle-forces": ("muscle activations and S1 loads over one cycle (Pyomo + Ipopt)",
                      _args_muscle_forces, _run_muscle_forces),
    "moment-arms": ("moment arm of each muscle group about each lumbar level, upright and at "
                    "peak flexion", _args_moment_arms, _run_moment_arms),
    "tables-6": ("Tables 6.4 and 6.5 beside the dissertation's, from muscle-force results",
                 _args_tables_6, _run_tables_6),
    "spine-stability": ("mechanical stability (Hessian eigenvalues) along a solved cycle, "
                        "fatigued extensors, stability-constrained recruitment",
                        _args_spine_stability, _run_spine_stability),
    "reflex-stability": ("Floquet multipliers of each solved cycle with delayed reflex "
                         "feedback (fresh and fatigued extensors, a sweep of delays)",
                         _args_reflex_stability, _run_reflex_stability),
    "model-options": ("the model options beyond the dissertation (head and arms, passive "
                      "tissues, sacral slope) against the baseline, per subject",
                      _args_model_options, _run_model_options),
    "penalty-experiment": ("Appendix B's penalty formulation step by step (upright rest "
                           "lengths, its bounds) beside Table 6.5", _args_penalty, _run_penalty),
}
