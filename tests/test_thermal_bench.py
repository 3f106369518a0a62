"""The thermal solve of examples/reference_bench.toml: heat balance, linearity, effects, outputs."""

from __future__ import annotations

import dataclasses
import json
import math

import meshio
import numpy as np
import pytest

from ballscrew import jsonio
from ballscrew import spec as specmod
from ballscrew.physics import friction as sources
from fem3d.mesh import mesh_spec
from fem3d.problem import Face, Source, ThermalProblem, ThermalProblemError, problem_from_spec
from fem3d.thermal import solve, unit_responses
from fem3d.vtk import write_temperature_vtu


@pytest.fixture(scope="module")
def result(bench_spec, bench_mesh):
    return solve(bench_mesh, problem_from_spec(bench_spec, bench_mesh))


def fixed_h(spec):
    """The spec with fixed film coefficients and radiation off: a linear problem."""
    th = spec.thermal
    conv = dataclasses.replace(th.convection, screw=15.0, nuts=9.0, other=6.0)
    return spec.replace(thermal=dataclasses.replace(th, radiation=False, convection=conv))


def part_nodes(mesh, part):
    return np.unique(mesh.tets[mesh.tet_part == mesh.part_index(part)])


def test_friction_heat_of_preload_state(bench_spec):
    """Q_ns = 2 F_pre / (sin a cos phi) mu r_c omega (eqs. 3.5, 3.6, 3.17), half of it in the nuts."""
    phi = math.atan(10.0 / (math.pi * 40.0))
    F_n = 2 * 4200.0 / (math.sin(math.radians(45.0)) * math.cos(phi))
    Q, share = sources.friction_heat_W(bench_spec)
    assert Q == pytest.approx(F_n * 0.004 * 0.020 * 2 * math.pi * 150.0 / 60.0, rel=1e-12)
    assert share == {"nut1": 0.5, "nut2": 0.5}
    Q2, share2 = sources.friction_heat_W(bench_spec, {"nut1": [300.0, 300.0, 400.0], "nut2": [250.0] * 4})
    assert share2["nut1"] == pytest.approx(0.5) and Q2 == pytest.approx(2000.0 * 0.004 * 0.020 * 2 * math.pi * 2.5)
    Q3, share3 = sources.friction_heat_W(bench_spec, {"nut1": 3000.0, "nut2": 1000.0})
    assert share3 == {"nut1": 0.75, "nut2": 0.25}


def test_friction_torque_curve_interpolated(bench_spec):
    op = dataclasses.replace(
        bench_spec.operation,
        friction_torque=specmod.model.FrictionTorqueCurve(rpm=(0.0, 100.0, 200.0), torque_Nm=(0.2, 0.6, 1.0)),
    )
    Q, _ = sources.friction_heat_W(bench_spec.replace(operation=op))
    assert Q == pytest.approx(0.8 * 2 * math.pi * 150.0 / 60.0, rel=1e-12)


def test_bench_heat_balance_closes(bench_spec, result):
    assert result.converged and result.iterations > 1
    hb = result.heat_balance
    assert abs(hb["relative_mismatch"]) < 1e-6
    assert sum(hb["sources_W"].values()) == pytest.approx(sources.friction_heat_W(bench_spec)[0], rel=1e-12)
    # nut-screw contacts carry heat, and the table houses nut 1 (bonded): losses on every air face
    assert all(v > 0 for v in hb["losses_W"].values())


def test_bench_every_part_warmer_than_air(bench_spec, bench_mesh, result):
    for part in bench_mesh.part_names:
        assert result.T_C[part_nodes(bench_mesh, part)].min() > bench_spec.operation.ambient_C, part


@pytest.fixture(scope="module")
def linear(bench_spec, bench_mesh):
    """Fixed-h problem, its solve and its unit responses."""
    prob = problem_from_spec(fixed_h(bench_spec), bench_mesh)
    return prob, solve(bench_mesh, prob), unit_responses(bench_mesh, prob)


def test_doubling_friction_torque_doubles_rise(bench_spec, bench_mesh, linear):
    """Fixed h, no radiation: linear in the sources (by a second solve and by superposition)."""
    p1, r1, ur = linear
    one = fixed_h(bench_spec)
    two = one.with_value("operation.friction_coefficient", 2 * one.operation.friction_coefficient)
    p2 = problem_from_spec(two, bench_mesh)
    total = {
        p: sum(s.power_W for s in q.sources if s.name.startswith(("nut", "screw"))) for p, q in (("1", p1), ("2", p2))
    }
    assert p1.h_fixed and total["2"] == pytest.approx(2 * total["1"], rel=1e-14)
    r2 = solve(bench_mesh, p2)
    air = one.operation.ambient_C
    rise1, rise2 = r1.T_C - air, r2.T_C - air
    assert np.max(np.abs(rise2 - 2 * rise1)) < 1e-8 * np.max(rise2)
    doubled = ur.field({name: 2 * P for name, P in ur.powers_W.items()})
    assert np.max(np.abs(doubled - r2.T_C)) < 1e-8 * np.max(rise2)


def test_effects_on_the_sources_match_superposition(bench_spec, bench_mesh, linear):
    """Table heat, bearing heat, heat partition, the ball-zone share of the screw's heat (as powers
    of the named sources) and an ambient offset (by dataclasses.replace) agree with the unit
    responses of the unchanged problem."""
    prob, _, ur = linear
    s = fixed_h(bench_spec)
    Q = sum(sources.heat_sources_W(s)[n] for n in ("nut1_raceway", "nut2_raceway", "screw_band"))
    kw = dict(nut_share=0.7, zone_share=0.4, table_heat_W=2.0, bearing_heat_each_W=1.5)
    changed = dataclasses.replace(
        problem_from_spec(s, bench_mesh, sources_W=sources.heat_sources_W(s, **kw)), ambient_offset_K=1.5
    )
    res = solve(bench_mesh, changed)
    powers = dict(ur.powers_W, table_heat=2.0, bearing_fixed=1.5, bearing_floating=1.5)
    powers.update(nut1_raceway=0.35 * Q, nut2_raceway=0.35 * Q, screw_band=0.6 * 0.3 * Q, screw_zones=0.4 * 0.3 * Q)
    expected = ur.field(powers, ambient_C=bench_spec.operation.ambient_C + 1.5)
    assert np.max(np.abs(res.T_C - expected)) < 1e-8 * np.max(expected - bench_spec.operation.ambient_C)
    assert res.heat_balance["sources_W"]["table_heat"] == 2.0
    assert abs(res.heat_balance["relative_mismatch"]) < 1e-9


@pytest.mark.parametrize(
    "factor_field, spec_path, value",
    [
        ("convection_factor", "thermal.convection", {"screw": 30.0, "nuts": 18.0, "other": 12.0}),
        ("nut_screw_conductance_factor", "thermal.nut_screw_conductance_W_per_m2K", 600.0),
    ],
)
def test_factor_effects_equal_the_scaled_spec(bench_spec, bench_mesh, linear, factor_field, spec_path, value):
    """A factor of 2 on the problem equals the spec with the doubled coefficient (another code path)."""
    prob, base, _ = linear
    by_factor = solve(bench_mesh, dataclasses.replace(prob, **{factor_field: 2.0}))
    by_spec = solve(bench_mesh, problem_from_spec(fixed_h(bench_spec).with_value(spec_path, value), bench_mesh))
    rise = by_spec.T_C - prob.air_C
    assert np.max(np.abs(by_factor.T_C - by_spec.T_C)) < 1e-8 * np.max(rise)
    assert np.max(np.abs(by_factor.T_C - base.T_C)) > 1e-3 * np.max(rise)  # the effect is not nil


def test_outputs_open_and_round_trip(tmp_path, bench_mesh, result):
    pytest.importorskip("pyvista")
    import pyvista

    vtu = tmp_path / "temperature.vtu"
    write_temperature_vtu(vtu, bench_mesh, result.T_C)
    back = meshio.read(vtu)
    assert np.array_equal(back.point_data["T_C"], result.T_C)
    assert np.array_equal(back.cell_data["component"][0], bench_mesh.tet_part)
    assert np.array_equal(back.cells_dict["tetra"], bench_mesh.tets)
    assert {name: int(back.field_data[name][0]) for name in bench_mesh.part_names} == {
        name: i for i, name in enumerate(bench_mesh.part_names)
    }
    grid = pyvista.read(vtu)
    assert grid.n_points == bench_mesh.n_nodes and grid.n_cells == bench_mesh.n_tets
    assert int(grid.field_data["nut1"][0]) == bench_mesh.part_index("nut1")
    assert grid.volume == pytest.approx(bench_mesh.tet_volumes_m3().sum(), rel=1e-12)
    js = tmp_path / "heat_balance.json"
    jsonio.write(js, result.heat_balance)
    data = json.loads(js.read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert {"sources_W", "losses_W", "relative_mismatch"} <= set(data)
    assert data["losses_W"] == pytest.approx(result.heat_balance["losses_W"])


def test_non_converged_fixed_point_is_flagged(bench_spec, bench_mesh):
    prob = dataclasses.replace(problem_from_spec(bench_spec, bench_mesh), max_iterations=2)
    res = solve(bench_mesh, prob)
    assert not res.converged and res.iterations == 2 and res.change_K > prob.tolerance_K
    ur = unit_responses(bench_mesh, prob, state=res)
    with pytest.raises(RuntimeError):
        ur.field()


@pytest.mark.parametrize(
    "change, field",
    [
        ({"convection_factor": -1.0}, "convection_factor"),
        ({"nut_table_conductance_factor": -1.0}, "nut_table_conductance_factor"),
        ({"ambient_C": float("nan")}, "ambient_C"),
        ({"sources": (Source("a", 1.0, role="r"), Source("a", 2.0, role="q"))}, "one source per name"),
        ({"max_iterations": 0}, "max_iterations"),
    ],
)
def test_bad_problem_fields_raise(change, field):
    base = dict(conductivity_W_per_mK={"cyl": 1.0}, faces=(Face("side", h_W_per_m2K=1.0),), ambient_C=20.0)
    with pytest.raises(ThermalProblemError, match=field):
        ThermalProblem(**{**base, **change})


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: Face("side", group="sideways", diameter_m=0.1), "group"),
        (lambda: Face("side", h_W_per_m2K=-2.0), "h_W_per_m2K"),
        (lambda: Source("s", 1.0), "exactly one"),
        (lambda: Source("s", -1.0, role="side"), "power_W"),
    ],
)
def test_bad_parts_raise(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_unknown_source_name_raises(linear):
    ur = linear[2]
    with pytest.raises(ValueError, match="nut3"):
        ur.field({"nut3_raceway": 1.0})


def test_every_conductance_pair_conserves_heat(bench_spec):
    """Nut-table, spacer-nut and bearing-screw conductances (coarse mesh): each pair is a contact
    of the problem, and the heat balance still closes to solver precision."""
    th = dataclasses.replace(
        bench_spec.thermal,
        nut_table_conductance_W_per_m2K=2000.0,
        spacer_nut_conductance_W_per_m2K=1500.0,
        bearing_screw_conductance_W_per_m2K=800.0,
    )
    op = dataclasses.replace(bench_spec.operation, bearing_heat_fixed_W=2.0, heat_pad_W=5.0)
    spec = bench_spec.replace(thermal=th, operation=op)
    mesh = mesh_spec(spec, size_mm=14.0, nut_size_mm=6.0)
    prob = problem_from_spec(spec, mesh)
    assert {c.kind for c in prob.contacts} == {"nut_screw", "nut_table", "spacer_nut", "bearing_screw"}
    res = solve(mesh, prob)
    assert res.converged
    hb = res.heat_balance
    assert hb["sources_W"]["bearing_fixed"] == 2.0 and hb["sources_W"]["heat_pad"] == 5.0
    assert abs(hb["relative_mismatch"]) < 1e-9
    assert len(hb["contacts_W"]) == len(mesh.interfaces) >= 6


def test_second_example_solves(spec_32x5, mesh_32x5):
    """examples/ballscrew_32x5.toml (no table, no bearing housings): converged, balanced, warm."""
    spec, mesh = spec_32x5, mesh_32x5
    res = solve(mesh, problem_from_spec(spec, mesh))
    assert res.converged
    assert abs(res.heat_balance["relative_mismatch"]) < 1e-6
    assert sum(res.heat_balance["sources_W"].values()) == pytest.approx(sources.friction_heat_W(spec)[0], rel=1e-12)
    for part in mesh.part_names:
        assert res.T_C[part_nodes(mesh, part)].min() > spec.operation.ambient_C, part


def test_unit_responses_at_converged_state_reproduce_it(bench_spec, bench_mesh, result):
    """With h frozen at the converged correlations and radiation, the superposition of the
    per-source solves gives back the nonlinear field at its own powers and ambient."""
    points = bench_mesh.points_m.copy()
    ur = unit_responses(bench_mesh, problem_from_spec(bench_spec, bench_mesh), state=result)
    rise = result.T_C - bench_spec.operation.ambient_C
    assert np.max(np.abs(ur.field() - result.T_C)) < 1e-8 * np.max(rise)
    assert np.array_equal(bench_mesh.points_m, points)  # inputs stay unchanged


def test_tangent_responses_are_the_derivative_of_the_nonlinear_solve(bench_spec, bench_mesh, result):
    """The tangent unit responses (fem3d.tangent) against a central difference of two nonlinear
    solves with +-0.25 W of table heat: within 1 % of the response, where the frozen-h (secant)
    responses are 10 % off (a warmer surface loses more heat by free convection and radiation)."""
    base = sources.heat_sources_W(bench_spec)
    prob = problem_from_spec(bench_spec, bench_mesh)
    tan = unit_responses(bench_mesh, prob, state=result, tangent=True)
    sec = unit_responses(bench_mesh, prob, state=result)
    fields = []
    for P_table in (0.0, 0.5):  # around 0.25 W, so both sides are physical powers
        P = dict(base, table_heat=P_table)
        fields.append(solve(bench_mesh, problem_from_spec(bench_spec, bench_mesh, sources_W=P)).T_C)
    P0 = dict(base, table_heat=0.25)
    around = unit_responses(bench_mesh, problem_from_spec(bench_spec, bench_mesh, sources_W=P0), tangent=True)
    fd = (fields[1] - fields[0]) / 0.5
    scale = np.max(np.abs(fd))
    assert np.max(np.abs(around.responses_K_per_W["table_heat"] - fd)) < 0.01 * scale
    assert np.max(np.abs(sec.responses_K_per_W["table_heat"] - fd)) > 0.05 * scale
    # about its own state the tangent model reproduces the state exactly
    np.testing.assert_allclose(tan.field(), result.T_C, atol=1e-9)
