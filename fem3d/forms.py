"""Closed-form P1 element matrices of steady heat conduction, assembled with vectorised numpy.

The weak form of steady conduction with convection and sources (reference eq. 4.10 with
C dT/dt = 0; Zienkiewicz, Taylor & Nithiarasu, *The Finite Element Method*, vol. 1, ch. 7):

    int_V k grad T . grad v  +  int_S h T v  =  int_V q_V v  +  int_S q_S v  +  int_S h T_air v

Each integral is one function below, built from the exact P1 element matrices:

- conduction   K_e = k V grad(lambda_i) . grad(lambda_j)            (linear tetrahedron)
- surface mass M_e = h A / 12 [[2, 1, 1], [1, 2, 1], [1, 1, 2]]     (linear triangle)
- surface load f_e = q A / 3 per node;  volume load f_e = q V / 4 per node.

Arrays follow the neutral mesh: points (N, 3) in metres, tetrahedra (M, 4), triangles (K, 3).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ballscrew.errors import InputError

# Mass matrix of a linear triangle divided by its area (exact integral of lambda_i lambda_j).
_TRI_MASS = np.array([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]]) / 12.0


def tet_gradients(points_m: np.ndarray, tets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric gradients and volumes of linear tetrahedra.

    Parameters
    ----------
    points_m : ndarray, shape (N, 3)
        node coordinates [m].
    tets : ndarray, shape (M, 4)
        node indices per tetrahedron.

    Returns
    -------
    grads : ndarray, shape (M, 4, 3)
        gradient of each barycentric coordinate [1/m].
    volumes : ndarray, shape (M,)
        tetrahedron volumes [m3] (positive whatever the node order).
    """
    p = points_m[tets]
    edges = p[:, 1:, :] - p[:, :1, :]  # rows p_i - p_0, i = 1..3
    det = np.linalg.det(edges)
    if np.any(np.abs(det) <= 0.0):
        raise InputError(f"tets: {int(np.sum(det == 0))} degenerate tetrahedra (zero volume); allowed: none")
    grads = np.empty((tets.shape[0], 4, 3))
    # x - p0 = E^T lambda  =>  grad lambda_i = column i of E^-1.
    grads[:, 1:, :] = np.linalg.inv(edges).transpose(0, 2, 1)
    grads[:, 0, :] = -grads[:, 1:, :].sum(axis=1)
    return grads, np.abs(det) / 6.0


def _scatter(elements: np.ndarray, local: np.ndarray, n: int) -> sp.csr_matrix:
    """Sum element matrices ``local`` (E, k, k) into an (n, n) CSR matrix."""
    k = elements.shape[1]
    rows = np.repeat(elements, k, axis=1).ravel()
    cols = np.tile(elements, (1, k)).ravel()
    return sp.csr_matrix((local.ravel(), (rows, cols)), shape=(n, n))


def conduction_matrix(points_m: np.ndarray, tets: np.ndarray, k_W_per_mK: np.ndarray) -> sp.csr_matrix:
    """Conduction stiffness int_V k grad(u) . grad(v) dV.

    Parameters
    ----------
    points_m : ndarray, shape (N, 3)
    tets : ndarray, shape (M, 4)
    k_W_per_mK : ndarray, shape (M,)
        conductivity of each tetrahedron [W/(m K)].

    Returns
    -------
    scipy.sparse.csr_matrix, shape (N, N)  [W/K]
    """
    grads, vol = tet_gradients(points_m, tets)
    local = np.einsum("eid,ejd->eij", grads, grads) * (k_W_per_mK * vol)[:, None, None]
    del grads
    return _scatter(tets, local, points_m.shape[0])


def triangle_areas(points_m: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Areas [m2] of triangles ``tris`` (K, 3)."""
    p = points_m[tris]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def surface_mass_matrix(points_m: np.ndarray, tris: np.ndarray, h_W_per_m2K: np.ndarray | float) -> sp.csr_matrix:
    """Robin (convection) matrix int_S h u v dS with h constant on each triangle.

    Parameters
    ----------
    points_m : ndarray, shape (N, 3)
    tris : ndarray, shape (K, 3)
    h_W_per_m2K : float or ndarray, shape (K,)
        film coefficient per triangle [W/(m2 K)].

    Returns
    -------
    scipy.sparse.csr_matrix, shape (N, N)  [W/K]
    """
    w = triangle_areas(points_m, tris) * np.broadcast_to(h_W_per_m2K, (tris.shape[0],))
    return _scatter(tris, w[:, None, None] * _TRI_MASS, points_m.shape[0])


def surface_load(points_m: np.ndarray, tris: np.ndarray, q_W_per_m2: np.ndarray | float) -> np.ndarray:
    """Load of a flux int_S q v dS, q constant on each triangle; shape (N,) [W]."""
    w = triangle_areas(points_m, tris) * np.broadcast_to(q_W_per_m2, (tris.shape[0],)) / 3.0
    return np.bincount(tris.ravel(), weights=np.repeat(w, 3), minlength=points_m.shape[0])


def volume_load(points_m: np.ndarray, tets: np.ndarray, q_W_per_m3: np.ndarray | float) -> np.ndarray:
    """Load of a generation int_V q v dV, q constant on each tetrahedron; shape (N,) [W]."""
    p = points_m[tets]
    vol = np.abs(np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])) / 6.0
    w = vol * np.broadcast_to(q_W_per_m3, (tets.shape[0],)) / 4.0
    return np.bincount(tets.ravel(), weights=np.repeat(w, 4), minlength=points_m.shape[0])


def surface_integral(
    points_m: np.ndarray, tris: np.ndarray, values: np.ndarray, weight: np.ndarray | float = 1.0
) -> float:
    """int_S w u dS of a P1 nodal field ``values`` (N,), w constant per triangle; exact for P1."""
    w = triangle_areas(points_m, tris) * np.broadcast_to(weight, (tris.shape[0],))
    return float(np.sum(w * values[tris].mean(axis=1)))
