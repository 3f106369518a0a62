"""Plane sections on meshes built with numpy: one tetrahedron, a structured box whose faces lie in
the planes, a jittered box; conservation in x; input validation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from reduce import PlaneCuts, ReductionError, cut_planes, reduce_field

UNIT_TET = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


def box_mesh(nx, ny, nz, size=(0.3, 0.04, 0.05), jitter=0.0, seed=0):
    """Kuhn (Freudenthal) split of a grid of boxes into 6 tetrahedra each; conforming.

    Interior nodes are moved by up to ``jitter`` of a cell along every axis (boundary nodes keep
    the box's faces).  Returns points_m (N, 3) and tets (M, 4).
    """
    axes = [np.linspace(0.0, s, n + 1) for s, n in zip(size, (nx, ny, nz))]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    shape = np.array([nx + 1, ny + 1, nz + 1])
    if jitter:
        rng = np.random.default_rng(seed)
        cell = np.array(size) / np.array([nx, ny, nz])
        ijk = np.stack(np.unravel_index(np.arange(len(grid)), shape), axis=1)
        interior = (ijk > 0) & (ijk < shape - 1)
        grid = grid + interior * rng.uniform(-jitter, jitter, grid.shape) * cell
    corner = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1).reshape(-1, 1, 3)
    tets = []
    for perm in itertools.permutations(range(3)):
        steps = np.zeros((4, 3), dtype=int)
        for k, axis in enumerate(perm):
            steps[k + 1 :, axis] += 1
        tets.append(np.ravel_multi_index(tuple((corner + steps).transpose(2, 0, 1)), shape))
    return grid, np.concatenate(tets)


def volume_and_moments(points, tets, T):
    """Exact int dV, int T dV and int T^2 dV of a P1 field: int l_i l_j dV = V (1 + d_ij) / 20."""
    p = points[tets]
    vol = np.abs(np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])) / 6
    t = T[tets]
    return vol.sum(), np.sum(vol * t.mean(1)), np.sum(vol * (np.sum(t**2, 1) + t.sum(1) ** 2) / 20)


# ---- one tetrahedron -------------------------------------------------------------------------


@pytest.mark.parametrize("x0", [0.0, 1e-3, 0.25, 0.5, 0.9, 1 - 1e-6])
def test_single_tet_closed_form(x0):
    """Corner tetrahedron cut at x0: a right triangle with legs s = 1 - x0.  T = 2 + 3x - 4y + z:
    area s^2/2, centroid (s/3, s/3), central second moments s^4/36 and product -s^4/72."""
    T = 2 + UNIT_TET @ np.array([3.0, -4.0, 1.0])
    res = reduce_field(UNIT_TET, np.array([[0, 1, 2, 3]]), T, np.array([0]), ("p",), {"p": np.array([x0])})
    s = 1 - x0
    A = s * s / 2
    var = ((16 + 1) * s**4 / 36 + 2 * (-4) * 1 * (-(s**4) / 72)) / A
    assert res.area_m2[0] == pytest.approx(A, rel=1e-13)
    assert res.T_mean_C[0] == pytest.approx(2 + 3 * x0 + (-4 + 1) * s / 3, rel=1e-13)
    assert res.T_std_K[0] == pytest.approx(np.sqrt(var), rel=1e-12)
    assert res.T_min_C[0] == pytest.approx(2 + 3 * x0 - 4 * s, rel=1e-13)
    assert res.T_max_C[0] == pytest.approx(2 + 3 * x0 + s, rel=1e-13)


@pytest.mark.parametrize("order", list(itertools.permutations(range(4))))
def test_single_tet_any_vertex_order(order):
    """The cut does not depend on how the vertices are numbered (every sign pattern's table entry)."""
    tet = np.array([order])
    xs = np.array([0.0, 0.3, 0.7])
    res = reduce_field(UNIT_TET, tet, UNIT_TET[:, 1], np.array([0]), ("p",), {"p": xs})
    np.testing.assert_allclose(res.area_m2, (1 - xs) ** 2 / 2, rtol=1e-13)
    np.testing.assert_allclose(res.T_mean_C, (1 - xs) / 3, rtol=1e-13)


def test_general_tet_area_integrates_to_volume():
    """A tetrahedron with four distinct x: A(x) is quadratic between vertex levels, so 3-point
    Gauss on each of the three intervals integrates it exactly to the volume, and A T_mean to int T dV."""
    P = np.array([[0.1, 0.0, 0.0], [0.45, 0.3, -0.1], [0.8, -0.2, 0.4], [1.3, 0.5, 0.6]])
    T = np.array([10.0, -4.0, 7.0, 1.5])
    g, w = np.polynomial.legendre.leggauss(3)
    xs, ws = [], []
    for a, b in zip(P[:-1, 0], P[1:, 0]):
        xs.append(0.5 * (a + b) + 0.5 * (b - a) * g)
        ws.append(0.5 * (b - a) * w)
    xs, ws = np.concatenate(xs), np.concatenate(ws)
    res = reduce_field(P, np.array([[0, 1, 2, 3]]), T, np.array([0]), ("p",), {"p": xs})
    V, IT, IT2 = volume_and_moments(P, np.array([[0, 1, 2, 3]]), T)
    assert np.sum(ws * res.area_m2) == pytest.approx(V, rel=1e-13)
    assert np.sum(ws * res.area_m2 * res.T_mean_C) == pytest.approx(IT, rel=1e-13)
    assert np.sum(ws * res.area_m2 * (res.T_std_K**2 + res.T_mean_C**2)) == pytest.approx(IT2, rel=1e-12)


# ---- structured and jittered boxes -----------------------------------------------------------


def test_box_planes_along_faces():
    """Planes on the grid levels lie along faces of the Kuhn mesh (inside and at both ends): the
    section is the full rectangle, each face once; linear T gives its exact mean, std and extremes."""
    W, H = 0.04, 0.05
    points, tets = box_mesh(6, 3, 4, size=(0.3, W, H))
    xs = np.concatenate([np.linspace(0, 0.3, 7), [0.013, 0.21]])
    xs.sort()
    a, b, c, e = 20.0, 40.0, -300.0, 120.0
    T = a + points @ np.array([b, c, e])
    res = reduce_field(points, tets, T, np.zeros(len(tets), int), ("screw",), {"screw": xs})
    np.testing.assert_allclose(res.area_m2, W * H, rtol=1e-13)
    np.testing.assert_allclose(res.T_mean_C, a + b * xs + c * W / 2 + e * H / 2, rtol=1e-13)
    # uniform on a rectangle: var = c^2 W^2 / 12 + e^2 H^2 / 12
    np.testing.assert_allclose(res.T_std_K, np.sqrt((c * W) ** 2 / 12 + (e * H) ** 2 / 12), rtol=1e-12)
    np.testing.assert_allclose(res.T_min_C, a + b * xs + c * W, rtol=1e-13)
    np.testing.assert_allclose(res.T_max_C, a + b * xs + e * H, rtol=1e-13)


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_conservation_along_x(jitter):
    """Between consecutive node x-levels the section's area is quadratic in x, int T dA cubic and
    int T^2 dA quartic, so 3-point Gauss per interval integrates them exactly: the volume,
    int T dV and int T^2 dV of the mesh follow (closed forms per tetrahedron)."""
    points, tets = box_mesh(5, 3, 3, jitter=jitter, seed=3)
    rng = np.random.default_rng(1)
    T = 20 + rng.normal(0, 3, len(points))
    levels = np.unique(points[:, 0])
    g, w = np.polynomial.legendre.leggauss(3)
    a, b = levels[:-1, None], levels[1:, None]
    xs = (0.5 * (a + b) + 0.5 * (b - a) * g).ravel()
    ws = (0.5 * (b - a) * w).ravel()
    res = reduce_field(points, tets, T, np.zeros(len(tets), int), ("s",), {"s": xs})
    V, IT, IT2 = volume_and_moments(points, tets, T)
    assert np.sum(ws * res.area_m2) == pytest.approx(V, rel=1e-12)
    assert np.sum(ws * res.area_m2 * res.T_mean_C) == pytest.approx(IT, rel=1e-12)
    assert np.sum(ws * res.area_m2 * (res.T_std_K**2 + res.T_mean_C**2)) == pytest.approx(IT2, rel=1e-12)
    assert np.all(res.T_min_C <= res.T_mean_C) and np.all(res.T_mean_C <= res.T_max_C)


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_planes_through_nodes_are_limits(jitter):
    """At a plane through mesh nodes the area equals the limit of the quadratic A(x) of either
    neighbouring interval (the box's section is continuous), evaluated from three inner points."""
    points, tets = box_mesh(5, 3, 3, jitter=jitter, seed=5)
    levels = np.unique(points[:, 0])
    k = np.arange(2, len(levels) - 2, 3)
    node_x = levels[k]
    frac = np.array([0.25, 0.5, 0.75])
    left = levels[k - 1, None] + frac * (node_x - levels[k - 1])[:, None]
    right = node_x[:, None] + frac * (levels[k + 1] - node_x)[:, None]
    xs = np.sort(np.concatenate([node_x, left.ravel(), right.ravel()]))
    res = reduce_field(points, tets, points[:, 1], np.zeros(len(tets), int), ("s",), {"s": xs})
    area = dict(zip(xs, res.area_m2))
    for x0, xl, xr in zip(node_x, left, right):
        for side in (xl, xr):
            coef = np.polyfit(side - x0, [area[x] for x in side], 2)
            assert area[x0] == pytest.approx(np.polyval(coef, 0.0), rel=1e-9)


def test_end_faces_written_with_rounding_error_are_snapped():
    """End-face nodes that should lie at x = 0 and x = 0.3 but carry a few ulp of noise (as a mesher
    may write them): with the default snap the end sections are still the full rectangle; with
    snap_tol_m = 0 the tilted face triangles meet the plane in segments and area is lost."""
    points, tets = box_mesh(6, 3, 3, size=(0.3, 0.04, 0.05))
    rng = np.random.default_rng(0)
    for x_end in (0.0, 0.3):
        on = points[:, 0] == x_end
        points[on, 0] += rng.choice([-1, 1], on.sum()) * 2 * np.spacing(0.3)
    xs = np.array([0.0, 0.3])
    part = np.zeros(len(tets), int)
    res = reduce_field(points, tets, points[:, 2], part, ("s",), {"s": xs})
    np.testing.assert_allclose(res.area_m2, 0.04 * 0.05, rtol=1e-12)
    np.testing.assert_allclose(res.T_mean_C, 0.025, rtol=1e-12)
    strict = reduce_field(points, tets, points[:, 2], part, ("s",), {"s": xs}, snap_tol_m=0.0)
    assert np.all(strict.area_m2 < 0.9 * 0.04 * 0.05)


def test_cut_count_grows_with_cut_tets_not_planes_times_tets():
    """The pairs formed are the tetrahedra each plane actually meets (with area), no more."""
    points, tets = box_mesh(20, 3, 3, jitter=0.2, seed=2)
    xs = np.linspace(0.01, 0.29, 40)
    cuts = cut_planes(points, tets, np.zeros(len(tets), int), ("s",), {"s": xs})
    x = points[tets, 0]
    met = (x.min(1)[None] < xs[:, None]) & (x.max(1)[None] > xs[:, None])
    assert isinstance(cuts, PlaneCuts)
    assert cuts.n_cuts == int(met.sum())
    assert cuts.n_cuts < 0.1 * len(tets) * len(xs)


# ---- components, errors, inputs --------------------------------------------------------------


def _two_boxes():
    points, tets = box_mesh(6, 2, 2, size=(0.3, 0.04, 0.04))
    cx = points[tets, 0].mean(1)
    part = np.where(cx < 0.1, 0, np.where(cx < 0.2, 1, 2))
    return points, tets, part, ("nut1", "spacer", "nut2")


def test_components_are_cut_separately():
    """Three components along x: each node sees only its own tetrahedra; at a shared interface
    plane each side's section is its own end face."""
    points, tets, part, names = _two_boxes()
    T = 1.0 + 10 * points[:, 0] + 100 * points[:, 1]
    res = reduce_field(points, tets, T, part, names, {"nut2": np.array([0.2, 0.3]), "nut1": np.array([0.0, 0.05, 0.1])})
    assert res.components == ("nut2", "nut1")
    for name, xs in (("nut1", [0.0, 0.05, 0.1]), ("nut2", [0.2, 0.3])):
        sec = res.component(name)
        np.testing.assert_allclose(sec.x_m, xs)
        np.testing.assert_allclose(sec.area_m2, 0.04 * 0.04, rtol=1e-13)
        np.testing.assert_allclose(sec.T_mean_C, 1 + 10 * np.array(xs) + 100 * 0.02, rtol=1e-13)
        np.testing.assert_array_equal(sec.node, np.arange(len(xs)))


def test_inputs_unchanged():
    points, tets, part, names = _two_boxes()
    T = np.linspace(0, 1, len(points))
    nodes = {"spacer": np.array([0.1, 0.15, 0.2])}
    before = [a.copy() for a in (points, tets, part, T, nodes["spacer"])]
    res = reduce_field(points, tets, T, part, names, nodes)
    for a, b in zip((points, tets, part, T, nodes["spacer"]), before):
        np.testing.assert_array_equal(a, b)
    assert not res.T_mean_C.flags.writeable
    assert not np.shares_memory(res.x_m, nodes["spacer"])


@pytest.mark.parametrize(
    "change, words",
    [
        ({"points_m": np.zeros((5, 2))}, ["points_m", "(N, 3)"]),
        ({"tets": np.array([[0, 1, 2, 99]])}, ["tets", "99"]),
        ({"tets": np.zeros((3, 4))}, ["tets", "integer"]),
        ({"T_C": np.zeros(3)}, ["T_C", "shape"]),
        ({"T_C": "nan"}, ["T_C", "finite", "nan"]),
        ({"tet_part": "short"}, ["tet_part", "shape"]),
        ({"part_names": ("nut1", "nut1", "nut2")}, ["part_names", "unique"]),
        ({"nodes_x_m": {"table": [0.1]}}, ["table", "part_names"]),
        ({"nodes_x_m": {"nut1": [0.05, 0.01]}}, ["nut1", "strictly increasing"]),
        ({"nodes_x_m": {"nut1": [0.05, 0.12]}}, ["nut1", "0.12", "cuts no tetrahedron"]),
        ({"nodes_x_m": {"nut2": [-0.5]}}, ["nut2", "-0.5", "cuts no tetrahedron"]),
        ({"nodes_x_m": {}}, ["nodes_x_m", "non-empty"]),
        ({"snap_tol_m": -1.0}, ["snap_tol_m", "-1.0"]),
    ],
)
def test_bad_input_names_field_and_value(change, words):
    points, tets, part, names = _two_boxes()
    args = dict(
        points_m=points,
        tets=tets,
        T_C=np.ones(len(points)),
        tet_part=part,
        part_names=names,
        nodes_x_m={"nut1": [0.05]},
    )
    if isinstance(change.get("T_C"), str):
        change = {"T_C": np.r_[np.ones(len(points) - 1), np.nan]}
    if isinstance(change.get("tet_part"), str):
        change = {"tet_part": part[:-1]}
    args.update(change)
    with pytest.raises(ReductionError) as err:
        reduce_field(**args)
    for w in words:
        assert w in str(err.value)
    assert isinstance(err.value, ValueError)


def test_plane_touching_only_a_vertex_is_an_error():
    """The plane x = 1 meets the corner tetrahedron only in its apex: no area, so no mean."""
    with pytest.raises(ReductionError, match=r"'tip'.*x = 1\.0 m"):
        reduce_field(UNIT_TET, np.array([[0, 1, 2, 3]]), np.zeros(4), np.array([0]), ("tip",), {"tip": [1.0]})


def test_component_without_tets_is_an_error():
    points, tets, part, names = _two_boxes()
    with pytest.raises(ReductionError, match="'table' has no tetrahedra"):
        reduce_field(points, tets, np.zeros(len(points)), part, names + ("table",), {"table": [0.1]})


def test_cuts_reject_a_field_of_another_mesh():
    points, tets, part, names = _two_boxes()
    cuts = cut_planes(points, tets, part, names, {"nut1": [0.05]})
    with pytest.raises(ReductionError, match=rf"T_C.*\({len(points)},\)"):
        cuts.reduce(np.zeros(len(points) + 1))


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_mean_operator_applies_the_integral_conserving_means(jitter):
    """The sparse mean operator, applied to several fields at once, keeps the conservation along x
    of the test above (the exact int T dV by 3-point Gauss per interval)."""
    points, tets = box_mesh(5, 3, 3, jitter=jitter, seed=7)
    rng = np.random.default_rng(2)
    fields = 20 + rng.normal(0, 3, (len(points), 3))
    levels = np.unique(points[:, 0])
    g, w = np.polynomial.legendre.leggauss(3)
    a, b = levels[:-1, None], levels[1:, None]
    xs = (0.5 * (a + b) + 0.5 * (b - a) * g).ravel()
    ws = (0.5 * (b - a) * w).ravel()
    cuts = cut_planes(points, tets, np.zeros(len(tets), int), ("s",), {"s": xs})
    means = cuts.mean_operator() @ fields
    for k in range(fields.shape[1]):
        _, IT, _ = volume_and_moments(points, tets, fields[:, k])
        assert np.sum(ws * cuts.area_m2 * means[:, k]) == pytest.approx(IT, rel=1e-12)
