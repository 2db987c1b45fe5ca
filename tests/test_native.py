"""The stability kernels' C translation against their numba-compiled reference, and the
compilation that builds it (trunkdyn.stability.native, trunkdyn.runtime.clib)."""

from __future__ import annotations

import dataclasses
import logging
import re

import numpy as np
import pytest

from trunkdyn.runtime import clib
from trunkdyn.stability import fnn_dimension, lyapunov as ly, max_lyapunov, native
from trunkdyn.stability import neighbours as nbm

needs_cc = pytest.mark.skipif(native.native_library() is None,
                              reason="no C compiler: the numba route is the only one")


def _c_declarations() -> dict:
    """name → argument kinds ("p" pointer, "i" int64) of the functions of kernels.c."""
    text = native.SOURCE.read_text()
    out = {}
    for name, args in re.findall(r"^i64 (\w+)\(([^)]*)\)", text, flags=re.M):
        kinds = ["p" if "*" in a else "i" for a in args.split(",")]
        out[name] = "".join(kinds)
    return out


def test_ctypes_signatures_are_the_c_declarations():
    decl = _c_declarations()
    assert decl == native._SIGNATURES
    # the check fails on a miscounted signature (one argument short)
    wrong = dict(native._SIGNATURES, kd_theiler_nn=native._SIGNATURES["kd_theiler_nn"][:-1])
    assert decl != wrong


def _same(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@needs_cc
@pytest.mark.parametrize("d", [1, 3, 4, 6, 7])
def test_kd_tree_and_theiler_search_are_numba_s_bits(d):
    rng = np.random.default_rng(d)
    for m in (40, 900):
        pts = rng.standard_normal((m, d))
        pts[::9] = pts[3]                                   # exact ties and a degenerate box
        tree = nbm._kd_build(pts, 16)
        assert _same(tree, nbm._kd_build.numba(pts, 16))
        for theiler in (0, 4, 15):
            assert _same(nbm._kd_theiler_nn(pts, theiler, *tree),
                         nbm._kd_theiler_nn.numba(pts, theiler, *tree))


@needs_cc
def test_divergence_kernels_are_numba_s_bits():
    rng = np.random.default_rng(7)
    x = np.cumsum(rng.standard_normal(3000))
    x[500:620] = 1.0                                        # zero distances on a diagonal
    n = 2800
    nb = (np.arange(n) + rng.integers(60, 500, n)) % n
    nb[100:400] = np.arange(100, 400) + 31                  # one long run of constant offset
    nb[520:560] = np.arange(520, 560) + 40
    runs = ly._curve_runs(nb, 150, n)
    assert _same(runs, ly._curve_runs.numba(nb, 150, n))
    ra, rl, order, ub, us, ul, ud = runs
    for dim, delay in ((3, 10), (6, 5), (1, 1)):
        sel = us + ud + ul + (dim - 1) * delay <= x.size
        if not sel.all():
            continue
        buf_c, buf_n = np.zeros(int(ul.sum())), np.zeros(int(ul.sum()))
        k = us.size
        assert ly._curve_d2(x, us, ul, ud, 0, k, dim, delay, buf_c) == \
            ly._curve_d2.numba(x, us, ul, ud, 0, k, dim, delay, buf_n)
        assert np.array_equal(buf_c, buf_n)
        with np.errstate(divide="ignore"):
            np.log(buf_c, out=buf_c)
            np.log(buf_n, out=buf_n)
        tc, tn = np.zeros(151), np.zeros(151)
        cc, cn = np.zeros(151, np.int64), np.zeros(151, np.int64)
        ly._curve_acc(buf_c, ra, rl, order, ub, us, ul, 0, k, 150, tc, cc)
        ly._curve_acc.numba(buf_n, ra, rl, order, ub, us, ul, 0, k, 150, tn, cn)
        assert np.array_equal(tc, tn) and np.array_equal(cc, cn)
        assert (cc < cc.max()).any()                        # the zero distances were left out


def _series(n=4000, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 150.0
    return np.sin(2 * np.pi * t / 2.0) + 0.3 * np.sin(2 * np.pi * t / 0.7) \
        + 0.05 * rng.standard_normal(n)


@needs_cc
def test_estimators_give_the_same_results_by_either_route(monkeypatch):
    x = _series()
    c_lyap, c_fnn = max_lyapunov(x), fnn_dimension(x, delay_samples=20)
    monkeypatch.setattr(native, "native_library", lambda: None)
    n_lyap, n_fnn = max_lyapunov(x), fnn_dimension(x, delay_samples=20)
    for f in dataclasses.fields(c_lyap):
        assert np.array_equal(np.asarray(getattr(c_lyap, f.name)),
                              np.asarray(getattr(n_lyap, f.name))), f.name
    for f in dataclasses.fields(c_fnn):
        assert np.array_equal(np.asarray(getattr(c_fnn, f.name)),
                              np.asarray(getattr(n_fnn, f.name))), f.name


def test_without_a_compiler_the_reference_runs_with_one_notice(tmp_path, caplog):
    env = {clib.ENV_COMPILE: "0", "TRUNKDYN_CACHE": str(tmp_path)}
    clib._NOTICE.discard(native.SOURCE.name)
    with caplog.at_level(logging.INFO, logger="trunkdyn"):
        assert clib.shared_library(native.SOURCE, environ=env) is None
        assert clib.shared_library(native.SOURCE, environ=env) is None
    notices = [r for r in caplog.records if "kernels.c is not compiled" in r.getMessage()]
    assert len(notices) == 1
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(clib.c_compiler() is None, reason="no C compiler")
def test_a_library_is_cached_by_its_source_and_a_failed_build_leaves_nothing(tmp_path, caplog):
    env = {"TRUNKDYN_CACHE": str(tmp_path / "cache")}
    good = tmp_path / "one.c"
    good.write_text("long long twice(long long x) { return 2 * x; }\n")
    first = clib.shared_library(good, environ=env)
    assert first is not None and first.exists()
    assert clib.shared_library(good, environ=env) == first          # found, not rebuilt
    good.write_text("long long twice(long long x) { return x + x; }\n")
    assert clib.shared_library(good, environ=env) != first          # another source
    bad = tmp_path / "bad.c"
    bad.write_text("this is not C\n")
    with caplog.at_level(logging.INFO, logger="trunkdyn"):
        assert clib.shared_library(bad, environ=env) is None
    assert any("compiling bad.c failed" in r.getMessage() for r in caplog.records)
    left = sorted(p.name for p in (tmp_path / "cache").iterdir())
    assert len(left) == 2 and all(n.startswith("one_") and n.endswith(".so") for n in left)


@needs_cc
def test_a_non_contiguous_array_is_refused_not_misread():
    pts = np.random.default_rng(0).standard_normal((50, 6))
    with pytest.raises(ValueError, match="C-contiguous"):
        nbm._kd_build(np.asfortranarray(pts), 16)
