"""The heat capacity matrix C = int_V rho c u v dV of the P1 tetra mesh, by scikit-fem.

The [C] of the reference's transient FE equation (eq. 4.10, [C]{T'} + [K_T]{T} = {R_T}; the
rho c T T' term of the functional, eq. 4.8), with density and specific heat constant per
tetrahedron (its part's material).  Assembled by scikit-fem with the P1 mass form of
:mod:`fem3d.forms` and a quadrature exact for the product of two linear functions: the consistent
mass matrix, V/20 (1 + delta_ij) per tetrahedron (Zienkiewicz, Taylor & Zhu, *The Finite Element
Method: Its Basis and Fundamentals*, the chapter on time-dependent problems).  Nodes are the
mesh's own, so C adds to the thermal operator of :mod:`fem3d.thermal` term by term; a
node-matching contact interface keeps its two node sets.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ballscrew.errors import InputError

from .tetmesh import TetMesh


def rho_c_per_tet(spec, mesh: TetMesh) -> np.ndarray:
    """rho c [J/(m3 K)] of every tetrahedron, from the material of its part, shape (M,)."""
    per_part = np.array(
        [spec.material_of(p).density_kg_per_m3 * spec.material_of(p).specific_heat_J_per_kgK for p in mesh.part_names]
    )
    return per_part[np.asarray(mesh.tet_part)]


def capacity_matrix(mesh: TetMesh, rho_c_J_per_m3K: np.ndarray) -> sp.csr_matrix:
    """C [J/K], shape (N, N), symmetric positive definite; C @ 1 is each node's share of
    int rho c dV.  The P1 mass form of :mod:`fem3d.forms` (the one the steady operator's
    capacity uses) with a per-tetrahedron coefficient.

    Parameters
    ----------
    mesh : TetMesh
    rho_c_J_per_m3K : ndarray (M,), volumetric heat capacity of each tetrahedron
    """
    from . import forms
    from .assembly import mesh_fe

    rc = np.asarray(rho_c_J_per_m3K, dtype=float)
    if rc.shape != (mesh.n_tets,) or not np.all(np.isfinite(rc)) or np.any(rc <= 0):
        raise InputError(f"rho_c_J_per_m3K: shape {rc.shape}; allowed: ({mesh.n_tets},), finite and > 0")
    fe = mesh_fe(mesh)
    return forms.assemble_cells(fe.skmesh, fe.dofs, forms.mass, forms.MASS_RULE, np.arange(mesh.n_tets), {"c": rc})
