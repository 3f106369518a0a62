"""Everything scikit-fem assembles on one mesh, assembled once and kept for the mesh's lifetime.

The system of a thermal problem is a linear combination of matrices that depend on the mesh alone
(fem3d.thermal):

    A = K(k) + sum_i hc_i C_i + sum_r h_r M_r + R(h_rad)

with K the conduction matrix of the part conductivities, C_i the contact matrix of interface i at
unit conductance, M_r the Robin matrix of face role r at unit film coefficient and R the facet-wise
scaled Robin matrix of a film coefficient that varies per triangle (radiation).  :class:`MeshFE`
holds the scikit-fem mesh of a :class:`~fem3d.tetmesh.TetMesh` and these pieces; :func:`mesh_fe`
returns the one of a mesh object, so that problems that only change factors (the gap diagnosis
varies ``nut_screw_conductance_factor`` and ``convection_factor``) recombine stored matrices and
never reassemble.  The entry lives as long as the mesh object (a weak reference).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import skfem

from . import forms
from .skmesh import facet_indices, to_skfem
from .tetmesh import TetMesh, derived

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FaceFE:
    """Assembled pieces of one facet group (a boundary role), in the role's triangle order.

    Attributes
    ----------
    mass : csr_matrix, shape (N, N)
        Robin matrix int_S u v dS of a unit film coefficient [m2].
    integrals : csr_matrix, shape (K, N)
        G[e, i] = int_e phi_i dS [m2] (:func:`fem3d.forms.facet_integrals`).
    areas_m2 : ndarray, shape (K,)
        triangle areas, ``G @ 1``.
    local : ndarray, shape (n_local, n_local, K)
        element matrices of ``mass``: ``local[j, i, e]`` couples local node j and i of triangle e.
    rows, cols : ndarray, shape (n_local * n_local * K,)
        global row and column of each entry of ``local`` (flattened in C order).
    """

    mass: sp.csr_matrix
    integrals: sp.csr_matrix
    areas_m2: np.ndarray
    local: np.ndarray
    rows: np.ndarray
    cols: np.ndarray

    def robin(self, h_W_per_m2K: np.ndarray) -> sp.csr_matrix:
        """int_S h u v dS with h constant per triangle (K,) [W/K] (:func:`scaled_robin`)."""
        return scaled_robin([self], [h_W_per_m2K])

    def integral(self, values: np.ndarray, weight: np.ndarray | float = 1.0) -> float:
        """int_S w u dS of a P1 nodal field ``values`` (N,), w constant per triangle: sum_e w_e (G u)_e,
        exact for P1 (the heat int_S h theta dS of a film coefficient w = h)."""
        return float(np.sum(np.broadcast_to(weight, self.areas_m2.shape) * (self.integrals @ values)))


def scaled_robin(faces: list[FaceFE], h_W_per_m2K: list[np.ndarray]) -> sp.csr_matrix:
    """sum_r int_Sr h u v dS with h constant per triangle of each face [W/K]: the Robin term of
    eq. 4.10 for an h that varies over a face (radiation h_r linearised per triangle, docs/physics.md, heat loss),
    the element matrices of a unit h scaled triangle by triangle, in one sparse conversion."""
    data = [(f.local * np.asarray(h, dtype=float)[None, None, :]).ravel() for f, h in zip(faces, h_W_per_m2K)]
    rows = np.concatenate([f.rows for f in faces])
    cols = np.concatenate([f.cols for f in faces])
    return sp.csr_matrix((np.concatenate(data), (rows, cols)), shape=faces[0].mass.shape)


def _face_fe(local, rows, cols, G, n_nodes: int) -> FaceFE:
    """:class:`FaceFE` of a facet group from its element matrices, their global entries and G."""
    rows, cols = rows.ravel(), cols.ravel()
    mass = sp.csr_matrix((local.ravel(), (rows, cols)), shape=(n_nodes, n_nodes))
    local = np.ascontiguousarray(local)
    return FaceFE(mass, G, np.asarray(G.sum(axis=1)).ravel(), local, rows, cols)


class MeshFE:
    """The scikit-fem mesh of a :class:`TetMesh` and the matrices and vectors assembled on it.

    Holds no reference to the TetMesh (the cache entry dies with it); every result is cached.
    """

    def __init__(self, mesh: TetMesh):
        t0 = time.perf_counter()
        self.skmesh, self.table = to_skfem(mesh)
        self.dofs = skfem.Dofs(self.skmesh, forms.ELEMENT)
        self.n_nodes = mesh.n_nodes
        self.n_tets = mesh.n_tets
        self.part_names = mesh.part_names
        self.tet_part = mesh.tet_part
        self.role_triangles = dict(mesh.facets)
        self._memo: dict = {}
        self._faces: dict[str, FaceFE] = {}
        log.debug("scikit-fem mesh and facet table: %.3f s", time.perf_counter() - t0)

    def memo(self, key, build: Callable):
        """``build()`` once per ``key``."""
        if key not in self._memo:
            self._memo[key] = build()
        return self._memo[key]

    # ---------------------------------------------------------------- facets
    def faces(self, roles: Iterable[str]) -> dict[str, FaceFE]:
        """:class:`FaceFE` of each role; the missing ones assembled together in one facet basis."""
        roles = list(dict.fromkeys(roles))
        todo = [r for r in roles if r not in self._faces]
        if todo:
            ids = [facet_indices(self.table, self.role_triangles[r], r) for r in todo]
            basis = forms.facet_basis(self.skmesh, self.dofs, np.concatenate(ids))
            coo = forms.unit_mass.elemental(basis)
            n_local, n_all = basis.Nbfun, basis.nelems
            local = coo.data.reshape(n_local, n_local, n_all)
            rows, cols = (coo.indices[i].reshape(n_local, n_local, n_all) for i in (0, 1))
            G = forms.facet_integrals(basis)
            stops = np.cumsum([len(i) for i in ids])
            for role, (a, b) in zip(todo, zip(np.r_[0, stops[:-1]], stops)):
                self._faces[role] = _face_fe(local[:, :, a:b], rows[:, :, a:b], cols[:, :, a:b], G[a:b], self.n_nodes)
        return {r: self._faces[r] for r in roles}

    # ---------------------------------------------------------------- tetrahedra
    def per_tet(self, per_part: tuple[float, ...]) -> np.ndarray:
        """A value per tetrahedron from one per part (in ``part_names`` order), shape (M,)."""
        return np.asarray(per_part, dtype=float)[self.tet_part]

    def conduction(self, k_per_part: tuple[float, ...]) -> sp.csr_matrix:
        """K = int_V k grad u . grad v dV, k per part [W/K] (eq. 4.10)."""
        return self.memo(
            ("conduction", k_per_part),
            lambda: forms.assemble_cells(
                self.skmesh,
                self.dofs,
                forms.conduction,
                forms.TET_RULE,
                np.arange(self.n_tets),
                {"k": self.per_tet(k_per_part)},
            ),
        )

    def capacity(self, rho_c_per_part: tuple[float, ...]) -> sp.csr_matrix:
        """C = int_V rho c u v dV, rho c per part [J/K] (the capacity term of eq. 4.10)."""
        return self.memo(
            ("capacity", rho_c_per_part),
            lambda: forms.assemble_cells(
                self.skmesh,
                self.dofs,
                forms.mass,
                forms.MASS_RULE,
                np.arange(self.n_tets),
                {"c": self.per_tet(rho_c_per_part)},
            ),
        )

    def part_load(self, part_index: int) -> np.ndarray:
        """int_V v dV over the tetrahedra of one part, shape (N,) [m3]; sums to the part's volume."""
        return self.memo(
            ("part_load", part_index),
            lambda: forms.assemble_cells(
                self.skmesh, self.dofs, forms.unit_load, forms.TET_RULE, np.flatnonzero(self.tet_part == part_index)
            ),
        )


def mesh_fe(mesh: TetMesh) -> MeshFE:
    """The :class:`MeshFE` of ``mesh`` (built on first use, dropped with the mesh object)."""
    store = derived(mesh)
    if "mesh_fe" not in store:
        store["mesh_fe"] = MeshFE(mesh)
    return store["mesh_fe"]
