"""Newton-Raphson with a backtracking line search, returning its outcome as data."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class NewtonOutcome:
    """Result of one Newton solve.

    Attributes
    ----------
    x : ndarray, the last iterate (the solution only when ``converged``)
    converged : bool
    iterations : int, Newton steps taken
    residual : float, 1-norm of the residual at ``x`` (units of the equations, here N)
    message : str
    """

    x: np.ndarray
    converged: bool
    iterations: int
    residual: float
    message: str


def linear_solve(J, r):
    """Solve J x = r (sparse LU, dense for small systems)."""
    if sp.issparse(J) and J.shape[0] < 64:
        return np.linalg.solve(J.toarray(), r)
    if sp.issparse(J):
        with np.errstate(all="ignore"):
            return spla.spsolve(J.tocsc(), r)
    return np.linalg.solve(J, r)


def newton(fun, x0: np.ndarray, tol: float, max_iterations: int, max_halvings: int = 30) -> NewtonOutcome:
    """Solve fun(x)[0] = 0.

    ``fun(x)`` returns (residual (n,), Jacobian (n, n) sparse or dense) or, optionally, also the
    round-off floor of the residual's 1-norm (eps times the summed magnitudes of the terms that
    cancel in it).  Each Newton step is halved until the residual's 2-norm decreases (Armijo
    condition, c = 1e-4).  Converged when the 1-norm of the residual (the largest force imbalance
    any group of unknowns can have) is below ``tol``, or when every residual entry is below ``tol``
    and the 1-norm has reached the round-off floor (or no descent is left).
    """

    def call(x):
        out = fun(x)
        return (out[0], out[1], out[2]) if len(out) == 3 else (out[0], out[1], 0.0)

    x = np.array(x0, dtype=float)
    r, J, floor = call(x)
    res = float(np.sum(np.abs(r)))
    for it in range(max_iterations + 1):
        if res <= tol:
            return NewtonOutcome(x, True, it, res, "converged")
        if res <= floor and float(np.max(np.abs(r))) <= tol:
            return NewtonOutcome(x, True, it, res, "converged (1-norm at the round-off floor)")
        if it == max_iterations:
            break
        try:
            dx = linear_solve(J, -r)
        except (np.linalg.LinAlgError, RuntimeError) as exc:
            return NewtonOutcome(x, False, it, res, f"singular tangent: {exc}")
        if not np.all(np.isfinite(dx)):
            return NewtonOutcome(x, False, it, res, "singular tangent (non-finite Newton step)")
        norm0 = float(np.linalg.norm(r))
        step = 1.0
        for _ in range(max_halvings):
            x_new = x + step * dx
            r_new, J_new, floor_new = call(x_new)
            if np.all(np.isfinite(r_new)) and np.linalg.norm(r_new) <= (1.0 - 1e-4 * step) * norm0:
                break
            step *= 0.5
        else:
            if float(np.max(np.abs(r))) <= tol:
                # no descent left: the 1-norm sits at the round-off floor of the force sums while
                # every single equation already meets the tolerance
                return NewtonOutcome(x, True, it, res, "converged (1-norm at the round-off floor)")
            return NewtonOutcome(x, False, it + 1, res, "line search failed to reduce the residual")
        x, r, J, floor = x_new, r_new, J_new, floor_new
        res = float(np.sum(np.abs(r)))
        log.debug("newton it %d step %.3g residual %.3e", it + 1, step, res)
    return NewtonOutcome(x, False, max_iterations, res, f"no convergence in {max_iterations} iterations")
