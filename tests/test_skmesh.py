"""The fast facet table given to scikit-fem equals scikit-fem's own, and role triangles find their facets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import skfem

from ballscrew.errors import InputError
from fem3d.mesh import mesh_coaxial, mesh_cylinder
from fem3d.skmesh import FacetLookupError, facet_indices, facet_table, to_skfem
from fem3d.tetmesh import TetMesh


def own_table(mesh):
    """scikit-fem's mesh of the same arrays, its entity tables built by scikit-fem itself."""
    return skfem.MeshTet(mesh.points_m.T.copy(), mesh.tets.T.copy())


@pytest.fixture(scope="module")
def meshes():
    one = TetMesh(
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]), np.array([[0, 1, 2, 3]]), np.zeros(1, int), ("a",)
    )
    return {"tet": one, "cylinder": mesh_cylinder(0.05, 0.1, 0.015), "coaxial": mesh_coaxial(0.02, 0.035, 0.05, 0.01)}


@pytest.mark.parametrize("name", ["tet", "cylinder", "coaxial"])
def test_facet_table_equals_scikit_fem(meshes, name):
    mesh = meshes[name]
    ours, _ = to_skfem(mesh)
    ref = own_table(mesh)
    assert np.array_equal(ours.facets, ref.facets)
    assert np.array_equal(ours.t2f, ref.t2f)
    assert np.array_equal(ours.f2t, ref.f2t)
    assert np.array_equal(ours.boundary_facets(), ref.boundary_facets())


def test_facet_table_of_shuffled_tetrahedra(meshes):
    """Node order inside a tetrahedron and tetrahedron order do not matter to the comparison."""
    mesh = meshes["cylinder"]
    rng = np.random.default_rng(1)
    t = rng.permuted(mesh.tets[rng.permutation(mesh.n_tets)], axis=1)
    tab = facet_table(np.ascontiguousarray(t.T, dtype=np.int32), mesh.n_nodes)
    ref = skfem.MeshTet(mesh.points_m.T.copy(), t.T.copy())
    assert np.array_equal(tab.facets, ref.facets) and np.array_equal(tab.t2f, ref.t2f)
    assert np.array_equal(tab.f2t, ref.f2t)


def test_role_triangles_map_to_boundary_facets(meshes):
    mesh = meshes["coaxial"]
    m, table = to_skfem(mesh)
    for role, tris in mesh.facets.items():
        ids = facet_indices(table, tris[:, ::-1], role)  # any node order
        assert np.array_equal(m.facets[:, ids].T, np.sort(tris, axis=1))
        assert np.all(m.f2t[1, ids] == -1), role  # no shared nodes at the interface: all on the boundary


def test_facet_basis_on_our_table_equals_scikit_fem_own(meshes):
    """A FacetBasis on our table integrates like one on scikit-fem's own mesh."""
    mesh = meshes["cylinder"]
    m, table = to_skfem(mesh)
    ref = own_table(mesh)
    ids = facet_indices(table, mesh.facets["side"])
    form = skfem.BilinearForm(lambda u, v, _: u * v)
    e = skfem.ElementTetP1()
    M = form.assemble(skfem.FacetBasis(m, e, facets=ids))
    M_ref = form.assemble(skfem.FacetBasis(ref, e, facets=ids))
    assert abs(M - M_ref).max() == 0.0


def test_unknown_triangle_raises(meshes):
    mesh = meshes["tet"]
    _, table = to_skfem(mesh)
    with pytest.raises(FacetLookupError, match="no face"):
        facet_indices(table, np.array([[0, 1, 2], [1, 2, 4]]), "bad")
    assert issubclass(FacetLookupError, InputError)


def test_node_in_no_tetrahedron_raises(meshes):
    mesh = meshes["tet"]
    extra = dataclasses.replace(mesh, points_m=np.vstack([mesh.points_m, [[2.0, 2.0, 2.0]]]))
    with pytest.raises(InputError, match="in no tetrahedron"):
        to_skfem(extra)
