"""The machine's cache of derived and compiled artefacts (one directory), and results of
pure functions of the package's own source kept there as pickles.

The directory is ``$TRUNKDYN_CACHE``, else ``$XDG_CACHE_HOME/trunkdyn``, else
``~/.cache/trunkdyn``; everything in it can be deleted at any time and is rebuilt on use.

:func:`cached_pickle` keeps the result of an expensive function whose output depends only
on the package's source and library versions (the symbolic derivation of the equations of
motion and its common sub-expressions: about a second per process otherwise) under a key
of exactly those: the SHA-256 of the named source files' text, Python's and the named
libraries' versions. A file is written to a temporary name and renamed into place, so
concurrent processes never read a partial one; one that cannot be read is rebuilt (with a
notice), one that cannot be written is skipped.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
from pathlib import Path

from .log import get_logger

__all__ = ["ENV_CACHE", "cache_dir", "cached_pickle"]

_log = get_logger(__name__)

#: Environment variable: the cache directory.
ENV_CACHE = "TRUNKDYN_CACHE"


def cache_dir(environ=None) -> Path:
    """The cache directory (module docstring)."""
    env = os.environ if environ is None else environ
    if env.get(ENV_CACHE):
        return Path(env[ENV_CACHE])
    base = env.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "trunkdyn"


def source_key(name: str, sources, versions: dict) -> str:
    """The key of a cached result: ``name``, the text of the ``sources`` files, Python's
    version and ``versions`` (library name → version)."""
    h = hashlib.sha256(f"{name}\0{sys.version}\0".encode())
    for lib in sorted(versions):
        h.update(f"{lib} {versions[lib]}\0".encode())
    for path in sources:
        h.update(Path(path).read_bytes() + b"\0")
    return h.hexdigest()[:24]


def cached_pickle(name: str, build, sources, versions: dict, environ=None):
    """``build()``, or its result from the cache when the key (:func:`source_key`) matches."""
    path = cache_dir(environ) / f"{name}_{source_key(name, sources, versions)}.pickle"
    if path.exists():
        try:
            with open(path, "rb") as fh:
                return pickle.load(fh)
        except Exception as exc:        # a damaged file: rebuilt below
            _log.warning("the cached %s in %s cannot be read (%s): built again", name, path,
                         exc)
    value = build()
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{name}-")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        tmp = None
    except (OSError, pickle.PicklingError, TypeError, AttributeError) as exc:
        _log.debug("the %s is not cached (%s)", name, exc)
    finally:
        if tmp is not None:             # written in part: never left behind
            Path(tmp).unlink(missing_ok=True)
    return value
