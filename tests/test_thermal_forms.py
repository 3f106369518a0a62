"""The closed-form P1 assembly against scikit-fem, and a manufactured solution's convergence order."""

from __future__ import annotations

import numpy as np
import pytest
import skfem
from skfem.helpers import dot, grad

from fem3d import forms
from fem3d.linsolve import AMGCG
from fem3d.mesh import mesh_cylinder


def skfem_mesh(mesh):
    return skfem.MeshTet(mesh.points_m.T.copy(), mesh.tets.T.copy())


@pytest.fixture(scope="module")
def small():
    return mesh_cylinder(0.05, 0.1, 0.02)


def test_conduction_matrix_equals_skfem(small):
    """K = int k grad u . grad v, per-tet k, equals scikit-fem's assembly of the same form."""
    k = np.where(small.points_m[small.tets].mean(axis=1)[:, 0] < 0.05, 10.0, 40.0)
    basis = skfem.Basis(skfem_mesh(small), skfem.ElementTetP1())

    @skfem.BilinearForm
    def conduction(u, v, w):
        return w["k"] * dot(grad(u), grad(v))

    K_ref = conduction.assemble(basis, k=np.repeat(k[:, None], basis.X.shape[-1], axis=1))
    K = forms.conduction_matrix(small.points_m, small.tets, k)
    assert abs(K - K_ref).max() < 1e-12 * abs(K_ref).max()


def test_surface_mass_and_load_equal_skfem(small):
    """int_S h u v and int_S q v on the lateral surface equal scikit-fem's facet assembly."""
    m = skfem_mesh(small)
    side = small.facets["side"]
    # scikit-fem facet indices of the side triangles
    lookup = {tuple(sorted(f)): i for i, f in enumerate(m.facets.T)}
    facet_ids = np.array([lookup[tuple(sorted(t))] for t in side])
    fb = skfem.FacetBasis(m, skfem.ElementTetP1(), facets=facet_ids)

    @skfem.BilinearForm
    def robin(u, v, w):
        return 7.0 * u * v

    @skfem.LinearForm
    def flux(v, w):
        return 3.0 * v

    M = forms.surface_mass_matrix(small.points_m, side, 7.0)
    M_ref = robin.assemble(fb)
    assert abs(M - M_ref).max() < 1e-12 * abs(M_ref).max()
    assert np.allclose(forms.surface_load(small.points_m, side, 3.0), flux.assemble(fb), rtol=0, atol=1e-14)


def test_volume_load_integrates_to_power(small):
    f = forms.volume_load(small.points_m, small.tets, 2.5)
    assert f.sum() == pytest.approx(2.5 * small.tet_volumes_m3().sum(), rel=1e-13)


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
    """Solve -k Lap u = f, -k du/dn = h (u - g) on a cylinder with forms + AMG-CG; L2 error.

    The data f and k du/dn + h u are evaluated at quadrature points by scikit-fem (an independent
    quadrature); the operator is the project's closed-form assembly and solver.
    """
    mesh = mesh_cylinder(0.5, 1.0, size_m)
    boundary = np.vstack([mesh.facets[r] for r in ("side", "end0", "end1")])
    m = skfem_mesh(mesh)
    e = skfem.ElementTetP1()
    basis = skfem.Basis(m, e, intorder=4)
    lookup = {tuple(sorted(f)): i for i, f in enumerate(m.facets.T)}
    fb = skfem.FacetBasis(m, e, facets=np.array([lookup[tuple(sorted(t))] for t in boundary]), intorder=4)

    @skfem.LinearForm
    def source(v, w):
        return K_COND * np.pi**2 / 4 * u_exact(*w.x) * v

    @skfem.LinearForm
    def boundary_data(v, w):
        return (H_FILM * u_exact(*w.x) + K_COND * dot(grad_exact(*w.x), w.n)) * v

    b = source.assemble(basis) + boundary_data.assemble(fb)
    A = forms.conduction_matrix(mesh.points_m, mesh.tets, np.full(mesh.n_tets, K_COND))
    A = (A + forms.surface_mass_matrix(mesh.points_m, boundary, H_FILM)).tocsr()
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
