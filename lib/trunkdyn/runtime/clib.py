"""C sources of the package compiled once per machine into shared libraries, cached.

:func:`shared_library` compiles a C file of the package with the machine's C compiler
(``cc``) into the cache directory (:func:`trunkdyn.runtime.cache.cache_dir`) under a key
of the source's text, the compiler's command and the processor (architecture, model and
instruction-set flags: the code is compiled for this processor, ``-march=native``, as
numba compiles for its host), written to a temporary name and renamed into place
(concurrent processes never load a partial one); a later process finds and loads it. The
flags keep IEEE arithmetic as written: optimised and vectorised
(``-O3``) but without fast-math (no reassociation of sums) and without contraction of a
multiplication and an addition into one fused operation (``-ffp-contract=off``), so a
kernel gives the same bits as its reference translation compiled by numba.

Without a compiler, with ``TRUNKDYN_COMPILE=0``, or when compiling fails, it returns None
(and logs one notice): the caller falls back to its own reference code.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

from .cache import cache_dir
from .log import get_logger

__all__ = ["ENV_COMPILE", "COMMAND", "c_compiler", "processor", "shared_library"]

_log = get_logger(__name__)

#: Environment variable: ``0`` turns every compilation of the package off (the C kernels
#: of :mod:`trunkdyn.stability` and the step functions of :mod:`trunkdyn.optimize.compiled`).
ENV_COMPILE = "TRUNKDYN_COMPILE"
#: The compiler and its flags (module docstring).
COMMAND = ("cc", "-O3", "-march=native", "-fPIC", "-shared", "-ffp-contract=off",
           "-fno-fast-math")
_NOTICE: set = set()


def c_compiler(environ=None) -> str | None:
    """The C compiler's path, or None when compiling is off or there is none."""
    env = os.environ if environ is None else environ
    if env.get(ENV_COMPILE, "1").strip() == "0":
        return None
    return shutil.which(COMMAND[0])


def processor() -> str:
    """The processor the code is compiled for: architecture, and on Linux the model name
    and instruction-set flags of ``/proc/cpuinfo``."""
    ident = [platform.machine()]
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key = line.split(":", 1)[0].strip()
                if key in ("model name", "flags", "Features") and key not in ident:
                    ident += [key, line.split(":", 1)[-1].strip()]
                if line.strip() == "":
                    break                       # the first processor is enough
    except OSError:
        ident.append(platform.processor())
    return "\0".join(ident)


def _notice(name: str, message: str) -> None:
    if name not in _NOTICE:
        _NOTICE.add(name)
        _log.info(message)


def shared_library(source: Path, environ=None) -> Path | None:
    """The shared library of the C file ``source``, compiled now or found in the cache;
    None without a compiler or when compiling fails (module docstring)."""
    source = Path(source)
    cc = c_compiler(environ)
    if cc is None:
        _notice(source.name, f"no C compiler (cc) on the PATH, or {ENV_COMPILE}=0: "
                f"{source.name} is not compiled; its reference code runs instead")
        return None
    text = source.read_bytes()
    h = hashlib.sha256(text + b"\0" + " ".join(COMMAND).encode() + b"\0"
                       + processor().encode())
    library = cache_dir(environ) / f"{source.stem}_{h.hexdigest()[:24]}.so"
    if library.exists():
        return library
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as tmp:
            out = Path(tmp) / library.name
            proc = subprocess.run([cc, *COMMAND[1:], "-o", str(out), str(source), "-lm"],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"{cc} failed ({proc.returncode}): "
                                   f"{proc.stderr.strip()[:500]}")
            os.replace(out, library)
    except (OSError, RuntimeError) as exc:
        _notice(source.name, f"compiling {source.name} failed, its reference code runs "
                f"instead: {exc}")
        return None
    _log.debug("compiled %s into %s", source.name, library)
    return library
