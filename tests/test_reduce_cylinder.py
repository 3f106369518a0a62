"""Plane sections of gmsh tetra meshes of cylinders against closed forms and the boundary.

Independent reference: the section polygon of the meshed solid is bounded by the cuts of the mesh's
boundary triangles with the plane.  Its area, centroid and second moments follow from the
divergence theorem on those boundary segments alone (``int_S div F dA = oint F.n ds``), without
any of the interior tetrahedra the reduction cuts.  For a P1 field that is linear in space the
mean, std, min and max on the section are then closed forms of these moments.
"""

from __future__ import annotations

import gmsh
import numpy as np
import pytest

from reduce import reduce_field

R, L = 0.02, 0.04  # m


def _gmsh_tets():
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    index = np.full(int(tags.max()) + 1, -1)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    tets, parts = [], []
    for k, (_, vol) in enumerate(gmsh.model.getEntities(3)):
        _, _, nodes = gmsh.model.mesh.getElements(3, vol)
        t = index[np.asarray(nodes[0], dtype=np.int64)].reshape(-1, 4)
        tets.append(t)
        parts.append(np.full(t.shape[0], k))
    return xyz.reshape(-1, 3), np.concatenate(tets), np.concatenate(parts)


def mesh_cylinders(h: float, pieces=((0.0, L, R),), bore: float | None = None):
    """Tetra mesh (points_m, tets, gmsh volume index per tet) of coaxial cylinders (x0, x1, radius)
    along x, fragmented so that they share nodes; ``bore`` cuts a coaxial hole of that radius
    through a single piece."""
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.add("cyl")
        vols = [(3, gmsh.model.occ.addCylinder(x0, 0, 0, x1 - x0, 0, 0, r)) for x0, x1, r in pieces]
        if bore is not None:
            ((x0, x1, _),) = pieces
            gmsh.model.occ.cut(vols, [(3, gmsh.model.occ.addCylinder(x0, 0, 0, x1 - x0, 0, 0, bore))])
        elif len(vols) > 1:
            gmsh.model.occ.fragment(vols[:1], vols[1:])
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MeshSizeMin", h)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.mesh.generate(3)
        return _gmsh_tets()
    finally:
        gmsh.finalize()


def boundary_faces(points, tets):
    """Triangles that belong to exactly one tetrahedron (K, 3) and their outward normals (K, 3)."""
    local = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])  # face k is opposite vertex k
    faces = np.sort(tets[:, local].reshape(-1, 3), axis=1)
    uniq, first, count = np.unique(faces, axis=0, return_index=True, return_counts=True)
    faces, first = uniq[count == 1], first[count == 1]
    opposite = tets[first // 4, first % 4]
    p = points[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n *= np.sign(np.einsum("ij,ij->i", n, p[:, 0] - points[opposite]))[:, None]
    return faces, n


def boundary_moments(points, boundary, x0):
    """Area, first and second moments of the section at x0, from the boundary segments alone.

    Returns (A, Sy, Sz, Syy, Syz, Szz, segment end points (S, 2, 2)).  Each segment's outward
    normal in the plane follows the outward normal of the boundary triangle it comes from.
    """
    faces, normal = boundary
    d = points[faces, 0] - x0
    below, on, above = d < 0, d == 0, d > 0
    segs, outward = [], []
    # one vertex alone on one side: the two points on its two edges
    for lone_side, other_side in ((below, above), (above, below)):
        sel = np.flatnonzero((lone_side.sum(1) == 1) & (other_side.sum(1) == 2))
        if sel.size:
            i = np.argmax(lone_side[sel], axis=1)
            j, k = (i + 1) % 3, (i + 2) % 3
            ends = [_edge_point(points, faces, d, sel, i, j), _edge_point(points, faces, d, sel, i, k)]
            segs.append(np.stack(ends, 1))
            outward.append(normal[sel])
    # one vertex on the plane, the other two on opposite sides
    sel = np.flatnonzero((on.sum(1) == 1) & (below.sum(1) == 1) & (above.sum(1) == 1))
    if sel.size:
        i, j, k = np.argmax(on[sel], 1), np.argmax(below[sel], 1), np.argmax(above[sel], 1)
        segs.append(np.stack([points[faces[sel, i]][:, 1:], _edge_point(points, faces, d, sel, j, k)], 1))
        outward.append(normal[sel])
    # an edge on the plane: shared by two boundary triangles (or one, the other lying in the plane)
    sel = np.flatnonzero(on.sum(1) == 2)
    if sel.size:
        edge = np.sort(np.where(on[sel], faces[sel], -1), axis=1)[:, 1:]
        edge, first = np.unique(edge, axis=0, return_index=True)
        segs.append(points[edge][:, :, 1:])
        outward.append(normal[sel[first]])
    seg, outward = np.concatenate(segs), np.concatenate(outward)[:, 1:]
    r1, r2 = seg[:, 0], seg[:, 1]
    m = np.column_stack([r2[:, 1] - r1[:, 1], -(r2[:, 0] - r1[:, 0])])
    m *= np.sign(np.einsum("ij,ij->i", m, outward))[:, None]
    g = 0.5 + np.array([-1, 1]) / (2 * np.sqrt(3))  # 2-point Gauss-Legendre on [0, 1], exact to cubics
    y = r1[:, 0, None] + g * (r2[:, 0] - r1[:, 0])[:, None]
    z = r1[:, 1, None] + g * (r2[:, 1] - r1[:, 1])[:, None]
    mean = lambda f: f.mean(axis=1)  # noqa: E731
    A = 0.5 * np.sum(np.einsum("ij,ij->i", r1, m))
    Sy, Sz = np.sum(m[:, 0] * mean(y**2 / 2)), np.sum(m[:, 1] * mean(z**2 / 2))
    Syy, Szz = np.sum(m[:, 0] * mean(y**3 / 3)), np.sum(m[:, 1] * mean(z**3 / 3))
    Syz = np.sum(m[:, 0] * mean(y**2 * z / 2))
    return A, Sy, Sz, Syy, Syz, Szz, seg


def _edge_point(points, faces, d, sel, i, j):
    a, b = faces[sel, i], faces[sel, j]
    t = (d[sel, i] / (d[sel, i] - d[sel, j]))[:, None]
    return points[a, 1:] + t * (points[b, 1:] - points[a, 1:])


def planes(points, n_random=7, n_nodes=6, seed=0):
    """Strictly increasing plane positions: random, exactly through mesh nodes, and both end faces."""
    rng = np.random.default_rng(seed)
    x = points[:, 0]
    inner = np.unique(x[(x > 0) & (x < L)])
    through = rng.choice(inner, n_nodes, replace=False)
    return np.unique(np.concatenate([[0.0, L], rng.uniform(0, L, n_random), through]))


@pytest.fixture(
    scope="module", params=[(R / 1.5, None), (R / 4, None), (R / 4, 0.5 * R)], ids=["coarse", "fine", "hollow"]
)
def cylinder(request):
    h, bore = request.param
    points, tets, _ = mesh_cylinders(h, bore=bore)
    return points, tets, np.pi * (R**2 - (bore or 0.0) ** 2)


LINEAR = [(20.0, 150.0, 0.0, 0.0), (20.0, -80.0, 400.0, -250.0), (-3.0, 0.0, 0.0, 1e3)]


@pytest.mark.parametrize("a,b,c,e", LINEAR)
def test_linear_field_exact(cylinder, a, b, c, e):
    """T = a + b x + c y + e z: mean a + b x_i + c y_c + e z_c, std from the central second moments,
    min/max on the boundary vertices; the area is the boundary polygon's, all to 1e-12."""
    points, tets, nominal_area = cylinder
    xs = planes(points)
    T = a + points @ np.array([b, c, e])
    res = reduce_field(points, tets, T, np.zeros(len(tets), int), ("screw",), {"screw": xs})
    sec = res.component("screw")
    faces = boundary_faces(points, tets)
    scale = abs(a) + abs(b) * L + (abs(c) + abs(e)) * R
    for i, x0 in enumerate(xs):
        A, Sy, Sz, Syy, Syz, Szz, seg = boundary_moments(points, faces, x0)
        yc, zc = Sy / A, Sz / A
        var = c * c * (Syy / A - yc**2) + 2 * c * e * (Syz / A - yc * zc) + e * e * (Szz / A - zc**2)
        Tb = a + b * x0 + c * seg[..., 0] + e * seg[..., 1]
        assert sec.area_m2[i] == pytest.approx(A, rel=1e-12, abs=0)
        assert abs(sec.T_mean_C[i] - (a + b * x0 + c * yc + e * zc)) <= 1e-12 * scale
        assert sec.T_std_K[i] == pytest.approx(np.sqrt(max(var, 0.0)), rel=1e-9, abs=1e-12 * scale)
        assert abs(sec.T_min_C[i] - Tb.min()) <= 1e-12 * scale
        assert abs(sec.T_max_C[i] - Tb.max()) <= 1e-12 * scale
    np.testing.assert_allclose(sec.area_m2, nominal_area, rtol=0.1)  # the polygon approximates the disc or ring
    if c == e == 0:
        # the statement: T = a + b x has mean a + b x_i at every plane, relative 1e-12
        np.testing.assert_allclose(sec.T_mean_C, a + b * xs, rtol=1e-12, atol=0)


def test_end_face_is_the_face_itself(cylinder):
    """At x = 0 and x = L the section is the end face: the mesh triangles lying in it."""
    points, tets, _ = cylinder
    faces, _ = boundary_faces(points, tets)
    res = reduce_field(points, tets, points[:, 1] ** 2, np.zeros(len(tets), int), ("s",), {"s": np.array([0.0, L])})
    for i, x0 in enumerate((0.0, L)):
        tri = faces[np.all(points[faces, 0] == x0, axis=1)]
        p = points[tri][..., 1:]
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        y = p[..., 0]
        # int of the P1 field over each face triangle: area times the vertex mean
        assert res.area_m2[i] == pytest.approx(area.sum(), rel=1e-12)
        assert res.T_mean_C[i] == pytest.approx(np.sum(area * (y**2).mean(1)) / area.sum(), rel=1e-12)


def test_radial_field_converges_second_order():
    """T = r^2 (P1 interpolant): area -> pi R^2 and mean -> R^2 / 2 at second order in h; at every
    h the area equals the boundary polygon's to 1e-12."""
    hs = np.array([R / 2, R / 4, R / 8, R / 16])
    xs = np.linspace(0.1 * L, 0.9 * L, 9)
    err_area, err_mean = [], []
    for h in hs:
        points, tets, _ = mesh_cylinders(h)
        T = points[:, 1] ** 2 + points[:, 2] ** 2
        res = reduce_field(points, tets, T, np.zeros(len(tets), int), ("s",), {"s": xs})
        faces = boundary_faces(points, tets)
        A_h = np.array([boundary_moments(points, faces, x0)[0] for x0 in xs])
        np.testing.assert_allclose(res.area_m2, A_h, rtol=1e-12)
        err_area.append(np.mean(np.abs(res.area_m2 / (np.pi * R**2) - 1)))
        err_mean.append(np.mean(np.abs(res.T_mean_C / (R**2 / 2) - 1)))
    order_area = np.polyfit(np.log(hs), np.log(err_area), 1)[0]
    order_mean = np.polyfit(np.log(hs), np.log(err_mean), 1)[0]
    assert order_area == pytest.approx(2.0, abs=0.3), err_area
    assert order_mean == pytest.approx(2.0, abs=0.3), err_mean
    assert err_area[-1] < 5e-3 and err_mean[-1] < 5e-3


def test_step_section_takes_the_larger_side():
    """A flange (radius 1.5 R on 0..L/4) fused to a shaft: at the step x = L/4 the closed
    component's section is the flange's end face, i.e. the left limit; inside each piece the
    sections match the pieces' own reductions."""
    x_step = L / 4
    points, tets, vol = mesh_cylinders(R / 3, pieces=((0.0, x_step, 1.5 * R), (x_step, L, R)))
    one = np.zeros(len(tets), int)
    T = 5.0 + 300.0 * points[:, 0] + 200.0 * points[:, 1]
    res = reduce_field(points, tets, T, one, ("nut",), {"nut": np.array([x_step])})
    flange = reduce_field(points, tets[vol == 0], T, one[vol == 0], ("nut",), {"nut": np.array([x_step])})
    assert res.area_m2[0] == pytest.approx(flange.area_m2[0], rel=1e-12)
    assert res.T_mean_C[0] == pytest.approx(flange.T_mean_C[0], rel=1e-12)
    assert res.area_m2[0] == pytest.approx(np.pi * (1.5 * R) ** 2, rel=0.05)


def test_components_add_up():
    """A shaft inside a sleeve (two components sharing nodes): each is cut separately, and the two
    sections together are the section of the union, in area and in heat content."""
    points, tets, vol = mesh_cylinders(R / 3, pieces=((0.0, L, 1.6 * R), (0.25 * L, 0.75 * L, R)))
    xs_shaft = np.linspace(0.3 * L, 0.7 * L, 5)
    T = 30.0 + 1e4 * points[:, 1] ** 2 - 500.0 * points[:, 0]
    # the fragmented volume whose nodes all lie within R is the shaft, the rest is the sleeve
    r_tet = np.hypot(points[tets, 1], points[tets, 2]).max(axis=1)
    r_vol = np.array([r_tet[vol == k].max() for k in range(vol.max() + 1)])
    assert np.sum(r_vol <= R * (1 + 1e-9)) == 1
    part = np.where(r_vol[vol] <= R * (1 + 1e-9), 0, 1)
    split = reduce_field(points, tets, T, part, ("screw", "sleeve"), {"screw": xs_shaft, "sleeve": xs_shaft})
    union = reduce_field(points, tets, T, np.zeros(len(tets), int), ("all",), {"all": xs_shaft})
    s, n = split.component("screw"), split.component("sleeve")
    np.testing.assert_allclose(s.area_m2 + n.area_m2, union.area_m2, rtol=1e-12)
    heat = s.area_m2 * s.T_mean_C + n.area_m2 * n.T_mean_C
    np.testing.assert_allclose(heat, union.area_m2 * union.T_mean_C, rtol=1e-12)
    np.testing.assert_allclose(np.minimum(s.T_min_C, n.T_min_C), union.T_min_C, rtol=1e-14)
    np.testing.assert_allclose(s.area_m2, np.pi * R**2, rtol=0.05)
