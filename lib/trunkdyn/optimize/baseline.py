"""The dissertation's own formulation as a baseline: penalty function and SQP.

Appendix B minimises P = p + 10⁶ · Σ residual² (the metabolic power plus a penalty on the
18 equations of motion) with ``fmincon``. Here the identical per-step problem (same
variables, bounds and linear constraints as :mod:`.formulation`) is solved that way with
``scipy.optimize.minimize(method="SLSQP")`` and the exact Jacobian of the linear
constraints. Two choices make the baseline stronger than Appendix B's literal setting,
so that the comparison is not won by a handicap:

- the gradient of P is exact (from the translated model; ``gradient="exact"``) rather
  than by finite differences (Appendix B sets ``gradobj`` off; ``"finite-difference"``);
- SLSQP minimises P·:data:`OBJECTIVE_SCALE` (same minimiser). On P itself, whose
  gradient is of order 10¹⁰ at the start, SLSQP's line search stops after one to six
  iterations ("Inequality constraints incompatible" / "Positive directional
  derivative") with residuals of 5–30 N (measured on subject 1).

The equations of motion then hold only approximately; the residual and the metabolic
power are reported so that speed is compared at equal or better accuracy and cost.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

__all__ = ["PENALTY", "PenaltyResult", "solve_step_penalty"]

#: Appendix B: P = p + 10^6 · q, q = Σ (Aeq·α − Beq)².
PENALTY = 1e6
#: Factor on P in the SLSQP objective (trunkdyn choice: of 10⁻⁴ … 10⁻¹⁰ tried on subject
#: 1, 10⁻⁸ gives the smallest residual, about 10⁻⁵ N; see the module docstring).
OBJECTIVE_SCALE = 1e-8


@dataclass
class PenaltyResult:
    x: np.ndarray
    success: bool
    message: str
    iterations: int
    evaluations: int
    max_eom_residual: float
    seconds: float
    power_W: float                      # eq. 5.18 at the solution


def solve_step_penalty(problem, p, x0, *, lbx=None, ubx=None, lbg=None, ubg=None,
                       maxiter: int = 1000, ftol: float = 1e-14, gradient: str = "exact",
                       scale: float = OBJECTIVE_SCALE) -> PenaltyResult:
    """Solve one step of ``problem`` (a :class:`~.schemes.StepProblem`) by SLSQP on the
    penalty function of Appendix B; the non-EOM constraints (Newmark links, chain) stay
    constraints, the EOM move into the objective.

    Parameters
    ----------
    problem : StepProblem
    p : array
        The step's parameter vector (kinematics and previous state).
    x0 : array
        Starting point (clipped to the bounds).
    lbx, ubx, lbg, ubg : arrays, optional
        Bounds (default the problem's).
    maxiter, ftol : SLSQP's iteration limit and tolerance on the scaled objective.
    gradient : {"exact", "finite-difference"}
        Gradient of P given to SLSQP.
    scale : float
        Factor on P in SLSQP's objective (:data:`OBJECTIVE_SCALE`).
    """
    from scipy.optimize import minimize

    nlp, pos = problem.nlp, problem.pos
    lbx = nlp.lbx if lbx is None else lbx
    ubx = nlp.ubx if ubx is None else ubx
    lbg = nlp.lbg if lbg is None else lbg
    ubg = nlp.ubg if ubg is None else ubg
    eom = pos["eom"]
    other = np.setdiff1d(np.arange(len(lbg)), eom)
    eq = other[np.isfinite(lbg[other]) & (lbg[other] == ubg[other])]
    count = {"n": 0}

    def parts(x):
        count["n"] += 1
        f, g = nlp.function(x, p)
        return float(f), np.asarray(g).ravel()

    if gradient not in ("exact", "finite-difference"):
        raise ValueError(f"gradient must be 'exact' or 'finite-difference', not {gradient!r}")
    jac_x = nlp.jacobian_function()
    f_and_grad = nlp.objective_function()          # (f, ∂f/∂x)

    def objective(x):
        f, g = parts(x)
        value = scale * (f + PENALTY * float(np.sum(g[eom] ** 2)))
        if gradient != "exact":
            return value
        J = np.asarray(jac_x(x, p).full())[eom]
        dP = np.asarray(f_and_grad(x, p)[1]).ravel() + 2 * PENALTY * J.T @ g[eom]
        return value, scale * dP

    def eq_jac(x):                    # the non-EOM constraints are linear: exact Jacobian
        return np.asarray(jac_x(x, p).full())[eq]

    cons = [{"type": "eq", "fun": lambda x: parts(x)[1][eq] - lbg[eq], "jac": eq_jac}] \
        if eq.size else []
    start = time.perf_counter()
    res = minimize(objective, np.clip(x0, lbx, ubx), method="SLSQP",
                   jac=gradient == "exact",
                   bounds=list(zip(lbx, ubx)), constraints=cons,
                   options={"maxiter": maxiter, "ftol": ftol})
    seconds = time.perf_counter() - start
    f, g = parts(res.x)
    return PenaltyResult(x=res.x, success=bool(res.success), message=str(res.message),
                         iterations=int(res.nit), evaluations=count["n"],
                         max_eom_residual=float(np.max(np.abs(g[eom]))), seconds=seconds,
                         power_W=f)
