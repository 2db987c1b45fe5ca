"""Command-line pieces for recordings from other labs: the options ``--markers`` and
``--fs`` of ``trunkdyn trial`` and ``trunkdyn angles``, the ``angles`` command itself and
the text ``trial`` prints. :mod:`trunkdyn.cli` holds the table of commands; this module
keeps the part about reading recordings next to it (the layer just below the command line).
"""

from __future__ import annotations

__all__ = ["add_recording_options", "add_neighbours_option", "recording_kwargs",
           "trial_text", "args_angles", "run_angles", "ANGLES_HELP"]

ANGLES_HELP = ("thorax relative to pelvis of a recording (.c3d markers or segments, or a "
               "sensor export) → CSV of flexion, lateral bend, axial rotation")


def add_recording_options(p) -> None:
    """``--markers MAP`` (C3D: a ``ROLE: label`` YAML file) and ``--fs HZ``."""
    p.add_argument("--markers", default=None, metavar="MAP_YAML",
                   help="C3D: marker map, one 'ROLE: label' line per role (C7 T10 T8 CLAV STRN "
                        "LASI RASI LPSI RPSI SACR; THORAX PELVIS for ROTATION segments), for "
                        "labels the aliases do not match")
    p.add_argument("--fs", type=float, default=None, metavar="HZ",
                   help="sampling rate, Hz: for a file that gives none (a sensor export "
                        "without a sampling_rate_hz line is otherwise taken as 100 Hz), and "
                        "checked against the file's")


def add_neighbours_option(p) -> None:
    p.add_argument("--neighbours", choices=("all", "followable"), default=None,
                   help="neighbour pool of λmax: all vectors (Rosenstein et al. 1993, default) "
                        "or those followable for the whole horizon (nolds, neurokit2)")


def recording_kwargs(args) -> dict:
    """The reader's keyword arguments from ``--markers`` and ``--fs``."""
    from .errors import InputError

    if args.fs is not None and not args.fs > 0:
        raise InputError(f"--fs must be a positive rate in Hz, got {args.fs:g}")
    return {"markers": args.markers, "fs": args.fs}


def trial_text(payload: dict) -> str:
    """What ``trunkdyn trial`` prints without ``--json``."""
    label = " (SYNTHETIC)" if payload["synthetic"] else ""
    period = (f"{payload['cycle_period_s']:.3f} s, "
              f"{'detected' if payload['cycle_period_detected'] else 'given'}")
    rec = payload.get("recording", {})
    read = (f"\n  read {rec['c3d_content']}: thorax {rec['thorax_definition']}, pelvis "
            f"{rec['pelvis_definition']}" if "c3d_content" in rec else "")
    return (f"{payload['source']}{label}{read}\n  cycles detected {payload['cycles_detected']}"
            f" (period {period}), kept {payload['cycles_kept']} "
            f"{payload['kept_s'][0]:.2f}-{payload['kept_s'][1]:.2f} s, dropped "
            f"{payload['cycles_dropped'][0]} + {payload['cycles_dropped'][1]}\n"
            f"  AMI delay {payload['delay']} samples, FNN dimension {payload['dimension']}\n"
            f"  λmax {payload['lambda_max']:.4f} /s ({payload['lambda_per_cycle']:.4f} /cycle)"
            f" at n={payload['dim_used']}, Td={payload['delay_used']} samples, "
            f"{payload['neighbours']} neighbours")


def args_angles(p) -> None:
    p.add_argument("path", help=".c3d file or sensor export")
    p.add_argument("--out", default=None, help="write the CSV here (time_s, flexion_deg, "
                                               "lateral_bend_deg, axial_rotation_deg)")
    add_recording_options(p)
    p.add_argument("--params", default=None, metavar="PARAMS_YAML",
                   help="study parameters (preprocess.max_gap_s; default: the library's)")


def run_angles(args, config) -> tuple[dict, str]:
    """``trunkdyn angles``: the summary (``--json``) and a text of it."""
    from .stages.angles import angles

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
