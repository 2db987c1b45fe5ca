"""The step functions of a cycle compiled to machine code once, cached on disk.

Ipopt spends most of a cycle's solve evaluating the step functions that
:class:`~.cycle_nlp.CycleNLP` maps over the steps (the Lagrangian's Hessian, the linked
constraint Jacobian, the constraints, the objective). CasADi evaluates their ``SX``
graphs in its virtual machine; the same graphs as C code, compiled, evaluate several times
faster and give the same bits (the same operations in the same order; no fast-math).
:func:`compiled` generates the C code of a set of functions with ``casadi.CodeGenerator``,
compiles it into a shared library with the Tiny C Compiler (``tcc``, Debian's package
``tcc``, which ``tools/setup.sh`` installs where it can: it compiles the megabytes of C of
the step functions in a fraction of a second, where an optimising compiler takes tens of
seconds), and loads it with ``casadi.external``.

The library is cached under a key of what it computes: the SHA-256 of the functions'
``serialize()`` text (their expression graphs, constants included), the compiler's
command and CasADi's version. A second process, stage or session with the same model
structure loads it in milliseconds. The cache directory is ``$TRUNKDYN_CACHE``, else
``$XDG_CACHE_HOME/trunkdyn``, else ``~/.cache/trunkdyn`` (:mod:`trunkdyn.runtime.cache`);
a library is written to a
temporary name and renamed into place, so concurrent processes never load a partial one.

Without a compiler (``tcc`` not on the PATH) or with ``TRUNKDYN_COMPILE=0`` the functions
stay CasADi's virtual machine, with one notice in the log; the numbers are the same either
way.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from ..runtime.cache import ENV_CACHE, cache_dir
from ..runtime.clib import ENV_COMPILE
from ..runtime.log import get_logger

__all__ = ["compiled", "compiled_lazy", "derived_key", "cache_dir", "compiler", "ENV_CACHE", "ENV_COMPILE"]

_log = get_logger(__name__)

#: The compiler and its flags (a shared library, position independent; tcc links libm by
#: itself).
_COMMAND = ("tcc", "-shared", "-fPIC")
_NOTICE: dict = {}


def compiler(environ=None) -> str | None:
    """The compiler's path, or None when compiling is off or there is none."""
    env = os.environ if environ is None else environ
    if env.get(ENV_COMPILE, "1").strip() == "0":
        return None
    return shutil.which(_COMMAND[0])


def _key(functions: dict, cc: str) -> str:
    h = hashlib.sha256()
    h.update(f"casadi {ca.__version__}\0{' '.join(_COMMAND)}\0".encode())
    for name in sorted(functions):
        h.update(name.encode() + b"\0")
        h.update(functions[name].serialize().encode())
    return h.hexdigest()[:24]


def derived_key(*parts) -> str:
    """A library key for functions derived from ``parts`` (text or bytes that determine
    them, e.g. the serialised graph they are derived from and the source of the code that
    derives them), with CasADi's version, the compiler's command and this module's source
    (the code generation)."""
    h = hashlib.sha256(f"derived\0casadi {ca.__version__}\0{' '.join(_COMMAND)}\0".encode())
    h.update(Path(__file__).read_bytes())
    for part in parts:
        h.update(b"\0" + (part if isinstance(part, bytes) else str(part).encode()))
    return h.hexdigest()[:24]


def _build(functions: dict, reverse: tuple, library: Path, cc: str) -> None:
    """Generate the C code of ``functions`` (and the first reverse derivative of those in
    ``reverse``, which CasADi's ``nlpsol`` asks for when it computes the multipliers of
    the solution) and compile it into ``library``, atomically."""
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as tmp:
        name = library.stem
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for fname in sorted(functions):
            gen.add(functions[fname])
            if fname in reverse:
                gen.add(functions[fname].reverse(1))
        gen.generate(f"{tmp}{os.sep}")      # a prefix: no change of the working directory
        out = Path(tmp) / f"{name}.so"
        proc = subprocess.run([cc, *_COMMAND[1:], "-o", str(out), str(Path(tmp) / f"{name}.c"),
                               "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{cc} failed ({proc.returncode}): {proc.stderr.strip()[:500]}")
        os.replace(out, library)


def compiled(functions: dict, reverse: tuple = (), environ=None) -> dict:
    """``functions`` (name → ``casadi.Function``) as compiled externals with the same names,
    signatures and results, from the cache or built now (module docstring); the functions
    themselves where no compiler is available or compiling fails (a notice in the log)."""
    return compiled_lazy(lambda: functions, {k: f.name() for k, f in functions.items()},
                         reverse, environ=environ,
                         key=None if compiler(environ) is None else _key(functions, ""))


def compiled_lazy(build, names: dict, reverse: tuple = (), *, key: str | None = None,
                  environ=None) -> dict:
    """:func:`compiled` for functions that are expensive to derive: ``build()`` returns
    them (name → ``casadi.Function``, whose CasADi names are ``names``) and is called only
    when the library is not in the cache or there is no compiler. ``key`` names the
    library; the caller makes it a digest of everything that determines the functions
    (their graphs are then never serialised to compute it)."""
    cc = compiler(environ)
    if cc is None:
        if not _NOTICE.get("none"):
            _NOTICE["none"] = True
            _log.info("no tcc on the PATH (or %s=0): the step functions run in CasADi's "
                      "virtual machine (the same results, slower)", ENV_COMPILE)
        return dict(build())
    if key is None:
        functions = build()
        key = _key(functions, cc)
    library = cache_dir(environ) / f"trunkdyn_{key}.so"
    if not library.exists():
        functions = build()
        try:
            _build(functions, reverse, library, cc)
        except (OSError, RuntimeError) as exc:
            _log.warning("compiling the step functions failed, they run in CasADi's virtual "
                         "machine: %s", exc)
            return dict(functions)
        _log.debug("compiled %s into %s", ", ".join(sorted(functions)), library)
    return {name: ca.external(fname, str(library)) for name, fname in names.items()}
