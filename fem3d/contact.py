"""Thermal contact conductance between two faces whose meshes match node for node.

A conductance h_c [W/(m2 K)] acts per unit area of the outer face of the pair (DESIGN 3.3): the
flux leaving the outer face is q = h_c (T_outer - T_inner), and the same heat enters the inner face.
With the inner face's nodes the image of the outer face's nodes (``Interface``), both sides of the
weak form use the outer face's P1 mass matrix M (Incropera, *Fundamentals of Heat and Mass
Transfer*, sec. 3.1.4, contact resistance R''_tc = 1 / h_c):

    [ M  -M ] [T_o]
    [-M   M ] [T_i]

Its columns sum to zero, so the heat that leaves one face enters the other exactly: the coupling
conserves energy to the precision of the linear solve.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ballscrew.errors import InputError

from .forms import _TRI_MASS, triangle_areas
from .tetmesh import Interface, TetMesh


def inner_facets(mesh: TetMesh, interface: Interface) -> np.ndarray:
    """Outer-face triangles mapped onto the inner face's nodes; shape (K, 3).

    Raises
    ------
    ValueError
        if an outer-face node has no partner in the interface's node correspondence.
    """
    outer = mesh.facets[interface.outer_role]
    lookup = np.full(mesh.n_nodes, -1, dtype=np.int64)
    lookup[np.asarray(interface.outer_nodes)] = np.asarray(interface.inner_nodes)
    mapped = lookup[outer]
    if np.any(mapped < 0):
        raise InputError(
            f"interface {interface.outer_role!r} -> {interface.inner_role!r}: "
            f"{int(np.sum(mapped < 0))} facet nodes have no partner; allowed: a complete node correspondence"
        )
    return mapped


def contact_matrix(mesh: TetMesh, interface: Interface, h_c_W_per_m2K: float) -> sp.csr_matrix:
    """Conductance matrix of one interface; shape (N, N) [W/K], symmetric, columns sum to zero."""
    outer = mesh.facets[interface.outer_role]
    inner = inner_facets(mesh, interface)
    m = (triangle_areas(mesh.points_m, outer) * h_c_W_per_m2K)[:, None, None] * _TRI_MASS
    rows = np.concatenate([np.repeat(a, 3, axis=1).ravel() for a in (outer, inner, outer, inner)])
    cols = np.concatenate([np.tile(b, (1, 3)).ravel() for b in (outer, inner, inner, outer)])
    vals = np.concatenate([m.ravel(), m.ravel(), -m.ravel(), -m.ravel()])
    n = mesh.n_nodes
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def contact_heat_W(mesh: TetMesh, interface: Interface, h_c_W_per_m2K: float, T_C: np.ndarray) -> float:
    """Heat [W] through the interface from the outer to the inner face: int h_c (T_o - T_i) dA_outer."""
    outer = mesh.facets[interface.outer_role]
    inner = inner_facets(mesh, interface)
    dT = (T_C[outer] - T_C[inner]).mean(axis=1)
    return float(np.sum(triangle_areas(mesh.points_m, outer) * h_c_W_per_m2K * dT))
