"""The scikit-fem assembly against closed-form P1 element matrices, and a manufactured solution's order.

The references are computed here from the element geometry (barycentric gradients from the
inverse of [1 x y z], triangle areas from cross products, the exact P1 integrals
int lambda_i lambda_j = |e| (1 + delta_ij) / ((d + 1)(d + 2))) and scattered with numpy; none of
them calls the production assembly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import skfem
from skfem.helpers import dot
from skfem.quadrature import get_quadrature
from skfem.refdom import RefTet, RefTri

from ballscrew.errors import InputError
from fem3d import forms
from fem3d.assembly import mesh_fe
from fem3d.contact import contact_heat_W, contact_matrix
from fem3d.linsolve import AMGCG
from fem3d.mesh import mesh_coaxial, mesh_cylinder
from fem3d.problem import Face, Source, ThermalProblem
from fem3d.skmesh import facet_indices, to_skfem
from fem3d.tetmesh import TetMesh
from fem3d.thermal import _Operator, capacity_matrix


# ----------------------------------------------------------------------------- closed forms
def tet_geometry(points, tets):
    """Barycentric gradients (M, 4, 3) and volumes (M,): rows of inv([1 x y z]^T) are the gradients."""
    P = np.concatenate([np.ones((tets.shape[0], 4, 1)), points[tets]], axis=2)  # (M, 4, 4): [1 x y z] per node
    inv = np.linalg.inv(P)  # lambda_i(x) = inv[:, :, i] . [1 x y z]
    return inv[:, 1:, :].transpose(0, 2, 1), np.abs(np.linalg.det(P)) / 6.0


def tri_areas(points, tris):
    p = points[tris]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def scatter_pair(n, rows_of, cols_of, local):
    """Dense (n, n) sum of element matrices ``local`` (E, k, k), rows from ``rows_of``, columns from ``cols_of``."""
    out = np.zeros((n, n))
    k = rows_of.shape[1]
    np.add.at(out, (np.repeat(rows_of, k, axis=1).ravel(), np.tile(cols_of, (1, k)).ravel()), local.ravel())
    return out


def scatter(n, elements, local):
    return scatter_pair(n, elements, elements, local)


TRI_MASS = (np.ones((3, 3)) + np.eye(3)) / 12.0  # int lambda_i lambda_j / area on a triangle
TET_MASS = (np.ones((4, 4)) + np.eye(4)) / 20.0  # ... / volume on a tetrahedron


@pytest.fixture(scope="module")
def small():
    m = mesh_cylinder(0.05, 0.1, 0.02)
    x = m.points_m[m.tets].mean(axis=1)[:, 0]
    return dataclasses.replace(m, tet_part=(x > 0.05).astype(int), part_names=("a", "b"))


@pytest.fixture(scope="module")
def coax():
    return mesh_coaxial(0.02, 0.035, 0.05, 0.01)


def test_single_tetrahedron_stiffness():
    """K_e = k V grad(lambda_i) . grad(lambda_j) of one tetrahedron, lambda from the test's own inverse."""
    pts = np.array([[0.0, 0.0, 0.0], [0.3, 0.05, 0.0], [0.1, 0.4, 0.02], [0.05, 0.1, 0.5]])
    one = TetMesh(pts, np.array([[0, 1, 2, 3]]), np.zeros(1, int), ("a",))
    g, vol = tet_geometry(pts, one.tets)
    ref = 7.0 * vol[0] * g[0] @ g[0].T
    K = mesh_fe(one).conduction((7.0,)).toarray()
    assert np.allclose(K, ref, rtol=0, atol=1e-14 * abs(ref).max())
    assert np.allclose(K.sum(axis=1), 0.0, atol=1e-14 * abs(ref).max())


def test_conduction_matrix_equals_element_sum(small):
    """K = sum_e k_e V_e G_e G_e^T with k per part (two parts of one cylinder)."""
    k_part = (10.0, 40.0)
    g, vol = tet_geometry(small.points_m, small.tets)
    k = np.array(k_part)[small.tet_part]
    ref = scatter(small.n_nodes, small.tets, np.einsum("eid,ejd->eij", g, g) * (k * vol)[:, None, None])
    K = mesh_fe(small).conduction(k_part).toarray()
    assert np.abs(K - ref).max() < 1e-12 * np.abs(ref).max()


def test_quadrature_rules_the_forms_rely_on():
    """One centroid point integrates the degree-1 volume load exactly; the 3-point triangle rule of
    order 2 is the one scikit-fem also uses for orders 0 and 1 (flux loads, heat integrals)."""
    X0, W0 = get_quadrature(RefTet, forms.TET_RULE)
    X1, W1 = get_quadrature(RefTet, 1)
    assert W0.shape == (1,) and np.array_equal(X0, X1) and np.array_equal(W0, W1)
    assert get_quadrature(RefTet, forms.MASS_RULE)[1].shape == (4,)
    Xf, Wf = get_quadrature(RefTri, forms.FACET_RULE)
    assert Wf.shape == (3,) and np.array_equal(Xf, get_quadrature(RefTri, 1)[0])


def test_robin_matrices_and_facet_integrals(small):
    """Unit-h mass A/12 [[2,1,1],...], facet-wise scaled mass, and G[e, i] = A_e / 3."""
    tris = small.facets["side"]
    face = mesh_fe(small).faces(["side"])["side"]
    area = tri_areas(small.points_m, tris)
    h = np.random.default_rng(2).uniform(1.0, 30.0, tris.shape[0])
    n = small.n_nodes
    unit = scatter(n, tris, area[:, None, None] * TRI_MASS)
    assert np.abs(face.mass.toarray() - unit).max() < 1e-12 * unit.max()
    scaled = scatter(n, tris, (h * area)[:, None, None] * TRI_MASS)
    assert np.abs(face.robin(h).toarray() - scaled).max() < 1e-12 * scaled.max()
    assert np.allclose(face.areas_m2, area, rtol=1e-12, atol=0)
    G = np.zeros((tris.shape[0], n))
    np.add.at(G, (np.repeat(np.arange(tris.shape[0]), 3), tris.ravel()), np.repeat(area / 3.0, 3))
    assert np.abs(face.integrals.toarray() - G).max() < 1e-12 * G.max()


def test_unit_loads(small):
    """1 W on a role: q A_e / 3 per node, q = 1 / area; 1 W in a part: V_e / (4 V_part) per node."""
    prob = ThermalProblem(
        {"a": 1.0, "b": 2.0},
        (Face("side", h_W_per_m2K=5.0),),
        20.0,
        sources=(Source("flux", 3.0, role="end0"), Source("gen", 2.0, part="b")),
    )
    op = _Operator(small, prob)
    tris = small.facets["end0"]
    area = tri_areas(small.points_m, tris)
    ref = np.bincount(tris.ravel(), weights=np.repeat(area / area.sum() / 3.0, 3), minlength=small.n_nodes)
    assert np.allclose(op.unit_loads["flux"], ref, rtol=0, atol=1e-15)
    _, vol = tet_geometry(small.points_m, small.tets)
    sel = small.tet_part == 1
    w = np.where(sel, vol, 0.0) / vol[sel].sum() / 4.0
    ref = np.bincount(small.tets.ravel(), weights=np.repeat(w, 4), minlength=small.n_nodes)
    assert np.allclose(op.unit_loads["gen"], ref, rtol=0, atol=1e-15)


def test_contact_matrix_equals_block_form(coax):
    """C = h_c [[M, -M], [-M, M]] over (outer, inner) nodes with the outer face's mass M (A/12 form)."""
    iface = coax.interfaces[0]
    outer = coax.facets[iface.outer_role]
    partner = np.full(coax.n_nodes, -1)
    partner[iface.outer_nodes] = iface.inner_nodes
    inner = partner[outer]
    m = tri_areas(coax.points_m, outer)[:, None, None] * TRI_MASS * 250.0
    ref = (
        scatter(coax.n_nodes, outer, m)
        + scatter(coax.n_nodes, inner, m)
        - scatter_pair(coax.n_nodes, outer, inner, m)
        - scatter_pair(coax.n_nodes, inner, outer, m)
    )
    C = contact_matrix(coax, iface, 250.0).toarray()
    assert np.abs(C - ref).max() < 1e-12 * np.abs(ref).max()
    assert np.abs(C.sum(axis=0)).max() < 1e-12 * np.abs(ref).max()
    # the heat through it of a linear field: h_c int (T_o - T_i) dA
    T = np.random.default_rng(3).normal(size=coax.n_nodes)
    area = tri_areas(coax.points_m, outer)
    ref_heat = 250.0 * np.sum(area * (T[outer] - T[inner]).mean(axis=1))
    assert contact_heat_W(coax, iface, 250.0, T) == pytest.approx(ref_heat, rel=1e-12)


# ----------------------------------------------------------------------------- capacity
def capacity_problem(mesh, rho, c):
    parts = mesh.part_names
    return ThermalProblem(
        {p: 1.0 for p in parts},
        (),
        20.0,
        density_kg_per_m3=dict(zip(parts, rho)),
        specific_heat_J_per_kgK=dict(zip(parts, c)),
    )


def test_capacity_matrix_conserves_heat_capacity(small):
    """sum_ij C_ij = sum_parts rho c V, and C equals sum_e rho_e c_e V_e (1 + delta_ij) / 20."""
    rho, c = (7850.0, 2700.0), (460.0, 900.0)
    C = capacity_matrix(small, capacity_problem(small, rho, c))
    _, vol = tet_geometry(small.points_m, small.tets)
    rc = (np.array(rho) * np.array(c))[small.tet_part]
    assert C.sum() == pytest.approx(float(np.sum(rc * vol)), rel=1e-13)
    ref = scatter(small.n_nodes, small.tets, (rc * vol)[:, None, None] * TET_MASS)
    assert np.abs(C.toarray() - ref).max() < 1e-12 * ref.max()


def test_capacity_lumped_on_a_cylinder():
    """Row sums of the consistent capacity matrix are the lumped nodal capacities rho c sum V_e / 4,
    and they add up to rho c pi R^2 L up to the faceting of the mesh."""
    R, L, h = 0.02, 0.1, 0.005
    cyl = mesh_cylinder(R, L, h)
    C = capacity_matrix(cyl, capacity_problem(cyl, (7850.0,), (460.0,)))
    _, vol = tet_geometry(cyl.points_m, cyl.tets)
    lumped = 7850.0 * 460.0 * np.bincount(cyl.tets.ravel(), weights=np.repeat(vol / 4.0, 4), minlength=cyl.n_nodes)
    assert np.allclose(np.asarray(C.sum(axis=1)).ravel(), lumped, rtol=1e-12, atol=0)
    deficit = 1.0 - lumped.sum() / (7850.0 * 460.0 * np.pi * R**2 * L)
    assert 0.0 < deficit < (1.5 * h / R) ** 2 / 6.0


def test_capacity_needs_every_part(small):
    prob = ThermalProblem(
        {"a": 1.0, "b": 1.0}, (), 20.0, density_kg_per_m3={"a": 1.0}, specific_heat_J_per_kgK={"a": 1.0}
    )
    with pytest.raises(InputError, match="density_kg_per_m3"):
        capacity_matrix(small, prob)


# ----------------------------------------------------------------------------- recombination
def test_factors_recombine_stored_matrices(monkeypatch):
    """Changing the conductance and convection factors reuses the mesh's assembled pieces."""
    from fem3d.contact import interface_fe
    from fem3d.problem import ContactPair
    from fem3d.thermal import unit_responses

    mesh = mesh_coaxial(0.02, 0.035, 0.05, 0.01)
    iface = mesh.interfaces[0]
    calls = []
    real = forms.assemble_cells
    monkeypatch.setattr(forms, "assemble_cells", lambda *a, **k: calls.append(1) or real(*a, **k))
    prob = ThermalProblem(
        {"inner": 50.0, "outer": 50.0},
        (Face("outer_side", h_W_per_m2K=20.0),),
        20.0,
        sources=(Source("gen", 1.0, part="inner"),),
        contacts=(ContactPair(iface.outer_role, iface.inner_role, 300.0, kind="nut_screw"),),
    )
    first = unit_responses(mesh, prob)
    pair = interface_fe(mesh, iface)
    n = len(calls)
    for cond, conv in ((0.5, 1.0), (1.0, 2.0)):
        other = unit_responses(
            mesh, dataclasses.replace(prob, nut_screw_conductance_factor=cond, convection_factor=conv)
        )
        assert other.converged and not np.allclose(other.responses_K_per_W["gen"], first.responses_K_per_W["gen"])
    assert len(calls) == n and interface_fe(mesh, iface) is pair


# ----------------------------------------------------------------------------- manufactured
K_COND, H_FILM = 2.0, 5.0


def u_exact(x, y, z):
    """u = sin(pi x / 2 + 0.3) e^y cos z: Laplacian -pi^2/4 u, so f = k pi^2 / 4 u."""
    return np.sin(np.pi * x / 2 + 0.3) * np.exp(y) * np.cos(z)


def grad_exact(x, y, z):
    s, c = np.sin(np.pi * x / 2 + 0.3), np.cos(np.pi * x / 2 + 0.3)
    e, cz, sz = np.exp(y), np.cos(z), np.sin(z)
    return np.array([np.pi / 2 * c * e * cz, s * e * cz, -s * e * sz])


def manufactured_l2_error(size_m):
    """Solve -k Lap u = f, -k du/dn = h (u - g) on a cylinder with the project's operator; L2 error.

    The data f and k du/dn + h u are integrated by scikit-fem bases of the test's own (order 4);
    the operator K + H is the project's assembly and solver.
    """
    mesh = mesh_cylinder(0.5, 1.0, size_m)
    roles = ("side", "end0", "end1")
    prob = ThermalProblem({"cyl": K_COND}, tuple(Face(r, h_W_per_m2K=H_FILM) for r in roles), 0.0)
    op = _Operator(mesh, prob)
    A = (op.K + op.robin([H_FILM] * len(roles))).tocsr()
    m, table = to_skfem(mesh)
    e = skfem.ElementTetP1()
    basis = skfem.Basis(m, e, intorder=4)
    boundary = np.vstack([mesh.facets[r] for r in roles])
    fb = skfem.FacetBasis(m, e, facets=facet_indices(table, boundary), intorder=4)

    @skfem.LinearForm
    def source(v, w):
        return K_COND * np.pi**2 / 4 * u_exact(*w.x) * v

    @skfem.LinearForm
    def boundary_data(v, w):
        return (H_FILM * u_exact(*w.x) + K_COND * dot(grad_exact(*w.x), w.n)) * v

    b = source.assemble(basis) + boundary_data.assemble(fb)
    uh, stats = AMGCG(A).solve(A, b, rtol=1e-12)
    assert stats.converged

    @skfem.Functional
    def l2(w):
        return (w["uh"] - u_exact(*w.x)) ** 2

    err = np.sqrt(l2.assemble(basis, uh=basis.interpolate(uh)))
    return err, mesh.n_nodes


def test_manufactured_solution_l2_order():
    sizes = np.array([0.1, 0.05, 0.025])  # gmsh's target element size, halved twice
    errs, nodes = zip(*(manufactured_l2_error(s) for s in sizes))
    orders = np.diff(np.log(errs)) / np.diff(np.log(sizes))
    assert np.all(np.abs(orders - 2.0) < 0.2), (errs, nodes, orders)
