"""The reduced forward model of the diagnosis against closed forms and conservation laws."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ballscrew import spec as spec_mod
from ballscrew.gap.bench_thermal import build_responses, station_grid_m
from ballscrew.gap.double_nut import preload_approach_m, solve_double_nut
from ballscrew.gap.effects import effect_inputs
from ballscrew.gap.forward import ForwardModel
from ballscrew.gap.synth import design_campaign
from beam.hertz import nut_axial_constant

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    return spec_mod.load(ROOT / "examples" / "reference_bench.toml")


SOURCES = ("nut1_raceway", "nut2_raceway", "screw_band", "bearing_fixed", "bearing_floating", "heat_pad", "table_heat")


@pytest.mark.parametrize("rpm", [0.0, 450.0])
def test_bench_network_conserves_energy(bench, rpm):
    s = bench.replace(operation=__import__("dataclasses").replace(bench.operation, rpm=rpm))
    u = build_responses(s, 0.01)
    assert set(u.names) == set(SOURCES)
    assert u.residual < 1e-10
    for name in u.names:
        theta = u.theta({name: 7.0})
        assert float(u.to_air_W_per_K @ theta) == pytest.approx(7.0, rel=1e-10)
        assert np.all(theta >= -1e-12)


def test_no_heat_means_ambient_everywhere(bench):
    u = build_responses(bench, 0.01)
    for T in u.field({}, 31.5).values():
        np.testing.assert_allclose(T, 31.5)


def test_station_grid_holds_every_boundary_and_the_cell_size(bench):
    g = station_grid_m(bench, 0.01)
    assert np.all(np.diff(g) > 0) and np.diff(g).max() <= 0.01 + 1e-12
    for p in bench.parts:
        for v in bench.part_range_mm(p):
            assert np.min(np.abs(g - v * 1e-3)) < 1e-9
    with pytest.raises(ValueError, match="dx_m"):
        station_grid_m(bench, 0.0)


def test_reduced_thermal_agrees_with_thermal1d_at_its_fixed_point(bench):
    """Same network on both paths: the diagnosis's linearisation (h frozen at a 3 K rise) against
    beam.thermal1d's fixed point on h(T) at the bench's operating point (rises near 10 K).  Free
    convection and radiation grow with the rise, so the frozen h is weaker and the reduced rise
    higher, by less than 15 %."""
    import beam

    r = beam.thermal1d.solve(bench)
    from ballscrew.gap.effects import effect_inputs

    c = design_campaign(bench)
    fm = ForwardModel(bench, c)
    t = c.tests[1]
    assert t.rpm == bench.operation.rpm and t.heat_pad_W == bench.operation.heat_pad_W
    prof = fm.thermal(t, effect_inputs(None))
    air = bench.operation.ambient_C
    for comp in ("screw", "nut1", "nut2"):
        x1, T1 = r.fields[comp]
        x2, T2 = prof[comp]
        ratio = (np.mean(np.interp(x1, x2, T2)) - air) / (np.mean(T1) - air)
        assert 1.0 <= ratio < 1.15, (comp, ratio)


def test_double_nut_rigid_closed_forms(bench):
    """DESIGN 6: each nut carries the preload at zero load; lift-off at 2^(3/2) F_p; below it the
    pair is twice as stiff as one nut at the preload."""
    C = nut_axial_constant(bench, "nut1")
    Fp = bench.preload.force_N
    d0 = preload_approach_m(C, Fp)
    r = solve_double_nut([0.0], C, C, 2 * d0)
    assert r.converged and r.force1_N[0] == pytest.approx(Fp, rel=1e-9) and r.force2_N[0] == pytest.approx(Fp, rel=1e-9)
    lift = 2**1.5 * Fp
    r = solve_double_nut([0.999 * lift, 1.001 * lift], C, C, 2 * d0)
    assert r.force2_N[0] > 0 and r.force2_N[1] == 0.0
    dF = 1.0
    r = solve_double_nut([-dF, dF], C, C, 2 * d0)
    k_pair = 2 * dF / (r.delta1_m[1] - r.delta1_m[0])
    k_one = 1.5 * C * d0**0.5  # dF/d delta of C delta^1.5 at the preload
    assert k_pair == pytest.approx(2 * k_one, rel=1e-6)


def test_uniform_temperature_changes_no_displacement(bench):
    """Same alpha everywhere: a uniform ambient offset shifts every temperature by the offset and
    leaves the load-displacement curve unchanged (no interference change)."""
    c = design_campaign(bench)
    fm = ForwardModel(bench, c)
    p0 = fm.predict(None)
    p1 = fm.predict({"ambient_offset": {"offset_K": 2.5}})
    np.testing.assert_allclose(p1.T_C - p0.T_C, 2.5, atol=1e-9)
    static = c.displacement.test_id == "static"
    np.testing.assert_allclose(p1.displacement_um[static], p0.displacement_um[static], atol=1e-9)


def test_sensor_offset_adds_and_unit_responses_are_reused(bench):
    c = design_campaign(bench)
    fm = ForwardModel(bench, c)
    p0 = fm.predict(None)
    solves = fm.n_solves
    p1 = fm.predict(
        {
            "sensor_offset": {"offset_um": 1.25},
            "table_heat": {"power_W": 3.0},
            "heat_partition": {"nut_share": 0.3},
            "preload_error": {"factor": 1.1},
        }
    )
    assert fm.n_solves == solves  # source-only effects reuse the unit responses
    fm.predict({"convection": {"factor": 1.2}})
    assert fm.n_solves == solves + len(c.tests)
    p2 = fm.predict({"sensor_offset": {"offset_um": 1.25}})
    np.testing.assert_allclose(p2.displacement_um - p0.displacement_um, 1.25, atol=1e-9)
    assert not np.allclose(p1.T_C, p0.T_C)


def test_hotter_nut_pair_raises_preload(bench):
    """A nut pair warmer than the screw between the ball centroids grows the interference."""
    c = design_campaign(bench)
    fm = ForwardModel(bench, c)
    p = fm.predict({"table_heat": {"power_W": 10.0}})
    F1, F2 = p.preload_N["static"]
    assert F1 > bench.preload.force_N and F2 > bench.preload.force_N


def test_reduced_model_agrees_with_the_pipeline_stages(bench):
    """Independent implementations: the diagnosis's reduced network and double nut against
    beam.thermal1d + beam.solve at the nominal state.  The isothermal load-displacement curves agree
    within 8 % (the reduced model is 4-7 % stiffer: rigid nut bodies, the beam's are elastic), the
    temperature rises within 20 % and the thermal preload changes share their sign."""
    from ballscrew.gap.pipeline_backend import PipelineForwardModel
    from ballscrew.gap.synth import default_tests

    c = design_campaign(bench, tests=default_tests(bench)[:2])
    r = ForwardModel(bench, c).predict(None)
    p = PipelineForwardModel(bench, c, thermal="1d").predict(None)
    static = c.displacement.test_id == "static"
    np.testing.assert_allclose(p.displacement_um[static][1:], r.displacement_um[static][1:], rtol=0.08)
    hot = c.temperatures.test_id != "static"
    amb = bench.operation.ambient_C
    np.testing.assert_allclose(p.T_C[hot] - amb, r.T_C[hot] - amb, rtol=0.2)
    Fp = bench.preload.force_N
    tid = c.tests[1].id
    assert np.sign(p.preload_N[tid][0] - Fp) == np.sign(r.preload_N[tid][0] - Fp)


@pytest.fixture(scope="module")
def two_structures(bench):
    """The reduced model and the 1d pipeline backend (beam.solve) on one campaign."""
    from ballscrew.gap.pipeline_backend import PipelineForwardModel
    from ballscrew.gap.synth import default_tests

    c = design_campaign(bench, tests=default_tests(bench)[:1])
    return c, ForwardModel(bench, c), PipelineForwardModel(bench, c, thermal="1d")


def _uniform_profiles(bench, rise):
    T0 = bench.operation.ref_temperature_C
    return {p: (np.array([0.0, 1.0]), np.full(2, T0 + rise.get(p, 0.0))) for p in bench.parts}


def test_reduced_double_nut_carries_tension_on_nut_1(bench, two_structures):
    """Same sign convention as beam.solve: a tensile (negative) load presses nut 1 onto its balls
    (reference section 6.1, Figure 33: nut 1 carries the tensile load) and reads negative."""
    c, fm, _ = two_structures
    F = np.array([0.0, -1000.0, -3000.0])
    u, res = fm.structural(c.tests[0], effect_inputs(None), _uniform_profiles(bench, {}), F)
    np.testing.assert_allclose(res.force1_N - res.force2_N, -F, rtol=0, atol=1e-6)
    assert np.all(np.diff(u) < 0)


@pytest.mark.parametrize("rise", [{"nut1": 1.0}, {"nut2": 1.0}, {"screw": 1.0}, {"spacer": 1.0}])
@pytest.mark.parametrize("radial", [0.0, 1.0])
def test_reduced_thermal_reading_shift_agrees_with_the_beam(bench, two_structures, rise, radial):
    """Independent implementations of the thermal shift of the reading: the rigid double nut with
    its lever arms against beam.solve (elastic bars, every ball), on the same temperatures.

    Measured (um, 0 N, beam / reduced): nut 1 +1 K -0.62 / -0.68 (radial -0.76 / -0.79), nut 2
    -0.14 / -0.20 (radial -0.06 / -0.08), screw +0.81 / +0.94 (radial +0.87 / +0.94), spacer
    -0.05 / -0.07.  Same sign everywhere; the rigid bodies differ by up to 0.13 um (16 %)."""
    c, fm, fb = two_structures
    t = c.tests[0]
    F = np.array([0.0, -1500.0, -3000.0])
    on = effect_inputs({"radial_expansion": {"factor": radial}} if radial else None)
    off = effect_inputs(None)
    hot, cold = _uniform_profiles(bench, rise), _uniform_profiles(bench, {})
    ub = fb.structural(t, on, hot, F)[0] - fb.structural(t, off, cold, F)[0]
    ur = fm.structural(t, on, hot, F)[0] - fm.structural(t, off, cold, F)[0]
    assert np.all(np.sign(ub) == np.sign(ur))
    np.testing.assert_allclose(ur, ub, rtol=0.2, atol=0.07)


def test_3d_backend_superposition_matches_a_direct_solve(bench):
    """The 3D backend reduces unit responses once and superposes them: with 3 W of table heat
    added, the reduced component means agree with a direct 3D solve of that problem (h frozen at
    the operating point, so within the film-coefficient change: 3 % of the rise), and the nominal
    rises with the 1D thermal path within 25 % (DESIGN 3.5: 1D is the cross-check of 3D + reduce)."""
    import dataclasses

    from ballscrew.gap.pipeline_backend import PipelineForwardModel
    from ballscrew.gap.synth import default_tests
    from fem3d.problem import problem_from_spec
    from fem3d.thermal import solve

    c = design_campaign(bench, tests=default_tests(bench)[1:2])
    t = c.tests[0]
    m3 = PipelineForwardModel(bench, c, thermal="3d", size_mm=16.0, nut_size_mm=7.0)
    eff = __import__("ballscrew.gap.effects", fromlist=["effect_inputs"]).effect_inputs(
        {"table_heat": {"power_W": 3.0}}
    )
    sup = m3.thermal(t, eff)
    s_t = m3._specs[t.id]
    prob = dataclasses.replace(problem_from_spec(s_t, m3.mesh), table_heat_W=3.0)
    res = solve(m3.mesh, prob)
    assert res.converged
    red = m3._cuts.reduce(res.T_C)
    air = t.ambient_C
    for comp in ("screw", "nut1", "nut2"):
        direct = np.asarray(red.component(comp).T_mean_C)
        np.testing.assert_allclose(sup[comp][1] - air, direct - air, rtol=0.03, atol=0.05)
    m1 = PipelineForwardModel(bench, c, thermal="1d")
    p3, p1 = m3.predict(None), m1.predict(None)
    np.testing.assert_allclose(p3.T_C - air, p1.T_C - air, rtol=0.25)
