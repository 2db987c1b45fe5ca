"""The derivation's symbolic expressions as Pyomo expressions of a time step.

The sympy derivation of the equations of motion (:mod:`trunkdyn.model.eom`) is reduced to
common sub-expressions once (kept in the machine's cache) and converted into named Pyomo
Expressions on a step's block: the mass matrix M(q) and the bias b(q, q̇) of eq. 5.12
(:func:`rigid_body_terms`) and, for a movement on a moving pelvis, the terms its motion adds
(:func:`base_terms`). ``setup`` is a :class:`~trunkdyn.optimize.formulation.Setup`: its
subject, rest lengths, disc properties and gravity are the derivation's parameters.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from ..model import geometry as geo

__all__ = ["eom_cse", "base_cse", "rigid_body_terms", "base_terms"]


@lru_cache(maxsize=1)
def eom_cse():
    """Common sub-expressions of M(q) (upper triangle) and b(q, q̇), kept in the machine's
    cache (:func:`trunkdyn.runtime.cache.cached_pickle`) under the derivation's sources,
    this module's and sympy's version."""
    import sympy as sp

    from ..model.eom import DERIVATION_SOURCES
    from ..runtime.cache import cached_pickle

    return cached_pickle("eom_cse", _eom_cse_build, (*DERIVATION_SOURCES, Path(__file__)),
                         {"sympy": sp.__version__})


def _eom_cse_build():
    import sympy as sp

    from ..model.eom import derive

    d = derive()
    upper = [(i, k) for i in range(geo.N_DOF) for k in range(i, geo.N_DOF)]
    exprs = [d.mass_matrix[i, k] for i, k in upper] + list(d.bias)
    repl, reduced = sp.cse(exprs)
    return d, upper, repl, reduced


@lru_cache(maxsize=1)
def base_cse():
    """Common sub-expressions of the moving pelvis's terms (:func:`trunkdyn.model.eom.
    _base_terms`), kept in the machine's cache like :func:`eom_cse`'s."""
    import sympy as sp

    from ..model.eom import DERIVATION_SOURCES
    from ..runtime.cache import cached_pickle

    return cached_pickle("base_cse", _base_cse_build, (*DERIVATION_SOURCES, Path(__file__)),
                         {"sympy": sp.__version__})


def _base_cse_build():
    import sympy as sp

    from ..model.eom import derive

    d = derive()
    repl, reduced = sp.cse(list(d.base_terms))
    return d, repl, reduced


def _sympy_to_pyomo(block, name: str, setup, d, repl, reduced, values: dict):
    """Pyomo expressions of sympy's common sub-expressions ``repl`` and results ``reduced``
    (one ``block.<name>`` Expression per sub-expression), the derivation's parameters set
    to the setup's numbers and the symbols of ``values`` to their Pyomo expressions."""
    import pyomo.environ as pyo
    from pyomo.core.expr.sympy_tools import PyomoSympyBimap, Sympy2PyomoVisitor

    from ..model.eom import parameter_vector

    symbols = PyomoSympyBimap()
    env = symbols.sympy2pyomo
    env.update((s, float(v)) for s, v in zip(d.params, parameter_vector(
        setup.subject, setup.rest, setup.props, setup.gravity)))
    env.update(values)
    convert = Sympy2PyomoVisitor(symbols).walk_expression   # one walker for all
    cse = pyo.Expression(range(len(repl)))
    setattr(block, name, cse)
    for k, (sym, e) in enumerate(repl):
        cse[k] = convert(e)
        env[sym] = cse[k]
    return [convert(e) for e in reduced]


def base_terms(block, setup, q, qd, base):
    """Pyomo expressions (18) of what the pelvis's prescribed motion ``base`` (Params in
    the order of :data:`trunkdyn.model.eom.BASE_NAMES`) adds to the equations of motion."""
    d, repl, reduced = base_cse()
    values = dict(zip(d.q, q)) | dict(zip(d.qd, qd)) | dict(zip(d.base, base))
    return _sympy_to_pyomo(block, "base_cse", setup, d, repl, reduced, values)


def rigid_body_terms(block, setup, q, qd):
    """Pyomo expressions of M(q) (18 × 18 nested list) and b(q, q̇) (18) on ``block``.

    The sympy common sub-expressions become ``block.cse`` (named Expressions, which the
    translation to CasADi takes once), converted by Pyomo's ``Sympy2PyomoVisitor`` (the
    walker of ``sympy2pyomo_expression``, built once here). Its symbol map is filled
    directly, as the derivation's symbols are not Pyomo's: model constants → numbers, q
    and q̇ → the step's expressions, each CSE symbol → its Expression. The CSE has sums,
    products, squares, sin and cos only, for which Pyomo's conversion builds the
    expressions a direct one would (a square root would become ``x**0.5``, a reciprocal
    ``x**-1.0``); it is slower, once per model (benchmarks/README.md).
    """
    d, upper, repl, reduced = eom_cse()
    out = _sympy_to_pyomo(block, "cse", setup, d, repl, reduced,
                          dict(zip(d.q, q)) | dict(zip(d.qd, qd)))
    mass = [[None] * geo.N_DOF for _ in range(geo.N_DOF)]
    for (i, k), e in zip(upper, out[:len(upper)]):
        mass[i][k] = mass[k][i] = e
    return mass, out[len(upper):]
