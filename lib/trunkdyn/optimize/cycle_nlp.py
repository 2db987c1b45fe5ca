"""The per-step problem chained over consecutive steps: one simultaneous NLP of a cycle.

:class:`CycleNLP` binds step t's previous-state parameters to step t−1's variables and maps
the step's functions (:class:`~.step_nlp.CasadiNLP`) over the steps, so the derivatives are
built once for one step; the Jacobian and the Lagrangian's Hessian are assembled from the
per-step blocks (block-bidiagonal and block-diagonal). The mapped functions are evaluated
by :func:`evaluation_threads` threads.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import InputError
from .ipopt import SolveResult, solve_result, tune_allocator
from .compiled import compiled_lazy, derived_key
from .step_nlp import CasadiNLP

__all__ = ["CycleNLP", "evaluation_threads", "THREADS_ENV"]

#: Environment variable: threads that evaluate a chained NLP's per-step functions
#: (:class:`CycleNLP`); default, the CPUs this process may run on.
THREADS_ENV = "TRUNKDYN_THREADS"


def evaluation_threads(environ=None) -> int:
    """Threads for :class:`CycleNLP`'s mapped step functions: ``TRUNKDYN_THREADS`` if set
    (a positive integer), else the CPUs available to this process. Every step's block is
    evaluated by one thread with the same instructions, so the count changes the time,
    never a number (tests/test_optimize.py)."""
    import os

    env = os.environ if environ is None else environ
    raw = env.get(THREADS_ENV, "").strip()
    if not raw:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:          # not on Linux
            return max(1, os.cpu_count() or 1)
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise InputError(f"{THREADS_ENV}={raw!r}: expected a positive integer", source=THREADS_ENV)
    return n


class CycleNLP:
    """The per-step Pyomo model chained over consecutive steps: one simultaneous NLP.

    Step t's previous-state parameters are bound to step t−1's variables (for t ≥ 1, and
    for t = 0 to the last step's with ``periodic``: a closed cycle); all other parameters
    (the kinematics, and an open chain's step-0 previous state) are NLP parameters, so one
    compiled solver serves every window of ``n_steps`` steps: the whole cycle
    (simultaneous scheme) or the look-ahead window of the per-step scheme.
    The objective is the sum of the steps' objectives. The step model's translated
    function is mapped over the steps, so the derivatives are built once for one step,
    not for the whole window.

    Parameters
    ----------
    step : CasadiNLP
        Translated per-step model.
    links : list of (param positions, variable positions)
        Which parameters of step t take which variables of step t−1.
    n_steps : int
        Number of chained steps.
    options : dict, optional
        Extra Ipopt options, merged over the step model's.
    periodic : bool
        Close the chain: step 0 is linked to step ``n_steps − 1`` as every step to its
        predecessor (its Jacobian block sits in the last column of the first block row).
    threads : int, optional
        Threads that evaluate the mapped step functions (default
        :func:`evaluation_threads`). Function evaluations are the larger part of a
        cycle's solve, and a second thread shortens them at the same iterates
        (benchmarks/README.md, "Two threads for the cycle's function evaluations").
    """

    def __init__(self, step: CasadiNLP, links, n_steps: int, options: dict | None = None,
                 threads: int | None = None, periodic: bool = False):
        tune_allocator()
        self.step = step
        n_p = len(step.params)
        nx = len(step.variables)
        self.n_steps, self.nx, self.n_p = n_steps, nx, n_p
        X = ca.MX.sym("X", nx, n_steps)
        P = ca.MX.sym("P", n_p, n_steps)
        p_idx, x_idx = (np.concatenate([np.asarray(a, int) for a in part])
                        for part in zip(*links))
        sel = ca.DM.zeros(n_p, 1)
        sel[p_idx.tolist()] = 1
        cols = []
        if periodic:                    # step 0's previous state is the last step's
            prev = ca.MX.zeros(n_p, 1)
            prev[p_idx.tolist()] = X[x_idx.tolist(), n_steps - 1]
            cols.append((1 - sel) * P[:, 0] + prev)
        else:
            cols.append(P[:, 0])
        for t in range(1, n_steps):
            # replace the linked parameters by the previous step's variables
            prev = ca.MX.zeros(n_p, 1)
            prev[p_idx.tolist()] = X[x_idx.tolist(), t - 1]
            cols.append((1 - sel) * P[:, t] + prev)
        Pm = ca.horzcat(*cols)
        threads = min(n_steps, evaluation_threads() if threads is None else int(threads))
        self.threads = threads

        def mapped(fun):
            return fun.map(n_steps) if threads == 1 else fun.map(n_steps, "thread", threads)

        # The objective (activations only) and the constraints as separate mapped
        # functions: evaluating the objective or its gradient does not run the equations
        # of motion.
        # the step functions, compiled to machine code where a compiler is available
        # (optimize.compiled; the same results either way)
        # Their graphs follow from the step's graph, the links and the code that derives
        # them, so that is the library's key: a cached library is loaded without deriving
        # (or serialising) the Hessian and the Jacobian at all.
        key = derived_key(step.function.serialize(), repr((p_idx.tolist(), x_idx.tolist())),
                          *(Path(__file__).with_name(m).read_bytes()
                            for m in ("step_nlp.py", "cycle_nlp.py")))
        fns = compiled_lazy(
            lambda: {"objective": step.objective_function(),
                     "constraints": step.constraint_function(),
                     "hessian": step.hessian_function(),
                     "jacobian": step.linked_jacobian_function(p_idx, x_idx)},
            {"objective": "objective", "constraints": "constraints",
             "hessian": "hess_step", "jacobian": "jac_linked"},
            reverse=("objective", "constraints"), key=key)
        f, gf = mapped(fns["objective"])(X, Pm)
        g = mapped(fns["constraints"])(X, Pm)
        opts = dict(step.options)
        opts.update(options or {})
        xs, ps = ca.vec(X), ca.vec(P)
        # The Hessian of the chain's Lagrangian is block-diagonal: the previous-state
        # parameters enter only the linear Newmark constraints. Give Ipopt the per-step
        # symbolic Hessians, mapped, instead of differentiating the mapped graph twice.
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", step.function.size1_out(1), n_steps)
        blocks = mapped(fns["hessian"])(X, Pm, ca.repmat(lam_f, 1, n_steps), lam_g)
        hess = ca.diagcat(*ca.horzsplit(blocks, nx))
        opts["hess_lag"] = ca.Function("nlp_hess_l", [xs, ps, lam_f, ca.vec(lam_g)], [hess])
        # Likewise the constraint Jacobian is block-bidiagonal: ∂g_t/∂x_t, and ∂g_t/∂x_{t−1}
        # through the linked parameters.
        # Both blocks come from one per-step symbolic Jacobian, sparse: a dense selection
        # matrix, even of zeros, would make every ∂g_t/∂x_{t−1} block structurally dense
        # (4.9× the Jacobian's nonzeros, all factorised by MUMPS).
        jac = mapped(fns["jacobian"])
        g_j, jx_all, jprev_all = jac(X, Pm)
        jx_blocks, jprev_blocks = ca.horzsplit(jx_all, nx), ca.horzsplit(jprev_all, nx)
        ng = step.function.size1_out(1)
        rows = []
        for t in range(n_steps):
            row = [ca.MX(ng, nx) for _ in range(n_steps)]
            row[t] = jx_blocks[t]
            if t > 0:
                row[t - 1] = jprev_blocks[t]
            elif periodic:
                row[n_steps - 1] = jprev_blocks[0]
            rows.append(row)
        opts["jac_g"] = ca.Function("nlp_jac_g", [xs, ps], [ca.vec(g_j), ca.blockcat(rows)])
        opts["grad_f"] = ca.Function("nlp_grad_f", [xs, ps], [ca.sum2(f), ca.vec(gf)])
        # vec(X) and vec(g) run step by step, as the (n_steps, ·) arrays do row by row
        self.solver = ca.nlpsol("trunkdyn_cycle", "ipopt",
                                {"x": xs, "p": ps, "f": ca.sum2(f), "g": ca.vec(g)}, opts)

    def solve(self, x0, params, lbx, ubx, lbg, ubg, *, lam_g0=None,
              lam_x0=None) -> SolveResult:
        """Solve from ``x0`` (shape (n_steps, nx)) with parameters ``params`` (shape
        (n_steps, n_p); the linked entries of steps t ≥ 1 are ignored) and bounds of
        shape (n_steps, ·); returns x, lam_g and lam_x of shape (n_steps, ·)."""
        lbx, ubx, lbg, ubg = (np.asarray(a, float).ravel() for a in (lbx, ubx, lbg, ubg))
        x0 = np.clip(np.asarray(x0, float).ravel(), lbx, ubx)
        kw = dict(x0=x0, p=np.asarray(params, float).ravel(), lbx=lbx, ubx=ubx, lbg=lbg,
                  ubg=ubg)
        if lam_g0 is not None:
            kw["lam_g0"] = np.asarray(lam_g0, float).ravel()
        if lam_x0 is not None:
            kw["lam_x0"] = np.asarray(lam_x0, float).ravel()
        sol = self.solver(**kw)
        self.stats = self.solver.stats()
        return solve_result(sol, self.stats, lbx, ubx, lbg, ubg, rows=self.n_steps)
