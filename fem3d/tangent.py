"""Unit responses of the linearisation about a solved state (the tangent of the h(T) problem).

With film coefficients that depend on the surface temperature the steady problem is nonlinear:
r(theta) = (K + C + H(theta)) theta - b.  Freezing h at a state (the secant operator) reproduces
that state exactly but not the change a perturbation of the sources causes: a warmer surface
also convects and radiates more.  Here the responses use the tangent dr/dtheta at the state
(Newton's linearisation), so T(P) = T_state + sum_s (P_s - P_s0) u_s is right to first order:

- radiation: per triangle the derivative of eps sigma (T^4 - T_a^4), 4 eps sigma T^3;
- convection with a correlation h(theta_mean) of the face's area-mean rise: the term
  h M_f theta adds h'(theta_mean) (M_f theta) w_f^T, with w_f = M_f 1 / A_f the area-mean weights.
  That is a rank-one matrix per face; the few faces enter by the Woodbury identity (Golub & Van
  Loan, *Matrix Computations*, sec. 2.1.4) instead of as dense blocks:
  (A + U V^T)^-1 B = X - Y (I + V^T Y)^-1 V^T X with X = A^-1 B, Y = A^-1 U.
"""

from __future__ import annotations

import numpy as np

from ballscrew.physics import convection as conv

from .assembly import scaled_robin
from .linsolve import make_solver

DT_FD_K = 0.05  # step of the central difference of a correlation's h(T)


def _face_terms(op, T_C: np.ndarray):
    """Per face: (its assembled pieces, h per triangle of the sparse part, dh/dT_mean or 0)."""
    prob = op.prob
    out = []
    for face, fe in zip(prob.faces, op.faces):
        T_tri = (fe.integrals @ T_C) / fe.areas_m2  # mean of the P1 field on each triangle
        h_rad = conv.h_radiation_tangent_W_per_m2K(face.emissivity, T_tri) if face.emissivity > 0 else 0.0
        if face.h_W_per_m2K is not None:
            h, dh = face.h_W_per_m2K, 0.0
        else:
            T_mean = float(np.sum(fe.areas_m2 * T_tri) / fe.areas_m2.sum()) - prob.ambient_offset_K

            def h_at(T, face=face):
                return float(conv.h_for_role(prob.spec, face.group, face.diameter_m, T))

            h = h_at(T_mean)
            dh = (h_at(T_mean + DT_FD_K) - h_at(T_mean - DT_FD_K)) / (2.0 * DT_FD_K)
        f = prob.convection_factor
        out.append((fe, f * h + h_rad * np.ones(fe.areas_m2.shape[0]), f * dh))
    return out


def tangent_responses(op, T_C: np.ndarray, rtol: float):
    """Responses per watt of every source of ``op`` for the tangent at the field ``T_C``.

    Returns (responses {name: (N,)}, stats {name: LinearSolveStats}, converged)."""
    theta = T_C - op.prob.air_C
    terms = _face_terms(op, T_C)
    A = (op.K + scaled_robin([fe for fe, _, _ in terms], [h for _, h, _ in terms])).tocsr()
    U, V = [], []
    for fe, _, dh in terms:
        if dh != 0.0:
            U.append(dh / fe.areas_m2.sum() * (fe.mass @ theta))
            V.append(np.asarray(fe.mass.sum(axis=1)).ravel())
    solver = make_solver(A)
    names = op.source_names
    sol, stats = [], []
    for b in [op.unit_loads[n] for n in names] + U:
        x, st = solver.solve(A, b, rtol=rtol)
        sol.append(x)
        stats.append(st)
    X = np.column_stack(sol[: len(names)])
    if U:
        Y, Vm = np.column_stack(sol[len(names) :]), np.column_stack(V)
        X = X - Y @ np.linalg.solve(np.eye(Y.shape[1]) + Vm.T @ Y, Vm.T @ X)
    ok = all(s.converged for s in stats)
    return {n: X[:, k] for k, n in enumerate(names)}, dict(zip(names, stats)), ok
