"""Command-line piece of ``trunkdyn fingerprint`` (the ``trial_inputs`` DVC stage): its
options and the call of :func:`trunkdyn.stages.fingerprint.write_fingerprint`."""

from __future__ import annotations

__all__ = ["FINGERPRINT_HELP", "args_fingerprint", "run_fingerprint"]

FINGERPRINT_HELP = ("pipeline stage: SHA-256 of code files and the values of parameter "
                    "sections, as JSON (the per-trial stages' one input for both)")


def args_fingerprint(p) -> None:
    p.add_argument("paths", nargs="+", help="code files or directories (their *.py files)")
    p.add_argument("--sections", nargs="+", required=True,
                   help="sections of the parameters to include, e.g. preprocess stability")
    p.add_argument("--params", default=None, metavar="PARAMS_YAML",
                   help="study parameters (default: the library's defaults, the same as the "
                        "committed params.yaml)")
    p.add_argument("--out", required=True, help="write the fingerprint (JSON) here")


def run_fingerprint(args):
    from .config import load_config
    from .stages.fingerprint import write_fingerprint

    fp = write_fingerprint(args.paths, args.sections, load_config(args.params), args.out)
    payload = {"out": args.out, "code_files": len(fp["code"]), "sections": list(fp["params"])}
    return payload, (f"fingerprint of {len(fp['code'])} code files and "
                     f"{', '.join(fp['params'])} → {args.out}")
