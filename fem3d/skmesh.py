"""The neutral :class:`~fem3d.tetmesh.TetMesh` as a scikit-fem ``MeshTet``, with a fast facet table.

scikit-fem keeps points as (3, N) and tetrahedra as (4, M); the rest of the project keeps the
neutral (N, 3) / (M, 4) arrays, so the conversion happens here and nowhere else.

scikit-fem builds its facet table (``Mesh.build_entities``) with ``np.unique(axis=1)`` over the
(3, 4M) sorted node triples, which sorts a structured view and dominates the set-up on large
meshes.  :func:`facet_table` builds the same table from one int64 key per triple,
key = (a N + b) N + c with a < b < c its sorted nodes, and one 1-D argsort: the key order is the
lexicographic order of the triples, so the facet numbering, ``t2f`` and ``f2t`` equal
scikit-fem's own (``tests/test_skmesh.py`` compares them).  The keys also map any node triple (a boundary
triangle of a role) to its facet index with one ``np.searchsorted``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import skfem

from ballscrew.errors import InputError

from .tetmesh import TetMesh

#: the int64 key (a N + b) N + c holds node triples of meshes up to this many nodes
MAX_KEYED_NODES = 2_097_151  # floor((2**63 - 1) ** (1/3))


class SkfemMeshError(InputError):
    """A mesh that scikit-fem cannot take as it is (a node in no tetrahedron, too many nodes)."""


class FacetLookupError(InputError):
    """A boundary triangle of a role is no face of any tetrahedron of the mesh."""


@dataclass(frozen=True)
class FacetTable:
    """Facets of a tetrahedral mesh in scikit-fem's layout.

    Attributes
    ----------
    facets : ndarray, shape (3, F), int32
        sorted node triple of each facet, facets in lexicographic order.
    t2f : ndarray, shape (4, M), int32
        facet of each local face (scikit-fem's reference faces) of each tetrahedron.
    f2t : ndarray, shape (2, F), int32
        the tetrahedra on either side of each facet (-1 on the boundary).
    keys : ndarray, shape (F,), int64
        sorted key of each facet's node triple.
    n_nodes : int
        N of the key.
    """

    facets: np.ndarray
    t2f: np.ndarray
    f2t: np.ndarray
    keys: np.ndarray
    n_nodes: int


def _triple_keys(triples: np.ndarray, n_nodes: int) -> np.ndarray:
    """Key (a N + b) N + c, a < b < c, of node triples in any order; shape (3, K) -> (K,)."""
    lo = triples.min(axis=0).astype(np.int64)
    hi = triples.max(axis=0).astype(np.int64)
    mid = triples.sum(axis=0, dtype=np.int64) - lo - hi
    return (lo * n_nodes + mid) * n_nodes + hi


def facet_table(t: np.ndarray, n_nodes: int) -> FacetTable:
    """The facet table of tetrahedra ``t`` (4, M) on ``n_nodes`` nodes (``n_nodes <= MAX_KEYED_NODES``).

    Column l M + e of the (3, 4M) triples is local face l of tetrahedron e, as in scikit-fem.  One
    argsort of the keys groups the (one or two) columns of each facet; the first column of a group
    gives ``f2t[0]`` (scikit-fem's ``build_inverse`` takes the first occurrence), the last one
    ``f2t[1]`` (-1 when the group has one column: a boundary facet).
    """
    n_tets = t.shape[1]
    faces = skfem.MeshTet.elem.refdom.facets
    key = np.empty(len(faces) * n_tets, dtype=np.int64)
    for i, f in enumerate(faces):  # one local face at a time keeps the temporaries small
        key[i * n_tets : (i + 1) * n_tets] = _triple_keys(t[list(f)], n_nodes)
    order = np.argsort(key)
    sorted_keys = key[order]
    del key
    new = np.empty(order.shape[0], dtype=bool)
    new[0] = True
    np.not_equal(sorted_keys[1:], sorted_keys[:-1], out=new[1:])
    start = np.flatnonzero(new)
    keys = sorted_keys[start]
    del sorted_keys
    t2f = np.empty(order.shape[0], dtype=np.int32)
    t2f[order] = np.cumsum(new, dtype=np.int32) - 1
    del new
    f2t = np.empty((2, keys.shape[0]), dtype=np.int32)
    f2t[0] = np.minimum.reduceat(order, start) % n_tets
    f2t[1] = np.maximum.reduceat(order, start) % n_tets
    del order, start
    f2t[1][f2t[1] == f2t[0]] = -1  # one column in the group: a boundary facet
    facets = np.empty((3, keys.shape[0]), dtype=np.int32)
    facets[0], facets[1], facets[2] = keys // (n_nodes * n_nodes), (keys // n_nodes) % n_nodes, keys % n_nodes
    return FacetTable(facets, t2f.reshape(len(faces), n_tets), f2t, keys, n_nodes)


def to_skfem(mesh: TetMesh) -> tuple[skfem.MeshTet, FacetTable]:
    """``MeshTet`` of ``mesh`` with its facet table set, and that table.

    Raises
    ------
    SkfemMeshError
        if a node is in no tetrahedron (scikit-fem numbers its degrees of freedom up to the
        largest node index of the tetrahedra), or the mesh has more than ``MAX_KEYED_NODES`` nodes.
    """
    if mesh.n_nodes > MAX_KEYED_NODES:
        raise SkfemMeshError(f"mesh: {mesh.n_nodes} nodes; allowed: at most {MAX_KEYED_NODES}")
    used = np.bincount(mesh.tets.ravel(), minlength=mesh.n_nodes)
    if used.shape[0] != mesh.n_nodes or not np.all(used):
        raise SkfemMeshError(
            f"mesh: {int(np.sum(used[: mesh.n_nodes] == 0))} of {mesh.n_nodes} nodes are in no tetrahedron "
            f"(largest index {int(mesh.tets.max())}); allowed: every node in a tetrahedron"
        )
    m = skfem.MeshTet(
        np.ascontiguousarray(mesh.points_m.T, dtype=np.float64),
        np.ascontiguousarray(mesh.tets.T, dtype=np.int32),
        validate=False,
    )
    table = facet_table(m.t, mesh.n_nodes)
    # scikit-fem's lazily built entity tables (skfem.mesh.Mesh.facets / t2f / f2t)
    m._facets, m._t2f, m._f2t = table.facets, table.t2f, table.f2t
    return m, table


def facet_indices(table: FacetTable, tris: np.ndarray, role: str = "") -> np.ndarray:
    """scikit-fem facet index of each triangle ``tris`` (K, 3) (node triples in any order); shape (K,).

    Raises
    ------
    FacetLookupError
        if a triangle is not a face of the mesh's tetrahedra.
    """
    keys = _triple_keys(np.asarray(tris).T, table.n_nodes)
    idx = np.minimum(np.searchsorted(table.keys, keys), table.keys.shape[0] - 1)
    missing = table.keys[idx] != keys
    if np.any(missing):
        raise FacetLookupError(
            f"role {role!r}: {int(missing.sum())} of {keys.shape[0]} triangles are no face of a tetrahedron; "
            "allowed: boundary triangles made of tetrahedron faces"
        )
    return idx.astype(np.int32)
