"""Sensors as the bench has them: surface points of the 3D field, the two-point displacement
reading and its fixture."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from skfem import Basis, ElementTetP1, MeshTet

import ballscrew
import beam
from ballscrew import spec as specmod
from ballscrew.errors import InputError
from cad.sensors import sensor_point_mm
from fem3d.probe import probe

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "reference_bench.toml"


@pytest.fixture(scope="module")
def coarse(bench_spec):
    return bench_spec.with_value("mesh.size_mm", 14.0).with_value("mesh.nut_size_mm", 6.0)


def test_probe_reproduces_a_linear_field_exactly(coarse_bench_mesh):
    """P1 interpolation is exact for a linear field: T = 3 + 20 x - 7 y + 11 z at interior points."""
    m = coarse_bench_mesh
    rng = np.random.default_rng(3)
    tets = m.tets[m.tet_part == m.part_index("nut2")][rng.choice(500, 20, replace=False)]
    lam = rng.dirichlet(np.ones(4), size=20)
    pts = np.einsum("nk,nkd->nd", lam, m.points_m[tets])
    field = 3.0 + m.points_m @ np.array([20.0, -7.0, 11.0])
    pr = probe(m, pts, ["nut2"] * 20)
    exact = 3.0 + pts @ np.array([20.0, -7.0, 11.0])
    assert np.max(np.abs(pr.values(field) - exact)) < 1e-12
    assert np.max(pr.distance_m) < 1e-12


def test_probe_rejects_a_point_off_its_part(coarse_bench_mesh):
    with pytest.raises(InputError, match=r"sensor 'x'.*off nut1"):
        probe(coarse_bench_mesh, [[0.1, 0.0, 0.0]], ["nut1"], names=["sensor 'x'"])


def test_surface_points_follow_the_geometry(bench_spec):
    by_name = {s.name: s for s in bench_spec.sensors.temperature}
    assert sensor_point_mm(bench_spec, by_name["screw_200"]) == pytest.approx((200.0, 0.0, 19.7))
    assert sensor_point_mm(bench_spec, by_name["nut1"]) == pytest.approx((428.0, 0.0, 46.5))  # the flange, D 93
    assert sensor_point_mm(bench_spec, by_name["table_bottom"]) == pytest.approx((470.0, 0.0, -45.0))
    mean = specmod.model.TemperatureSensor("m", "screw", 200.0)
    assert sensor_point_mm(bench_spec, mean) is None


def test_a_sensor_on_the_table_under_the_heat_mat_reads_the_field_there(coarse):
    """With the 20 W heat mat of the reference's section 6.2 the table's top face is warmer than its
    cross-section mean; the sensor reads the point.  The point value is checked against
    scikit-fem's own P1 probe of the table's elements (an independent point location)."""
    s = coarse.with_value("operation.heat_pad_W", 20.0)
    r = ballscrew.run(s, cache_dir=None, render=False)
    rows = {row["sensor"]: row for row in r.sensors}
    top = rows["table_top"]
    c = r.reduced.component("table")
    mean = float(np.interp(top["x_mm"] * 1e-3, c.x_m, c.T_mean_C))
    print(f"\ntable top under the heat mat: point {top['T_C']:.3f} C, section mean {mean:.3f} C")
    assert top["reads"] == "surface point" and top["T_C"] > mean + 0.8
    m = r.mesh
    tab = m.tets[m.tet_part == m.part_index("table")]
    used, local = np.unique(tab, return_inverse=True)
    sub = MeshTet(m.points_m[used].T, local.reshape(tab.shape).T)
    P = Basis(sub, ElementTetP1()).probes(np.array([[0.470], [0.0], [0.060]]))
    assert float((P @ r.T_C[used])[0]) == pytest.approx(top["T_C"], abs=1e-9)


def test_fixture_growth_is_alpha_L_dT(bench_spec):
    """A 120 mm steel fixture 4 K above the reference shifts the reading by -alpha L dT, exactly,
    at every load step (the head on nut 1 lies at +x of the mount)."""
    s = bench_spec.with_value("sensors.displacement.fixture_length_mm", 120.0).with_value(
        "sensors.displacement.screw_x_mm", 300.0
    )
    lay = beam.layout(s)
    cold = beam.solve(s, None, lay)
    warm = beam.solve(s, None, lay, fixture_dT_K=4.0)
    alpha = s.material_of("screw").thermal_expansion_per_K
    expected_um = -alpha * 0.120 * 4.0 * 1e6
    assert np.allclose(warm.displacement_um - cold.displacement_um, expected_um, atol=1e-12, rtol=0)
    assert warm.sensor["zero_um"] == pytest.approx(expected_um, rel=1e-15)


def test_the_screw_side_point_changes_the_reading(bench_spec, capsys):
    """The reading at the flange (428 mm) includes nut 1's body and the screw between the sensor and
    the balls; at the centre of nut 1's ball zone it does not.  At -2.5 kN: 2.13 um against 1.44 um."""
    r = beam.solve(bench_spec, None)
    i = list(bench_spec.loads.force_N).index(-2500.0)
    with capsys.disabled():
        print(
            f"\nreading at -2.5 kN: flange {r.displacement_um[i]:.3f} um, "
            f"ball centre {r.displacement_ball_centre_um[i]:.3f} um"
        )
    assert r.displacement_um[i] == pytest.approx(-2.13, abs=0.01)
    assert r.displacement_ball_centre_um[i] == pytest.approx(-1.44, abs=0.01)
    moved = bench_spec.with_value("sensors.displacement.screw_x_mm", 470.0).with_value(
        "sensors.displacement.nut_x_mm", 470.0
    )
    assert beam.solve(moved, None).displacement_um[i] == pytest.approx(r.displacement_ball_centre_um[i], abs=1e-9)
    got = beam.sensor.reading_um(r.node_x_mm, r.node_displacement_um, 470.0, 470.0)
    assert got[i] == pytest.approx(r.displacement_ball_centre_um[i], abs=1e-9)


def test_old_sensor_key_gets_a_migration_message(bench_spec):
    data = tomllib.loads(EXAMPLE.read_text())
    data["sensors"]["displacement_x_mm"] = 428.0
    with pytest.raises(specmod.SpecError, match="sensors.displacement"):
        specmod.spec_from_dict(data)
