"""1D thermal model (reference section 4.3): closed forms, conservation, the spec fast path."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import beam
import spec
from beam.network1d import Bar, Face, LineSource, Link, PointSource, solve_network

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
k, R, T_AIR = 46.0, 0.01, 20.0
A, P = math.pi * R**2, 2 * math.pi * R


def _bar(name, L, n, x0=0.0):
    x = np.linspace(x0, x0 + L, n + 1)
    return Bar(name, x, np.full(n, A), k)


def fin_theta(x, L, h, h_tip, Q):
    """Fin with heat Q entering at x = 0, lateral h, convective tip h_tip (Incropera eq. 3.75 form).

    theta(x) = Q / (k A m) [cosh m(L-x) + (h_t/(m k)) sinh m(L-x)] / [sinh mL + (h_t/(m k)) cosh mL]
    """
    m = math.sqrt(h * P / (k * A))
    c = h_tip / (m * k)
    return Q / (k * A * m) * (np.cosh(m * (L - x)) + c * np.sinh(m * (L - x))) / (np.sinh(m * L) + c * np.cosh(m * L))


def _fin(n, L=0.3, h=15.0, h_tip=40.0, Q=5.0):
    bar = _bar("fin", L, n)
    faces = [
        Face("side", "fin", "lateral", h, perimeter_m=np.full(n, P)),
        Face("tip", "fin", "point", h_tip, node=n, area_m2=A),
    ]
    res = solve_network([bar], faces, (), [PointSource("base", "fin", 0.0, Q)], T_air_C=T_AIR)
    return res, bar.x_m, fin_theta(bar.x_m, L, h, h_tip, Q)


def test_fin_with_convection_matches_closed_form_and_converges_at_order_two():
    errors = []
    for n in (25, 50, 100, 200):
        res, x, theta = _fin(n)
        assert res.converged
        errors.append(np.max(np.abs(res.T_C["fin"] - T_AIR - theta)) / theta[0])
        assert res.relative_mismatch < 1e-10
    order = np.polyfit(np.log([25, 50, 100, 200]), np.log(errors), 1)[0]
    assert order == pytest.approx(-2.0, abs=0.15)
    assert errors[-1] < 1e-4


def test_bar_with_source_and_convective_ends_is_exact_parabola():
    """-(k A T')' = q', ends h_e A: theta = q' x (L - x) / (2 k A) + q' L / (2 h_e A); P1 nodes exact in 1D."""
    L, n, q, h_e = 0.5, 40, 30.0, 25.0
    bar = _bar("b", L, n)
    faces = [Face("e0", "b", "point", h_e, node=0, area_m2=A), Face("e1", "b", "point", h_e, node=n, area_m2=A)]
    res = solve_network([bar], faces, (), [LineSource("q", "b", 0.0, L, q * L)], T_air_C=T_AIR)
    x = bar.x_m
    expected = q * x * (L - x) / (2 * k * A) + q * L / (2 * h_e * A)
    np.testing.assert_allclose(res.T_C["b"] - T_AIR, expected, rtol=1e-10)
    assert res.losses_W["e0"] + res.losses_W["e1"] == pytest.approx(q * L, rel=1e-12)


def test_coupled_bars_uniform_closed_form_and_conservation():
    """Source q' in bar a, G' to bar b, b convects h P, adiabatic ends:
    theta_b = q' / (h P), theta_a = theta_b + q' / G'."""
    L, n, q, G, h = 0.4, 20, 12.0, 80.0, 9.0
    a, b = _bar("a", L, n), _bar("b", L, n)
    faces = [Face("b_air", "b", "lateral", h, perimeter_m=np.full(n, P))]
    links = [Link("a", "b", 0.0, L, G_per_m=G)]
    res = solve_network([a, b], faces, links, [LineSource("q", "a", 0.0, L, q * L)], T_air_C=T_AIR)
    np.testing.assert_allclose(res.T_C["b"] - T_AIR, q / (h * P), rtol=1e-10)
    np.testing.assert_allclose(res.T_C["a"] - T_AIR, q / (h * P) + q / G, rtol=1e-10)
    assert res.relative_mismatch < 1e-12


def test_bonded_bars_equal_one_bar():
    L, n = 0.3, 30
    one, _, _ = _fin(2 * n, L=2 * L)
    a, b = _bar("a", L, n), _bar("b", L, n, x0=L)
    faces = [
        Face("side", "a", "lateral", 15.0, perimeter_m=np.full(n, P)),
        Face("side", "b", "lateral", 15.0, perimeter_m=np.full(n, P)),
        Face("tip", "b", "point", 40.0, node=n, area_m2=A),
    ]
    res = solve_network([a, b], faces, [Link("a", "b", L, bonded=True)], [PointSource("base", "a", 0.0, 5.0)], T_air_C=T_AIR)
    np.testing.assert_allclose(np.concatenate([res.T_C["a"], res.T_C["b"][1:]]), one.T_C["fin"], rtol=1e-12)


def test_temperature_dependent_h_reaches_fixed_point():
    """h = h0 (1 + beta theta_mean) on a uniform-source bar: theta solves q' = h0 (1 + beta theta) P theta."""
    L, n, q, h0, beta = 0.2, 10, 5.0, 10.0, 0.05
    bar = _bar("b", L, n)
    faces = [Face("s", "b", "lateral", lambda Tm: h0 * (1 + beta * (Tm - T_AIR)), perimeter_m=np.full(n, P))]
    res = solve_network([bar], faces, (), [LineSource("q", "b", 0.0, L, q * L)], T_air_C=T_AIR, tol_K=1e-12, max_iterations=200)
    assert res.converged
    theta = (-1 + math.sqrt(1 + 4 * beta * q / (h0 * P))) / (2 * beta)
    np.testing.assert_allclose(res.T_C["b"] - T_AIR, theta, rtol=1e-9)


@pytest.fixture(scope="module")
def bench():
    return spec.load(EXAMPLES / "reference_bench.toml")


@pytest.mark.parametrize("pad_W", [0.0, 20.0])
def test_bench_heat_balance_and_fields(bench, pad_W):
    s = bench.with_value("operation.heat_pad_W", pad_W)
    lay = beam.layout(s)
    r = beam.thermal1d.solve(s, lay)
    assert r.converged
    hb = r.heat_balance
    assert hb["relative_mismatch"] < 1e-9
    alpha = math.radians(s.contact.contact_angle_deg)
    F_n = 2 * s.preload.force_N / (math.sin(alpha) * math.cos(s.lead_angle_rad))
    Q_ns = F_n * s.operation.friction_coefficient * s.operation.action_radius_mm * 1e-3 * 2 * math.pi * s.operation.rpm / 60
    assert sum(hb["sources_W"].values()) == pytest.approx(Q_ns + pad_W, rel=1e-12)
    for comp in lay.components:
        x, T = r.fields[comp]
        np.testing.assert_array_equal(x, lay.nodes_x_m[comp])
        assert np.all(T > s.operation.ambient_C)
    res = beam.solve(s, r.temperatures, lay)
    assert res.converged


def test_heat_pad_warms_nut1_above_nut2(bench):
    """Reference section 6.2, Figure 36: with the heat mat on the table, nut 1 is the warmest part."""
    s = bench.with_value("operation.heat_pad_W", 20.0)
    r = beam.thermal1d.solve(s)
    assert r.fields["nut1"][1].mean() > r.fields["nut2"][1].mean()
    assert r.fields["nut1"][1].mean() > r.fields["screw"][1].mean()


@pytest.mark.parametrize(
    "kw, match",
    [({"convection_factor": -1.0}, "convection_factor"), ({"heat_partition_nut": 1.5}, "heat_partition_nut"),
     ({"ambient_offset_K": float("nan")}, "ambient_offset_K")],
)
def test_bad_effect_parameters_raise(bench, kw, match):
    with pytest.raises(beam.BeamInputError, match=match):
        beam.thermal1d.solve(bench, **kw)


def test_convection_factor_scales_temperature_rise(bench):
    """Weaker convection leaves the nuts warmer; the heat balance holds either way."""
    lo = beam.thermal1d.solve(bench, convection_factor=0.5)
    hi = beam.thermal1d.solve(bench, convection_factor=2.0)
    assert lo.fields["nut1"][1].mean() > hi.fields["nut1"][1].mean()
    assert lo.heat_balance["relative_mismatch"] < 1e-9 and hi.heat_balance["relative_mismatch"] < 1e-9
