"""The machine's cache of results that are functions of the package's source."""

from __future__ import annotations

import logging

from trunkdyn.runtime import cache as rc


def test_a_result_is_built_once_and_again_when_its_sources_change(tmp_path):
    src = tmp_path / "module.py"
    src.write_text("x = 1\n")
    env = {rc.ENV_CACHE: str(tmp_path / "cache")}
    calls = []

    def build():
        calls.append(1)
        return {"value": len(calls)}

    first = rc.cached_pickle("thing", build, [src], {"lib": "1.0"}, environ=env)
    again = rc.cached_pickle("thing", build, [src], {"lib": "1.0"}, environ=env)
    assert first == again == {"value": 1} and len(calls) == 1
    assert rc.cached_pickle("thing", build, [src], {"lib": "2.0"}, environ=env) == {"value": 2}
    src.write_text("x = 2\n")
    assert rc.cached_pickle("thing", build, [src], {"lib": "1.0"}, environ=env) == {"value": 3}
    assert not list((tmp_path / "cache").glob(".thing-*"))      # no temporary file left


def test_a_damaged_file_is_rebuilt_with_a_notice(tmp_path, caplog):
    src = tmp_path / "module.py"
    src.write_text("x = 1\n")
    env = {rc.ENV_CACHE: str(tmp_path)}
    rc.cached_pickle("thing", lambda: 1, [src], {}, environ=env)
    (path,) = tmp_path.glob("thing_*.pickle")
    path.write_bytes(b"not a pickle")
    with caplog.at_level(logging.WARNING, logger="trunkdyn"):
        assert rc.cached_pickle("thing", lambda: 2, [src], {}, environ=env) == 2
    assert "cannot be read" in caplog.text
    assert rc.cached_pickle("thing", lambda: 3, [src], {}, environ=env) == 2   # rewritten


def test_a_result_that_cannot_be_pickled_is_returned_and_leaves_no_file(tmp_path):
    src = tmp_path / "module.py"
    src.write_text("x = 1\n")
    env = {rc.ENV_CACHE: str(tmp_path / "cache")}
    value = {"f": lambda: 1}                                    # lambdas do not pickle
    assert rc.cached_pickle("thing", lambda: value, [src], {}, environ=env) is value
    assert not list((tmp_path / "cache").iterdir())             # neither partial nor final


def test_the_cached_derivation_is_the_derivation(tmp_path, monkeypatch):
    """Lagrange's equations from the cache equal those derived now, term by term."""
    from trunkdyn.model import eom

    monkeypatch.setenv(rc.ENV_CACHE, str(tmp_path))
    fresh = eom._derive()
    eom.derive.cache_clear()
    try:
        built = eom.derive()                                    # derived, written
        eom.derive.cache_clear()
        loaded = eom.derive()                                   # read back
        assert list(tmp_path.glob("derivation_*.pickle"))
        for d in (built, loaded):
            assert d.q == fresh.q and d.params == fresh.params
            assert all(a == b for a, b in zip(d.residual, fresh.residual))
            assert d.mass_matrix == fresh.mass_matrix
    finally:
        eom.derive.cache_clear()
