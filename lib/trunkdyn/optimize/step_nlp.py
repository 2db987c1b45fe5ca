"""One time step of the muscle-force problem as a CasADi NLP, compiled once, solved many times.

:class:`CasadiNLP` takes the per-step Pyomo model (:func:`~.formulation.build_step_model`),
translates it (:func:`~.translate.pyomo_to_casadi`) and compiles an Ipopt solver whose
parameters are the model's mutable ``Param``s: the kinematics and the previous state of a
step are numbers passed to the same solver. It also gives the step's objective, constraint,
Jacobian and Lagrangian-Hessian functions that :class:`~.cycle_nlp.CycleNLP` maps over the
steps of a cycle.

The step's Ipopt solver evaluates its gradient, constraint Jacobian and Lagrangian
Hessian as compiled code (:mod:`~.compiled`): the very functions CasADi derives for the
solver, so its iterates are the same bits as with CasADi's virtual machine, and faster
(measured: benchmarks/README.md).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import SolverError
from .compiled import compiled_lazy, derived_key
from .ipopt import IPOPT_OPTIONS, SolveResult, solve_result
from .translate import is_constant, pyomo_to_casadi

__all__ = ["CasadiNLP", "compiled_derivatives"]

#: The derivative functions of CasADi's ``nlpsol`` (their names there) and the option
#: that hands each to a solver in place of deriving it again.
_DERIVATIVES = {"nlp_grad_f": "grad_f", "nlp_jac_g": "jac_g", "nlp_hess_l": "hess_lag"}


def compiled_derivatives(nlp: dict, options: dict | None = None) -> dict:
    """The gradient, constraint Jacobian and Lagrangian Hessian that CasADi's ``nlpsol``
    derives for ``nlp`` (its x, p, f and g) with ``options``, compiled where a compiler is
    available (:mod:`~.compiled`), as the options that hand them to an Ipopt solver
    (``grad_f``, ``jac_g``, ``hess_lag``; no Hessian under Ipopt's limited-memory
    approximation, which uses none).

    They are taken from a solver made for the purpose, so a solver given them iterates
    exactly as one that derives them itself. The library's key is the NLP's graph, the
    options that can change what ``nlpsol`` derives (every one but Ipopt's own, and
    Ipopt's Hessian approximation) and this module's source: a cached library is loaded
    without deriving anything."""
    options = dict(options or {})
    names = dict(_DERIVATIVES)
    if options.get("ipopt.hessian_approximation") == "limited-memory":
        names.pop("nlp_hess_l")
    deriving = sorted((k, repr(v)) for k, v in options.items()
                      if not k.startswith("ipopt.") or k == "ipopt.hessian_approximation")
    graph = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize()
    key = derived_key(graph, "nlpsol derivatives", repr(deriving), Path(__file__).read_bytes())

    def build():
        oracle = ca.nlpsol("trunkdyn_oracle", "ipopt", nlp, options)
        return {name: oracle.get_function(name) for name in names}

    fns = compiled_lazy(build, {name: name for name in names}, key=key)
    return {option: fns[name] for name, option in names.items()}


class CasadiNLP:
    """An Ipopt solver compiled once from a Pyomo model (see module docstring).

    Parameters
    ----------
    model : pyomo ConcreteModel
        Its active objective and active constraints form the NLP; its unfixed variables
        (with their bounds) the decision vector; its mutable parameters the parameters.
    options : dict, optional
        CasADi/Ipopt options, merged over :data:`IPOPT_OPTIONS`.

    Attributes
    ----------
    variables, params, constraints : lists of Pyomo component data, in NLP order.
    function : casadi.Function
        (x, p) → (objective, constraint bodies): the whole translated model (for
        evaluation; :class:`CycleNLP` maps the separate :meth:`objective_function`,
        :meth:`constraint_function` and derivative functions over time steps).
    """

    def __init__(self, model, options: dict | None = None):
        import pyomo.environ as pyo

        self.model = model
        self.variables = [v for v in model.component_data_objects(pyo.Var, descend_into=True)
                          if not v.fixed]
        self.params = [p for comp in model.component_objects(pyo.Param, descend_into=True)
                       if comp.mutable for p in comp.values()]
        self.constraints = list(model.component_data_objects(pyo.Constraint, active=True,
                                                             descend_into=True))
        objectives = list(model.component_data_objects(pyo.Objective, active=True,
                                                       descend_into=True))
        if len(objectives) != 1:
            raise SolverError(f"the model must have one active objective, has {len(objectives)}")
        self.var_index = {id(v): k for k, v in enumerate(self.variables)}
        self.param_index = {id(p): k for k, p in enumerate(self.params)}
        x = ca.SX.sym("x", len(self.variables))
        p = ca.SX.sym("p", len(self.params))
        sense = 1.0 if objectives[0].sense == pyo.minimize else -1.0
        # A bound that involves mutable parameters moves into the constraint function
        # (g = body − bound), so that changing the parameter changes the constraint.
        exprs, lbg, ubg = [objectives[0].expr], [], []
        for c in self.constraints:
            lo, hi = c.lower, c.upper
            lo_fixed = lo is None or is_constant(lo)
            hi_fixed = hi is None or is_constant(hi)
            if lo_fixed and hi_fixed:
                exprs.append(c.body)
                lbg.append(-np.inf if lo is None else pyo.value(lo))
                ubg.append(np.inf if hi is None else pyo.value(hi))
            elif c.equality or hi is None or lo is None:
                bound = lo if lo is not None else hi
                exprs.append(c.body - bound)
                lbg.append(0.0 if lo is not None else -np.inf)
                ubg.append(0.0 if hi is not None else np.inf)
            else:
                raise SolverError(f"constraint {c.name}: two parameter-dependent bounds are "
                                  "not supported by the translation to CasADi")
        out = pyomo_to_casadi(exprs, self.var_index, self.param_index, x, p)
        # CasADi's common-subexpression elimination shrinks the translated graph and the
        # derivative graphs built from it (sizes: benchmarks/README.md).
        f = ca.cse(sense * out[0])
        g = ca.cse(ca.vertcat(*out[1:])) if self.constraints else ca.SX(0, 1)
        self._finish(x, p, f, g, lbx=[-np.inf if v.lb is None else v.lb for v in self.variables],
                     ubx=[np.inf if v.ub is None else v.ub for v in self.variables],
                     lbg=lbg, ubg=ubg, options=options)

    def _finish(self, x, p, f, g, *, lbx, ubx, lbg, ubg, options) -> None:
        self.lbg = np.array(lbg, float)
        self.ubg = np.array(ubg, float)
        self.lbx = np.array(lbx, float)
        self.ubx = np.array(ubx, float)
        self.options = dict(IPOPT_OPTIONS)
        self.options.update(options or {})
        self.function = ca.Function("model", [x, p], [f, g], ["x", "p"], ["f", "g"])
        self._nlp = {"x": x, "p": p, "f": f, "g": g}
        self._solvers = {}          # Ipopt solvers of this step, made on first use
        self._derived = None        # their derivative functions, compiled on first use

    def parts(self) -> dict:
        """What :meth:`from_parts` rebuilds this NLP from: its graph (``serialize()``), its
        bounds and the model's current variable and parameter values (plain data, for
        :func:`~.schemes.step_problem`'s cache)."""
        return {"function": self.function.serialize(), "lbx": self.lbx, "ubx": self.ubx,
                "lbg": self.lbg, "ubg": self.ubg, "x0": self.var_values(),
                "p0": self.param_values()}

    @classmethod
    def from_parts(cls, parts: dict, options: dict | None = None) -> "CasadiNLP":
        """The NLP of :meth:`parts`, without its Pyomo model: the same expression graph
        (the stored function evaluated on new symbols gives the same operations in the
        same order, so every derivative and compiled function is the same, tested), the
        same bounds and values. ``variables`` and ``params`` are placeholders (``None``)
        of the right lengths; there is no model to write a solution back into."""
        self = cls.__new__(cls)
        fn = ca.Function.deserialize(parts["function"])
        x = ca.SX.sym("x", fn.size1_in(0))
        p = ca.SX.sym("p", fn.size1_in(1))
        f, g = fn(x, p)
        self.model = None
        self.variables = [None] * x.size1()
        self.params = [None] * p.size1()
        self.constraints = [None] * g.size1()
        self.var_index, self.param_index = {}, {}
        self._x0 = np.array(parts["x0"], float)
        self._p0 = np.array(parts["p0"], float)
        self._finish(x, p, f, g, lbx=parts["lbx"], ubx=parts["ubx"], lbg=parts["lbg"],
                     ubg=parts["ubg"], options=options)
        return self

    @property
    def solver(self):
        """Ipopt on this step alone, with the NLP's own options (made on first use)."""
        return self._solver_for(None)

    def derivative_functions(self) -> dict:
        """The solver's gradient, constraint Jacobian and Lagrangian Hessian
        (:func:`compiled_derivatives` of this NLP), made once."""
        if self._derived is None:
            self._derived = compiled_derivatives(self._nlp, self.options)
        return self._derived

    def _solver_for(self, extra: dict | None):
        """The solver with ``extra`` Ipopt options (made once per option set), on the
        compiled derivative functions (:meth:`derivative_functions`)."""
        key = None if not extra else tuple(sorted(extra.items()))
        if key not in self._solvers:
            opts = dict(self.options)
            opts.update(extra or {})
            opts.update(self.derivative_functions())
            self._solvers[key] = ca.nlpsol("trunkdyn" if key is None else "trunkdyn_opts",
                                           "ipopt", self._nlp, opts)
        return self._solvers[key]

    def hessian_function(self):
        """(x, p, lam_f, lam_g) → upper triangle of the Lagrangian's Hessian (symbolic)."""
        if getattr(self, "_hess", None) is None:
            x, p, f, g = (self._nlp[k] for k in ("x", "p", "f", "g"))
            lam_f = ca.SX.sym("lam_f")
            lam_g = ca.SX.sym("lam_g", g.size1())
            lag = lam_f * f + ca.dot(lam_g, g)
            self._hess = ca.Function("hess_step", [x, p, lam_f, lam_g],
                                     [ca.triu(ca.hessian(lag, x)[0])])
        return self._hess

    def objective_function(self):
        """(x, p) → (f, ∂f/∂x): the objective alone, without the constraints' graph."""
        if getattr(self, "_obj", None) is None:
            x, p, f = (self._nlp[k] for k in ("x", "p", "f"))
            self._obj = ca.Function("objective", [x, p], [f, ca.gradient(f, x)])
        return self._obj

    def constraint_function(self):
        """(x, p) → g: the constraint bodies alone."""
        if getattr(self, "_con", None) is None:
            x, p, g = (self._nlp[k] for k in ("x", "p", "g"))
            self._con = ca.Function("constraints", [x, p], [g])
        return self._con

    def jacobian_function(self):
        """(x, p) → ∂g/∂x (symbolic)."""
        if getattr(self, "_jac", None) is None:
            x, p, g = (self._nlp[k] for k in ("x", "p", "g"))
            self._jac = ca.Function("jac_x", [x, p], [ca.jacobian(g, x)])
        return self._jac

    def linked_jacobian_function(self, p_idx, x_idx):
        """(x, p) → (g, ∂g/∂x, ∂g/∂x_prev) for a step whose parameters ``p_idx`` are the
        previous step's variables ``x_idx``: g and one symbolic Jacobian of g with respect
        to x and those parameters (sharing their sub-expressions), the last block placed
        in the columns of the variables it is linked to (sparse)."""
        key = (tuple(int(k) for k in p_idx), tuple(int(j) for j in x_idx))
        cache = self.__dict__.setdefault("_linked_jac", {})
        if key not in cache:
            x, p, g = (self._nlp[k] for k in ("x", "p", "g"))
            nx = x.size1()
            jac = ca.jacobian(g, ca.vertcat(x, p[list(key[0])]))
            link = ca.DM(ca.Sparsity.triplet(len(key[0]), nx, list(range(len(key[0]))),
                                             list(key[1])), 1.0)
            cache[key] = ca.Function("jac_linked", [x, p],
                                     [g, jac[:, :nx], ca.mtimes(jac[:, nx:], link)])
        return cache[key]

    # -- indices -------------------------------------------------------------------------
    def var_positions(self, component) -> np.ndarray:
        """Positions in x of the data of an (indexed) Pyomo Var, in index order."""
        return np.array([self.var_index[id(v)] for v in component.values()
                         if id(v) in self.var_index], int)

    def param_positions(self, component) -> np.ndarray:
        return np.array([self.param_index[id(v)] for v in component.values()], int)

    def constraint_positions(self, component) -> np.ndarray:
        ids = {id(c): k for k, c in enumerate(self.constraints)}
        return np.array([ids[id(c)] for c in component.values() if id(c) in ids], int)

    # -- values --------------------------------------------------------------------------
    def param_values(self) -> np.ndarray:
        if self.model is None:
            return self._p0.copy()
        return np.array([p.value for p in self.params], float)

    def var_values(self) -> np.ndarray:
        if self.model is None:
            return self._x0.copy()
        return np.array([np.nan if v.value is None else v.value for v in self.variables], float)

    def evaluate(self, xv, pv=None):
        """(objective, constraint bodies) at ``xv`` (and parameters ``pv``)."""
        pv = self.param_values() if pv is None else pv
        f, g = self.function(xv, pv)
        return float(f), np.asarray(g).ravel()

    def solve(self, x0=None, *, p=None, lbx=None, ubx=None, lbg=None, ubg=None,
              lam_g0=None, lam_x0=None, write_back: bool = True,
              options: dict | None = None) -> SolveResult:
        """Solve with the model's current parameter values (or ``p``).

        Bounds default to the model's; pass arrays to override them for this solve only
        (e.g. to relax a group of constraints). ``options`` are extra Ipopt options (a
        solver per option set is compiled once and kept). The solution is written back
        into the Pyomo variables unless ``write_back`` is false (or the NLP was rebuilt
        from its parts and has none).
        """
        solver = self._solver_for(options)
        pv = self.param_values() if p is None else np.asarray(p, float)
        lbx = self.lbx if lbx is None else lbx
        ubx = self.ubx if ubx is None else ubx
        lbg = self.lbg if lbg is None else lbg
        ubg = self.ubg if ubg is None else ubg
        if x0 is None:
            x0 = np.nan_to_num(self.var_values(), nan=0.0)
        x0 = np.clip(x0, lbx, ubx)
        kw = dict(x0=x0, p=pv, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        if lam_g0 is not None:
            kw["lam_g0"] = lam_g0
        if lam_x0 is not None:
            kw["lam_x0"] = lam_x0
        sol = solver(**kw)
        res = solve_result(sol, solver.stats(), lbx, ubx, lbg, ubg)
        if write_back and self.model is not None:
            for v, val in zip(self.variables, res.x):
                v.set_value(float(val), skip_validation=True)
        return res
