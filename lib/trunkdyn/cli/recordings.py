"""The commands for recordings of other labs: ``trunkdyn angles`` (the thorax relative to
the pelvis of a C3D file or sensor export, as CSV) and ``trunkdyn top-down`` (the net L5/S1
moment of a Plug-in Gait recording by top-down inverse dynamics)."""

from __future__ import annotations

from .options import add_recording_options, config_for, recording_kwargs

__all__ = ["COMMANDS"]

ANGLES_HELP = ("thorax relative to pelvis of a recording (.c3d markers or segments, or a "
               "sensor export) → CSV of flexion, lateral bend, axial rotation")


def _args_angles(p) -> None:
    p.add_argument("path", help=".c3d file or sensor export")
    p.add_argument("--out", default=None, help="write the CSV here (time_s, flexion_deg, "
                                               "lateral_bend_deg, axial_rotation_deg)")
    add_recording_options(p)
    p.add_argument("--params", default=None, metavar="PARAMS_YAML",
                   help="study parameters (preprocess.max_gap_s; default: the library's)")


def _run_angles(args) -> tuple[dict, str]:
    """``trunkdyn angles``: the summary (``--json``) and a text of it."""
    from ..stages.angles import angles

    config = config_for(args)
    summ, _, _ = angles(args.path, args.out, preprocess=config.preprocess,
                        **recording_kwargs(args))
    text = (f"{summ['source']}{' (SYNTHETIC)' if summ['synthetic'] else ''}: {summ['frames']} "
            f"frames at {summ['rate_hz']:g} Hz ({summ['start_s']:.3f}-{summ['end_s']:.3f} s)\n"
            f"  read {summ['content']}: thorax {summ['thorax']}, pelvis {summ['pelvis']}\n"
            f"  trimmed {summ['frames_trimmed']['start']} + {summ['frames_trimmed']['end']} "
            f"frames, {summ['gaps_filled']} gap(s) filled\n  mean "
            + ", ".join(f"{k.removesuffix('_deg')} {v:.2f}°" for k, v in summ["mean_deg"].items())
            + (f"\n  → {summ['out']}" if args.out else ""))
    return summ, text


TOP_DOWN_HELP = ("net L5/S1 moment of a Plug-in Gait .c3d by top-down inverse dynamics "
                 "(Dumas & Wojtusch 2018 segments, a load in the hands)")


def _args_top_down(p) -> None:
    p.add_argument("path", help=".c3d file with the Plug-in Gait trunk, pelvis and arm markers")
    p.add_argument("--mass-kg", required=True, type=float, help="body mass, kg")
    p.add_argument("--load-kg", default=0.0, type=float, help="mass held in the hands, kg")
    p.add_argument("--sex", choices=("male", "female"), default="male",
                   help="column of the segment tables (default male)")
    p.add_argument("--cutoff-hz", default=6.0, type=float,
                   help="low-pass cut-off of the markers, Hz (default 6, Winter 2009)")
    p.add_argument("--out", default=None, help="write the moment over time here (CSV)")


def _run_top_down(args) -> tuple[dict, str]:
    from ..stages.top_down import top_down

    summ = top_down(args.path, args.out, mass_kg=args.mass_kg, load_kg=args.load_kg,
                    sex=args.sex, cutoff_hz=args.cutoff_hz)
    text = (f"{summ['source']}: peak L5/S1 extension moment {summ['peak_l5s1_moment_Nm']:.1f} "
            f"N·m at {summ['peak_time_s']:.2f} s ({summ['load_kg']:g} kg load; without it "
            f"{summ['peak_without_load_Nm']:.1f} N·m)"
            + (f"\n  → {summ['out']}" if args.out else ""))
    return summ, text


#: The family's commands: name → (help, options, run).
COMMANDS = {"angles": (ANGLES_HELP, _args_angles, _run_angles),
            "top-down": (TOP_DOWN_HELP, _args_top_down, _run_top_down)}
