"""The analytic test bodies: solid cylinder (with a band) and coaxial cylinder + tube."""

import numpy as np
import pytest

from fem3d.mesh import MeshingError, mesh_coaxial, mesh_cylinder


def _polygon_deficit_bound(h, R):
    """Relative area deficit of a circle inscribed by chords up to 1.5 h: 1 - sin(t)/t ~ t^2/6."""
    t = 1.5 * h / R
    return t * t / 6.0


@pytest.fixture(scope="module")
def cyl():
    return mesh_cylinder(0.02, 1.0, 0.008, band_m=(0.45, 0.55))


@pytest.fixture(scope="module")
def coax():
    return mesh_coaxial(0.02, 0.035, 0.2, 0.006)


def test_cylinder_volume_and_areas(cyl):
    R, L, h = 0.02, 1.0, 0.008
    deficit = 1.0 - cyl.tet_volumes_m3().sum() / (np.pi * R**2 * L)
    assert 0.0 < deficit < _polygon_deficit_bound(h, R)
    side = cyl.facet_areas_m2("side").sum() / (2 * np.pi * R * L)
    band = cyl.facet_areas_m2("band").sum() / (2 * np.pi * R * 0.1)
    for ratio in (side, band):
        assert 0.0 < 1.0 - ratio < _polygon_deficit_bound(h, R)
    for end in ("end0", "end1"):
        assert 0.0 < 1.0 - cyl.facet_areas_m2(end).sum() / (np.pi * R**2) < _polygon_deficit_bound(h, R)


def test_cylinder_roles_lie_on_their_surfaces(cyl):
    p = cyl.points_m
    r = np.hypot(p[:, 1], p[:, 2])
    assert np.allclose(r[cyl.facets["side"]], 0.02, atol=1e-12)
    assert np.allclose(p[cyl.facets["end0"], 0], 0.0, atol=1e-12)
    assert np.allclose(p[cyl.facets["end1"], 0], 1.0, atol=1e-12)
    xb = p[cyl.facets["band"], 0]
    assert xb.min() == pytest.approx(0.45, abs=1e-12) and xb.max() == pytest.approx(0.55, abs=1e-12)
    # the band is a subset of the side
    side = {tuple(f) for f in np.sort(cyl.facets["side"], axis=1)}
    assert all(tuple(f) in side for f in np.sort(cyl.facets["band"], axis=1))
    assert cyl.part_names == ("cyl",) and (cyl.tet_volumes_m3() > 0).all()


def test_coaxial_parts_interface(coax):
    a, b, L = 0.02, 0.035, 0.2
    assert coax.part_names == ("inner", "outer")
    vin = coax.tet_volumes_m3()[coax.tet_part == 0].sum()
    vout = coax.tet_volumes_m3()[coax.tet_part == 1].sum()
    assert 0.0 < 1 - vin / (np.pi * a * a * L) < _polygon_deficit_bound(0.006, a)
    assert abs(1 - vout / (np.pi * (b * b - a * a) * L)) < _polygon_deficit_bound(0.006, a)
    # no shared node between the parts: they are joined by a conductance only
    nin = np.unique(coax.tets[coax.tet_part == 0])
    nout = np.unique(coax.tets[coax.tet_part == 1])
    assert np.intersect1d(nin, nout).size == 0
    (iface,) = coax.interfaces
    assert (iface.outer_role, iface.inner_role) == ("outer_bore", "inner_surface")
    assert np.array_equal(np.sort(iface.outer_nodes), np.unique(coax.facets["outer_bore"]))
    assert np.array_equal(np.sort(iface.inner_nodes), np.unique(coax.facets["inner_surface"]))
    assert np.abs(coax.points_m[iface.outer_nodes] - coax.points_m[iface.inner_nodes]).max() < 1e-12
    # mapping outer facets through the pairing gives the inner facets
    m = np.full(coax.n_nodes, -1)
    m[iface.outer_nodes] = iface.inner_nodes
    mapped = {tuple(f) for f in np.sort(m[coax.facets["outer_bore"]], axis=1)}
    assert mapped == {tuple(f) for f in np.sort(coax.facets["inner_surface"], axis=1)}
    r = np.hypot(coax.points_m[:, 1], coax.points_m[:, 2])
    assert np.allclose(r[coax.facets["outer_side"]], b, atol=1e-12)
    for role, part, x in [("inner_end0", 0, 0.0), ("inner_end1", 0, L), ("outer_end0", 1, 0.0), ("outer_end1", 1, L)]:
        assert np.allclose(coax.points_m[coax.facets[role], 0], x, atol=1e-12)
        assert np.isin(coax.facets[role], coax.tets[coax.tet_part == part]).all()


def test_reproducible():
    m1 = mesh_cylinder(0.01, 0.1, 0.005)
    m2 = mesh_cylinder(0.01, 0.1, 0.005)
    assert np.array_equal(m1.points_m, m2.points_m) and np.array_equal(m1.tets, m2.tets)


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: mesh_cylinder(-0.01, 1.0, 0.01), "radius_m"),
        (lambda: mesh_cylinder(0.01, 1.0, 0.0), "size_m"),
        (lambda: mesh_cylinder(0.01, 1.0, 0.01, band_m=(0.6, 0.5)), "band_m"),
        (lambda: mesh_cylinder(0.01, 1.0, 0.01, band_m=(0.0, 0.5)), "band_m"),
        (lambda: mesh_coaxial(0.03, 0.02, 0.1, 0.01), "outer_radius_m"),
        (lambda: mesh_coaxial(0.01, 0.02, float("nan"), 0.01), "length_m"),
    ],
)
def test_bad_input_names_the_argument(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def test_meshing_error_is_runtime_error():
    assert issubclass(MeshingError, RuntimeError)


def test_volume_deficit_converges_at_second_order():
    """Chords inscribed in the circle miss t^2/6 of the area (t = h/R): halving h quarters it."""
    R, L = 0.02, 0.05
    sizes = [0.008, 0.004, 0.002]
    deficits = [1 - mesh_cylinder(R, L, h).tet_volumes_m3().sum() / (np.pi * R * R * L) for h in sizes]
    order = np.polyfit(np.log(sizes), np.log(deficits), 1)[0]
    assert order == pytest.approx(2.0, abs=0.3)
