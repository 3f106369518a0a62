"""Plane cuts of a tetrahedral mesh at the beam nodes of each component (docs/physics.md, reduction, reference
section 4.4 / Figure 21).

The geometry of the cuts does not depend on the field, so it is computed once
(:func:`cut_planes` -> :class:`PlaneCuts`) and then applied to any number of nodal fields
(:meth:`PlaneCuts.reduce`), e.g. the many thermal solves of a fit.

What a section is
-----------------
The section of component ``c`` at ``x0`` is the set of points of the *closed* component (the union of
its closed tetrahedra) with ``x = x0``, measured by its area.  Consequences:

- a plane through the interior of tetrahedra gives their triangles and quadrilaterals;
- a plane through mesh nodes or edges only adds cuts of zero area (ignored);
- a plane along mesh faces takes those faces, each once, whether they lie inside the component
  (shared by a tetrahedron on each side) or on its boundary;
- at a component's end face the section is **the end face itself** (not a limit from inside; for
  a P1 field the two agree where the cross-section is continuous);
- at a step of the cross-section (a flange face) it is the larger of the two sides, because the
  closed component's section there contains the step face.

Node positions closer to a plane than ``snap_tol_m`` count as lying on it (default: 1e-9 of the
mesh's extent along x), so that faces which CAD places exactly at x0 but the mesher writes with a
rounding error of a few ulp are still taken whole.

Cost
----
Each mesh node is located among the sorted plane positions by binary search; a tetrahedron's
x-extent ``[x_min, x_max]`` then spans a contiguous range of planes (the union of its vertices'
ranges), and only these (tetrahedron, plane) pairs are formed and cut.  The work is O(N log n) for
the search, O(M) to gather the ranges, plus O(number of cut tetrahedra); never O(planes x
tetrahedra), and there is no Python loop over tetrahedra.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from . import _validate as v
from .cut_table import EDGES, FACE, KIND, NONE
from .errors import ReductionError
from .integrate import integral_linear, integral_square
from .result import ReducedTemperatures

log = logging.getLogger(__name__)

#: default snapping distance, relative to the mesh's extent along x
SNAP_REL = 1e-9


@dataclass(frozen=True, eq=False)
class PlaneCuts:
    """The cut polygons of every (component, beam node), independent of the field.

    Rows are the beam nodes of all components, component after component in the order of
    ``components``; pairs are the (tetrahedron, plane) cuts with area, shared faces once.

    Attributes
    ----------
    components : tuple of str
        component names, in the order of the ``nodes_x_m`` mapping.
    row_offsets : ndarray, shape (C + 1,)
        rows of component ``k`` are ``row_offsets[k]:row_offsets[k + 1]``.
    x_m : ndarray, shape (R,)
        plane positions [m].
    area_m2 : ndarray, shape (R,)
        section areas [m^2], all > 0.
    pair_row : ndarray, shape (P,)
        row of each cut.
    node_a, node_b : ndarray, shape (P, 4)
        mesh nodes whose edge carries each of the four polygon points.
    t : ndarray, shape (P, 4)
        position of the point on its edge, ``p = p_a + t (p_b - p_a)``, in [0, 1].
    tri_area_m2 : ndarray, shape (P, 2)
        areas of the triangles (p0, p1, p2) and (p0, p2, p3) of each polygon [m^2].
    n_points : int
        number of mesh nodes a field must have.
    snap_tol_m : float
        distance within which a node counts as lying on a plane [m].
    """

    components: tuple[str, ...]
    row_offsets: np.ndarray
    x_m: np.ndarray
    area_m2: np.ndarray
    pair_row: np.ndarray
    node_a: np.ndarray
    node_b: np.ndarray
    t: np.ndarray
    tri_area_m2: np.ndarray
    n_points: int
    snap_tol_m: float

    def __post_init__(self) -> None:
        for name in ("row_offsets", "x_m", "area_m2", "pair_row", "node_a", "node_b", "t", "tri_area_m2"):
            getattr(self, name).setflags(write=False)

    @property
    def n_cuts(self) -> int:
        """Number of (tetrahedron, plane) cuts with area, shared faces counted once."""
        return int(self.pair_row.size)

    def mean_operator(self):
        """The section means as a sparse matrix M, shape (R, N): ``T_mean = M @ T`` for any field.

        The mean is linear in the nodal values: each polygon point is ``(1 - t) T_a + t T_b`` and
        the polygon's integral weights its points by the triangle areas
        (:func:`reduce.integrate.integral_linear`), so applying M to many fields (unit responses)
        costs one sparse product.
        """
        import scipy.sparse as sp

        A0, A1 = self.tri_area_m2[:, 0], self.tri_area_m2[:, 1]
        c = np.stack([A0 + A1, A0, A0 + A1, A1], axis=1) / 3.0 / self.area_m2[self.pair_row, None]
        rows = np.repeat(self.pair_row, 8)
        cols = np.stack([self.node_a, self.node_b], axis=2).reshape(-1)
        vals = np.stack([c * (1.0 - self.t), c * self.t], axis=2).reshape(-1)
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.x_m.size, self.n_points))

    def reduce(self, T_C) -> ReducedTemperatures:
        """Area-weighted mean, min, max and standard deviation of a P1 field on every section.

        Parameters
        ----------
        T_C : array_like, shape (N,)
            nodal temperatures [degC]; not modified.

        Returns
        -------
        ReducedTemperatures
            per component and node: x, mean, area, min, max and std.

        Notes
        -----
        With ``S`` the section and ``A`` its area, ``T_mean = int_S T dA / A`` and
        ``T_std = sqrt(int_S (T - T_mean)^2 dA / A)``, both integrated exactly for the piecewise
        linear field (:mod:`reduce.integrate`).  ``T_min`` and ``T_max`` are the extremes over the
        polygon vertices, which are the extremes on the section since T is linear on each polygon.
        """
        T = v.validate_field(T_C, self.n_points)
        ta = T[self.node_a]
        values = ta + self.t * (T[self.node_b] - ta)
        n_rows = self.x_m.size
        mean = np.bincount(self.pair_row, integral_linear(values, self.tri_area_m2), n_rows) / self.area_m2
        centred = values - mean[self.pair_row, None]
        var = np.bincount(self.pair_row, integral_square(centred, self.tri_area_m2), n_rows) / self.area_m2
        t_min = np.full(n_rows, np.inf)
        t_max = np.full(n_rows, -np.inf)
        np.minimum.at(t_min, self.pair_row, values.min(axis=1))
        np.maximum.at(t_max, self.pair_row, values.max(axis=1))
        comp = np.repeat(np.arange(len(self.components)), np.diff(self.row_offsets))
        return ReducedTemperatures(
            components=self.components,
            component_index=comp,
            node=np.arange(n_rows) - self.row_offsets[comp],
            x_m=self.x_m.copy(),
            T_mean_C=mean,
            area_m2=self.area_m2.copy(),
            # the mean lies in [min, max] exactly; rounding may push it out by an ulp
            T_min_C=np.minimum(t_min, mean),
            T_max_C=np.maximum(t_max, mean),
            T_std_K=np.sqrt(var),
        )


def _pairs(tet, tet_part, components, names, nodes, X, tol):
    """(tetrahedron, row) pairs whose x-extents meet the planes, without a planes x tetrahedra test.

    The planes of all components are merged into one sorted array G.  A binary search per mesh
    node gives the range of G within ``tol`` of it; a tetrahedron's range is the union of its
    vertices' (search is monotone), so it meets G[lo:hi].  ``cum[g]``, the number of a
    component's planes below G[g], turns that into the component's own planes.
    """
    G = np.unique(np.concatenate([nodes[c] for c in components]))
    g = np.searchsorted(G, X - tol, side="left").astype(np.int32)[tet]
    lo = np.minimum(np.minimum(g[:, 0], g[:, 1]), np.minimum(g[:, 2], g[:, 3]))
    g = np.searchsorted(G, X + tol, side="right").astype(np.int32)[tet]
    hi = np.maximum(np.maximum(g[:, 0], g[:, 1]), np.maximum(g[:, 2], g[:, 3]))
    met = np.flatnonzero(hi > lo)
    lo, hi, part = lo[met], hi[met], tet_part[met]
    pair_tet, pair_row = [], []
    offset = 0
    for name in components:
        xs = nodes[name]
        cum = np.searchsorted(xs, G, side="left")
        cum = np.append(cum, xs.size)
        sel = np.flatnonzero(part == names.index(name))
        first, count = cum[lo[sel]], cum[hi[sel]] - cum[lo[sel]]
        hit = count > 0
        sel, first, count = met[sel[hit]], first[hit], count[hit]
        start = np.repeat(np.cumsum(count) - count, count)
        pair_tet.append(np.repeat(sel, count))
        pair_row.append(offset + np.repeat(first, count) + (np.arange(start.size) - start))
        log.debug("component %s: %d planes, %d candidate cuts", name, xs.size, start.size)
        offset += xs.size
    return np.concatenate(pair_tet), np.concatenate(pair_row)


def cut_planes(points_m, tets, tet_part, part_names, nodes_x_m, snap_tol_m: float | None = None) -> PlaneCuts:
    """Cut each component's tetrahedra with the planes x = x_i of its beam nodes.

    Parameters
    ----------
    points_m : array_like, shape (N, 3)
        node coordinates [m], x along the screw axis.
    tets : array_like of int, shape (M, 4)
        node indices of each tetrahedron.
    tet_part : array_like of int, shape (M,)
        index into ``part_names`` of each tetrahedron.
    part_names : sequence of str
        component names.
    nodes_x_m : mapping of str to array_like, shape (n_i,)
        beam node positions [m] per component, strictly increasing.
    snap_tol_m : float, optional
        nodes within this distance of a plane count as on it [m]; default 1e-9 of the mesh's
        x-extent.

    Returns
    -------
    PlaneCuts
        the cut polygons, ready to reduce any nodal field.

    Raises
    ------
    ReductionError
        bad input; a component of ``nodes_x_m`` missing from ``part_names`` or without
        tetrahedra; a node whose plane cuts no tetrahedron of its component with positive area
        (the error names the component and x).

    Notes
    -----
    See the module docstring for what a section is at nodes, faces and end faces.  No input is
    modified.
    """
    points, tet, names, tpart, nodes = _validated(points_m, tets, tet_part, part_names, nodes_x_m)
    X = points[:, 0]
    tol = _snap_tolerance(X, snap_tol_m)
    components, x_all, row_offsets = _plane_rows(nodes, names, tpart)
    pair_tet, pair_row = _pairs(tet, tpart, components, names, nodes, X, tol)
    tv, pair_row, d, code = _cuts_with_area(tet[pair_tet], pair_row, X, x_all, tol)
    node_a, node_b, t, tri_area = _polygons(points, tv, d, code)

    area = np.bincount(pair_row, tri_area.sum(axis=1), x_all.size)
    _check_sections(area, x_all, row_offsets, components, names, X, tet, tpart)
    log.info("cut %d planes of %d components: %d polygons", x_all.size, len(components), pair_row.size)
    return PlaneCuts(
        components=components,
        row_offsets=row_offsets,
        x_m=x_all,
        area_m2=area,
        pair_row=pair_row,
        node_a=node_a,
        node_b=node_b,
        t=t,
        tri_area_m2=tri_area,
        n_points=points.shape[0],
        snap_tol_m=tol,
    )


def _validated(points_m, tets, tet_part, part_names, nodes_x_m):
    """(points, tets, part names, tet parts, nodes) as checked arrays (:mod:`reduce._validate`)."""
    points = v.validate_points(points_m)
    tet = v.validate_tets(tets, points.shape[0])
    names = v.validate_part_names(part_names)
    tpart = v.validate_tet_part(tet_part, tet.shape[0], len(names))
    return points, tet, names, tpart, v.validate_nodes(nodes_x_m, names)


def _plane_rows(nodes: dict, names, tpart):
    """(components, plane position of every row, row offsets of the components): the beam nodes
    of all components one after the other; each component must have tetrahedra."""
    components = tuple(nodes)
    x_all = np.concatenate([nodes[c] for c in components])
    row_offsets = np.concatenate([[0], np.cumsum([nodes[c].size for c in components])])
    for name in components:
        if not np.any(tpart == names.index(name)):
            raise ReductionError(f"component {name!r} has no tetrahedra in the mesh (tet_part never equals its index)")
    return components, x_all, row_offsets


def _snap_tolerance(X: np.ndarray, snap_tol_m: float | None) -> float:
    """The snapping distance [m]: as given (checked), else :data:`SNAP_REL` of the mesh's extent along x."""
    if snap_tol_m is None:
        snap_tol_m = SNAP_REL * max(float(np.ptp(X)), float(np.abs(X).max()), np.finfo(float).tiny)
    v.check_snap_tol(snap_tol_m)
    return float(snap_tol_m)


def _cuts_with_area(tv, pair_row, X, x_all, tol):
    """(vertices, row, signed distances to the plane, pattern code) of the cuts that have area:
    each vertex below, on or above the plane gives the pattern of :mod:`reduce.cut_table`; a face
    lying on the plane is kept once (it belongs to the tetrahedra on both sides)."""
    d = X[tv] - x_all[pair_row, None]
    # side of each vertex: 0 below, 1 on (within tol), 2 above
    side = (d >= -tol).view(np.int8) + (d > tol).view(np.int8)
    # the pattern code of cut_table (weights 1, 3, 9, 27); at most 80, so int8 holds it
    code = side[:, 0] + 3 * side[:, 1] + 9 * side[:, 2] + 27 * side[:, 3]
    kind = KIND[code]
    keep = kind != NONE
    face = np.flatnonzero(kind == FACE)
    if face.size:
        # a face on the plane inside the component belongs to the tetrahedra on both sides: once
        on_local = EDGES[code[face], :3, 0]
        verts = np.sort(np.take_along_axis(tv[face], on_local, axis=1), axis=1)
        key = np.column_stack([pair_row[face], verts])
        _, first = np.unique(key, axis=0, return_index=True)
        keep[face] = False
        keep[face[first]] = True
    return tv[keep], pair_row[keep], d[keep], code[keep]


def _polygons(points, tv, d, code):
    """(node_a, node_b, t, triangle areas) of each cut polygon: its four points on the edges of
    the cut's pattern, p = p_a + t (p_b - p_a), and the areas of its triangles (p0, p1, p2) and
    (p0, p2, p3) in the plane."""
    local = EDGES[code]
    la, lb = local[..., 0], local[..., 1]
    rows = np.arange(tv.shape[0])[:, None]
    node_a, node_b = tv[rows, la], tv[rows, lb]
    da, db = d[rows, la], d[rows, lb]
    # on an edge from below to above, x_a + t (x_b - x_a) = x0 for t = d_a / (d_a - d_b), in (0, 1)
    t = np.divide(da, da - db, out=np.zeros_like(da), where=la != lb)
    Y, Z = points[:, 1], points[:, 2]
    ya, za = Y[node_a], Z[node_a]
    y = ya + t * (Y[node_b] - ya)
    z = za + t * (Z[node_b] - za)
    tri_area = np.column_stack([_tri_area(y, z, 1, 2), _tri_area(y, z, 2, 3)])
    return node_a, node_b, t, tri_area


def _check_sections(area, x_all, row_offsets, components, names, X, tet, tpart) -> None:
    """Every beam node's plane cuts its component with positive area; the error names the first
    that does not, with the component's extent along x."""
    empty = np.flatnonzero(~(area > 0))
    if empty.size:
        r = int(empty[0])
        k = int(np.searchsorted(row_offsets, r, side="right") - 1)
        name = components[k]
        span = X[tet[tpart == names.index(name)]]
        lo_x, hi_x = float(span.min()), float(span.max())
        raise ReductionError(
            f"beam node {r - row_offsets[k]} of component {name!r} at x = {float(x_all[r])!r} m cuts no tetrahedron of "
            f"{name!r} with positive area (the component spans x = {lo_x!r} .. {hi_x!r} m)"
        )


def _tri_area(y: np.ndarray, z: np.ndarray, i: int, j: int) -> np.ndarray:
    """Areas of the triangles (p0, p_i, p_j) of each polygon, from (P, 4) point coordinates [m^2]."""
    return 0.5 * np.abs((y[:, i] - y[:, 0]) * (z[:, j] - z[:, 0]) - (z[:, i] - z[:, 0]) * (y[:, j] - y[:, 0]))


def reduce_field(
    points_m, tets, T_C, tet_part, part_names, nodes_x_m, snap_tol_m: float | None = None
) -> ReducedTemperatures:
    """Reduce a nodal temperature field onto the beam nodes of each component.

    For every component and each of its nodes x_i, the component's tetrahedra are cut by the plane
    x = x_i and the P1 field is integrated exactly over the cut (reference section 4.4).

    Parameters
    ----------
    points_m : array_like, shape (N, 3)
        node coordinates [m], x along the screw axis.
    tets : array_like of int, shape (M, 4)
        node indices of each tetrahedron.
    T_C : array_like, shape (N,)
        nodal temperatures [degC].
    tet_part : array_like of int, shape (M,)
        index into ``part_names`` of each tetrahedron.
    part_names : sequence of str
        component names.
    nodes_x_m : mapping of str to array_like, shape (n_i,)
        beam node positions [m] per component, strictly increasing.
    snap_tol_m : float, optional
        see :func:`cut_planes`.

    Returns
    -------
    ReducedTemperatures
        per component and node: x_m, T_mean_C, area_m2, T_min_C, T_max_C, T_std_K.

    Raises
    ------
    ReductionError
        see :func:`cut_planes`; also a field of the wrong shape or with non-finite values.

    Notes
    -----
    The section at a node is that of the closed component (module docstring of
    :mod:`reduce.planes`): at an end face it is the end face itself.  Inputs are not modified.
    To reduce several fields on one mesh, call :func:`cut_planes` once and
    :meth:`PlaneCuts.reduce` per field.
    """
    cuts = cut_planes(points_m, tets, tet_part, part_names, nodes_x_m, snap_tol_m)
    return cuts.reduce(T_C)
