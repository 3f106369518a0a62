"""The reduced forward model of the diagnosis against closed forms and conservation laws."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import spec as spec_mod
from beam.hertz import nut_axial_constant
from gap.bench_thermal import SOURCES, build_network
from gap.double_nut import preload_approach_m, solve_double_nut
from gap.forward import ForwardModel
from gap.synth import design_campaign
from gap.thermal_network import Bar, Network, interval_weights, unit_responses

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    return spec_mod.load(ROOT / "examples" / "reference_bench.toml")


def test_band_flux_on_a_rod_matches_the_fourier_bessel_mean():
    """DESIGN 6: R = 0.02, L = 1, k = 50, h = 10, q = 1000 W/m2 on 0.45..0.55 m: mean 20.5501 K at
    0.5 m, 4.8784 K at the end.  The 1D fin neglects the radial gradient (Bi = hR/k = 0.004)."""
    R, L, k, h, q = 0.02, 1.0, 50.0, 10.0, 1000.0
    n = 1000
    e = np.linspace(0.0, L, n + 1)
    rod = Bar("rod", e, np.full(n, math.pi * R * R), k, 2 * math.pi * R * np.diff(e), np.full(n, h), np.zeros(n))
    u = unit_responses(Network((rod,)), {"band": interval_weights(e, 0.45, 0.55)})
    T = u.field({"band": q * 2 * math.pi * R * 0.1}, 0.0)
    c = rod.centres_m
    assert np.interp(0.5, c, T) == pytest.approx(20.5501, rel=1e-3)
    assert T[0] == pytest.approx(4.8784, rel=1e-3)


@pytest.mark.parametrize("rpm", [0.0, 450.0])
def test_bench_network_conserves_energy(bench, rpm):
    s = bench.replace(operation=__import__("dataclasses").replace(bench.operation, rpm=rpm))
    bn = build_network(s, 0.01)
    u = unit_responses(bn.net, bn.loads)
    assert set(u.names) == set(SOURCES)
    for name in u.names:
        T = u.field({name: 7.0}, 24.0)
        assert np.sum(u.to_air_W_per_K * (T - 24.0)) == pytest.approx(7.0, rel=1e-10)
        assert np.all(T >= 24.0 - 1e-12)


def test_no_heat_means_ambient_everywhere(bench):
    bn = build_network(bench, 0.01)
    u = unit_responses(bn.net, bn.loads)
    np.testing.assert_allclose(u.field({}, 31.5), 31.5)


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
    p1 = fm.predict({"sensor_offset": {"offset_um": 1.25}, "table_heat": {"power_W": 3.0},
                     "heat_partition": {"nut_share": 0.3}, "preload_error": {"factor": 1.1}})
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
    within 8 % (the reduced model is 4-7 % stiffer: rigid nut bodies, the beam's are elastic), the temperature rises within 20 %
    and the thermal preload changes share their sign."""
    from gap.pipeline_backend import PipelineForwardModel
    from gap.synth import default_tests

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


def test_3d_backend_superposition_matches_a_direct_solve(bench):
    """The 3D backend reduces unit responses once and superposes them: with 3 W of table heat
    added, the reduced component means agree with a direct 3D solve of that problem (h frozen at
    the operating point, so within the film-coefficient change: 3 % of the rise), and the nominal
    rises with the 1D thermal path within 25 % (DESIGN 3.5: 1D is the cross-check of 3D + reduce)."""
    import dataclasses

    from fem3d.problem import problem_from_spec
    from fem3d.thermal import solve
    from gap.pipeline_backend import PipelineForwardModel
    from gap.synth import default_tests

    c = design_campaign(bench, tests=default_tests(bench)[1:2])
    t = c.tests[0]
    m3 = PipelineForwardModel(bench, c, thermal="3d", size_mm=16.0, nut_size_mm=7.0)
    eff = __import__("gap.effects", fromlist=["effect_inputs"]).effect_inputs({"table_heat": {"power_W": 3.0}})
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
