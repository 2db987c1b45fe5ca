"""The stability estimators' kernels: C where the machine compiles it, numba otherwise.

Each loop-heavy kernel of :mod:`~.neighbours` and :mod:`~.lyapunov` is a plain Python
function (``_<name>_kernel``, the reference) with a line-by-line C translation in
``kernels.c`` (same operations in the same order: the same bits, tests/test_native.py).
:func:`kernel` returns a callable with the Python kernel's signature and results that
runs the C function, compiled once per machine by :func:`trunkdyn.runtime.clib.
shared_library` and loaded with ctypes, or, without a C compiler, the Python kernel
compiled by numba on its first call (``cache=True``: once per machine, then loaded from
``__pycache__``).

The C route is what makes a fresh process fast: loading a shared library is cheap, where
a process that uses numba pays for importing it and loading its cached kernels
(measured: benchmarks/README.md, "Cold start of the stability side").
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np

__all__ = ["kernel", "native_library", "SOURCE"]

#: The C translation of the kernels.
SOURCE = Path(__file__).with_name("kernels.c")

_I64 = ctypes.c_int64
_PTR = ctypes.c_void_p
#: C signatures: argument kinds in order ("p" an array, "i" an int64).
_SIGNATURES = {
    "kd_build": "piiipppppppp",
    "kd_theiler_nn": "piiipppppippppp",
    "curve_runs": "piiipppppppp",
    "curve_d2": "ppppiiiip",
    "curve_acc": "pppppppiiipp",
}


def numba_kernel(fn):
    """``numba.njit(cache=True, nogil=True)(fn)``, compiled on the first call."""
    compiled = None

    @functools.wraps(fn)
    def call(*args):
        nonlocal compiled
        if compiled is None:
            import numba
            compiled = numba.njit(cache=True, nogil=True)(fn)
        return compiled(*args)

    call.py_func = fn
    return call


@functools.lru_cache(maxsize=1)
def native_library():
    """The loaded C kernels (ctypes), or None where they cannot be compiled or loaded."""
    from ..runtime.clib import shared_library

    path = shared_library(SOURCE)
    if path is None:
        return None
    try:
        lib = ctypes.CDLL(str(path))
    except OSError:
        return None
    for name, kinds in _SIGNATURES.items():
        fn = getattr(lib, name)
        fn.restype = _I64
        fn.argtypes = [_PTR if k == "p" else _I64 for k in kinds]
    return lib


def _p(a: np.ndarray):
    return a.ctypes.data


def _checked(code: int, name: str) -> int:
    if code < 0:
        raise MemoryError(f"the C kernel {name} could not allocate its scratch memory")
    return int(code)


def _kd_build(lib, pts, leafsize):
    m, d = pts.shape
    minleaf = max(1, (leafsize + 1) // 2)
    maxnodes = 2 * (m // minleaf + 1)
    perm = np.empty(m, np.int64)
    start, end = np.empty(maxnodes, np.int64), np.empty(maxnodes, np.int64)
    child = np.full(maxnodes, -1, np.int64)
    sdim = np.zeros(maxnodes, np.int64)
    divlow, divhigh = np.zeros(maxnodes), np.zeros(maxnodes)
    xt = np.empty((d, m))
    n = _checked(lib.kd_build(_p(pts), m, d, int(leafsize), _p(perm), _p(start), _p(end),
                              _p(child), _p(sdim), _p(divlow), _p(divhigh), _p(xt)),
                 "kd_build")
    return (perm, xt, start[:n].copy(), end[:n].copy(), child[:n].copy(), sdim[:n].copy(),
            divlow[:n].copy(), divhigh[:n].copy())


def _kd_theiler_nn(lib, pts, theiler, perm, xt, start, end, child, sdim, divlow, divhigh):
    m, d = pts.shape
    out, outd = np.empty(m, np.int64), np.empty(m)
    _checked(lib.kd_theiler_nn(_p(pts), m, d, int(theiler), _p(perm), _p(xt), _p(start),
                               _p(end), _p(child), child.size, _p(sdim), _p(divlow),
                               _p(divhigh), _p(out), _p(outd)), "kd_theiler_nn")
    return out, outd


def _curve_runs(lib, nb, horizon, limit):
    n = nb.size
    ra, rl, order, us, ul, ud = (np.empty(n, np.int64) for _ in range(6))
    ub = np.empty(n + 1, np.int64)
    counts = np.zeros(2, np.int64)
    _checked(lib.curve_runs(_p(nb), n, int(horizon), int(limit), _p(ra), _p(rl), _p(order),
                            _p(ub), _p(us), _p(ul), _p(ud), _p(counts)), "curve_runs")
    nr, nu = int(counts[0]), int(counts[1])
    return (ra[:nr].copy(), rl[:nr].copy(), order[:nr].copy(), ub[:nu + 1].copy(),
            us[:nu].copy(), ul[:nu].copy(), ud[:nu].copy())


def _curve_d2(lib, x, us, ul, ud, u_lo, u_hi, dim, delay, buf):
    return _checked(lib.curve_d2(_p(x), _p(us), _p(ul), _p(ud), int(u_lo), int(u_hi),
                                 int(dim), int(delay), _p(buf)), "curve_d2")


def _curve_acc(lib, buf, ra, rl, order, ub, us, ul, u_lo, u_hi, horizon, total, count):
    _checked(lib.curve_acc(_p(buf), _p(ra), _p(rl), _p(order), _p(ub), _p(us), _p(ul),
                           int(u_lo), int(u_hi), int(horizon), _p(total), _p(count)),
             "curve_acc")


_WRAPPERS = {"kd_build": _kd_build, "kd_theiler_nn": _kd_theiler_nn,
             "curve_runs": _curve_runs, "curve_d2": _curve_d2, "curve_acc": _curve_acc}


def _contiguous(args):
    for a in args:
        if isinstance(a, np.ndarray) and not a.flags.c_contiguous:
            raise ValueError("the C kernels take C-contiguous arrays")


def kernel(name: str, fn):
    """A callable with ``fn``'s signature and results (module docstring): the C function
    ``name`` of ``kernels.c`` where it is compiled, else ``fn`` compiled by numba.

    The arrays passed must be C-contiguous, of ``float64`` or ``int64`` as ``fn`` expects
    them (its callers make them so); arrays that ``fn`` writes into are written in place
    by either route."""
    wrapper = _WRAPPERS[name]
    fallback = numba_kernel(fn)

    @functools.wraps(fn)
    def call(*args):
        lib = native_library()
        if lib is None:
            return fallback(*args)
        _contiguous(args)
        return wrapper(lib, *args)

    call.py_func = fn
    call.numba = fallback
    return call
