"""The weak forms of heat conduction in scikit-fem, and their assembly on P1 tetrahedra.

Steady conduction with convection, linearised radiation and sources (reference eq. 4.10 with
C dT/dt = 0; Zienkiewicz, Taylor & Nithiarasu, *The Finite Element Method*, vol. 1, ch. 7):

    int_V k grad T . grad v  +  int_S h T v  =  int_V q_V v  +  int_S q_S v  +  int_S h T_air v

and the capacity term int_V rho c dT/dt v of the transient form.  Coefficients are constant per
tetrahedron (k, rho c, q_V) or per triangle (h, q_S) and enter as element-wise arrays.  Each form is
integrated with the quadrature exact for its degree:

=========================  ======  =========================================================
form                       degree  rule
=========================  ======  =========================================================
k grad u . grad v          0       ``TET_RULE`` = 0: one point per tetrahedron
v (a uniform q_V scales)   1       the same point (scikit-fem's tetrahedron rules of order 0
                                   and 1 are the same centroid rule)
rho c u v                  2       ``MASS_RULE`` = 2: four points per tetrahedron
u v and v on triangles     2, 1    ``FACET_RULE`` = 2: three points per triangle (scikit-fem's
                                   triangle rules of orders 0-2 are the same rule)
=========================  ======  =========================================================

A film coefficient or flux constant per triangle scales the element matrices and vectors of the
unit forms (:class:`fem3d.assembly.FaceFE`), so that the Robin term of a new h is a product, not an
assembly; the heat integrals int_S h T dS of the heat balance are the element-wise vectors of
:data:`unit_load` applied to the field (:func:`facet_integrals`).

Tetrahedra are assembled in chunks of ``CHUNK_TETS``, each with its own affine mapping restricted
to the chunk (``MappingAffine(mesh, tind=...)``), so that the basis and mapping arrays stay small
on large meshes; facets are assembled in one basis for all the facet groups asked for, its
mapping restricted to their tetrahedra.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import skfem
from skfem.helpers import dot, grad
from skfem.mapping import MappingAffine

TET_RULE = 0
MASS_RULE = 2
FACET_RULE = 2
CHUNK_TETS = 2**15
ELEMENT = skfem.ElementTetP1()


@skfem.BilinearForm
def conduction(u, v, w):
    """int_V k grad u . grad v dV, k = ``w.k`` per tetrahedron (eq. 4.10, conduction term)."""
    return w["k"] * dot(grad(u), grad(v))


@skfem.BilinearForm
def mass(u, v, w):
    """int c u v: the Robin term of a film coefficient h (c = h, on triangles) or the capacity
    rho c (on tetrahedra), c = ``w.c`` per element (eq. 4.10, convection and capacity terms)."""
    return w["c"] * u * v


@skfem.BilinearForm
def unit_mass(u, v, _):
    """int u v: the mass of a unit coefficient; on a triangle of area A exactly A (1 + delta_ij) / 12
    (Zienkiewicz, Taylor & Nithiarasu vol. 1, ch. 7), scaled by h it is the Robin term of eq. 4.10."""
    return u * v


@skfem.LinearForm
def unit_load(v, _):
    """int v: the load of a unit flux or generation (eq. 4.10, source terms); a uniform q scales it."""
    return v


def per_element(values: np.ndarray, basis: skfem.AbstractBasis) -> np.ndarray:
    """Element-wise constant ``values`` (E,) at the quadrature points of ``basis``, shape (E, n_qp)."""
    return np.broadcast_to(np.asarray(values, dtype=float)[:, None], (basis.nelems, basis.X.shape[-1]))


def chunks(elements: np.ndarray) -> list[np.ndarray]:
    """``elements`` in pieces of at most ``CHUNK_TETS``."""
    return np.array_split(elements, max(1, -(-elements.shape[0] // CHUNK_TETS)))


def cell_basis(m: skfem.MeshTet, dofs: skfem.Dofs, elements: np.ndarray, intorder: int) -> skfem.CellBasis:
    """P1 basis on tetrahedra ``elements`` with a mapping of those tetrahedra only."""
    return skfem.CellBasis(
        m,
        ELEMENT,
        mapping=MappingAffine(m, tind=elements),
        intorder=intorder,
        elements=elements,
        dofs=dofs,
        disable_doflocs=True,
    )


def assemble_cells(m, dofs, form, intorder: int, elements: np.ndarray, per_tet: dict | None = None):
    """Sum of ``form`` over tetrahedra ``elements``, chunk by chunk; coefficients ``per_tet``
    {name: (M,) array over all tetrahedra} enter element-wise.  A matrix (CSR) or a vector."""

    def parts():
        for chunk in chunks(elements):
            basis = cell_basis(m, dofs, chunk, intorder)
            kw = {name: per_element(values[chunk], basis) for name, values in (per_tet or {}).items()}
            yield form.assemble(basis, **kw)

    return running_sum(parts())


def running_sum(parts):
    """Sum of the matrices or vectors ``parts``, merged like a binary counter: two partial sums of
    the same level merge at once, so each entry takes part in O(log n_parts) linear-time additions
    and at most O(log n_parts) partial sums are held at a time."""
    stack: list[tuple[int, object]] = []
    for part in parts:
        level = 0
        while stack and stack[-1][0] == level:
            part = stack.pop()[1] + part
            level += 1
        stack.append((level, part))
    total = stack.pop()[1]
    while stack:
        total = stack.pop()[1] + total
    return sp.csr_matrix(total) if sp.issparse(total) else total


def facet_basis(m: skfem.MeshTet, dofs: skfem.Dofs, facets: np.ndarray) -> skfem.FacetBasis:
    """P1 basis on the facets ``facets`` (scikit-fem indices, repeats allowed) with the rule
    ``FACET_RULE`` and an affine mapping of their tetrahedra only (side 0 of each facet: the
    mapping's element k is the tetrahedron of facet k, the order FacetBasis uses)."""
    mapping = MappingAffine(m, tind=m.f2t[0, facets])
    return skfem.FacetBasis(
        m, ELEMENT, mapping=mapping, intorder=FACET_RULE, facets=facets, dofs=dofs, disable_doflocs=True
    )


def facet_integrals(basis: skfem.FacetBasis) -> sp.csr_matrix:
    """G with G[e, i] = int_e phi_i dS for each facet e of ``basis``; shape (K, N) [m2].

    ``G @ T`` is the integral of a P1 field over each facet, ``G @ 1`` the facet areas and
    ``G.T @ q`` the load of a flux q per facet: the element-wise vectors of :data:`unit_load`.
    """
    local = unit_load.elemental(basis)
    n_local = basis.Nbfun
    rows = np.tile(np.arange(basis.nelems), n_local)
    return sp.csr_matrix((local.data, (rows, local.indices[0])), shape=(basis.nelems, basis.N))
