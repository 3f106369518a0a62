"""Preconditioned conjugate gradients with a smoothed-aggregation AMG hierarchy (pyamg).

DESIGN 3.3 measured pyamg's smoothed aggregation CG as the fastest solver for these P1 systems.
The hierarchy is built once; later solves with a slightly changed matrix (new film coefficients
in the fixed-point loop) keep it as a preconditioner, which only costs iterations.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pyamg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LinearSolveStats:
    """Outcome of one linear solve: ``residual`` is ||b - A x|| / ||b|| (0 for b = 0)."""

    converged: bool
    iterations: int
    residual: float


class AMGCG:
    """CG preconditioned by one V-cycle of a smoothed-aggregation hierarchy of ``A``.

    Parameters
    ----------
    A : scipy.sparse matrix, shape (N, N), symmetric positive definite
    """

    def __init__(self, A: sp.spmatrix):
        self.hierarchy = pyamg.smoothed_aggregation_solver(sp.csr_matrix(A), max_coarse=500)
        self.preconditioner = self.hierarchy.aspreconditioner(cycle="V")

    def solve(
        self, A: sp.spmatrix, b: np.ndarray, x0: np.ndarray | None = None, rtol: float = 1e-11, maxiter: int = 2000
    ) -> tuple[np.ndarray, LinearSolveStats]:
        """Solve A x = b; returns x (N,) and the solve's statistics."""
        bnorm = float(np.linalg.norm(b))
        if bnorm == 0.0:
            return np.zeros_like(b), LinearSolveStats(True, 0, 0.0)
        count = [0]

        def tick(_x):
            count[0] += 1

        x, info = spla.cg(A, b, x0=x0, rtol=rtol, maxiter=maxiter, M=self.preconditioner, callback=tick)
        residual = float(np.linalg.norm(b - A @ x)) / bnorm
        # CG's recursive residual can drift from the true one; judge by the true residual.
        converged = info == 0 or residual <= rtol * 10.0
        if not converged:
            log.warning("AMG-CG stopped after %d iterations, relative residual %.3e", count[0], residual)
        return x, LinearSolveStats(bool(converged), count[0], residual)
