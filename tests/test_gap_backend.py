"""The 3D pipeline backend of the gap diagnosis: operator grid, shared solves, CLI options."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from ballscrew import spec as spec_mod
from ballscrew.gap import effects as fx
from ballscrew.gap.pipeline_backend import PipelineForwardModel, make_model, operator_grid
from ballscrew.gap.synth import default_tests, design_campaign

ROOT = Path(__file__).resolve().parents[1]
NOISE_K = 0.05  # the campaign's temperature noise (gap.synth default)
NOISE_UM = 0.02


@pytest.fixture(scope="module")
def bench():
    return spec_mod.load(ROOT / "examples" / "reference_bench.toml")


@pytest.fixture(scope="module")
def setup3d(bench):
    from fem3d.mesh import mesh_spec

    c = design_campaign(bench, tests=default_tests(bench)[:2])  # static and one speed
    mesh = mesh_spec(bench, size_mm=16.0, nut_size_mm=7.0)
    return c, mesh


@pytest.mark.parametrize("eid", fx.THERMAL_OPERATOR_EFFECTS)
def test_operator_grid_spans_the_bounds_through_one(eid):
    p = fx.get(eid).params[0]
    g = operator_grid(eid)
    assert g[0] == pytest.approx(p.lower) and g[-1] == pytest.approx(p.upper)
    assert np.count_nonzero(g == 1.0) == 1
    # log-spaced on each side of 1: constant ratios
    lo, hi = g[g <= 1.0], g[g >= 1.0]
    for side in (lo, hi):
        r = side[1:] / side[:-1]
        np.testing.assert_allclose(r, r[0], rtol=1e-12)
    with pytest.raises(ValueError, match="table_heat"):
        operator_grid("table_heat")


@pytest.mark.parametrize(
    "eid, factors",
    [
        ("contact_conductance", (0.13, 0.7, 3.3)),
        ("convection", (0.36, 0.8, 2.5)),
    ],
)
def test_interpolated_responses_match_direct_solves_off_grid(bench, setup3d, eid, factors):
    """The spline over the operator grid against a direct 3D solve at factors between grid points,
    near the lower bound where the responses change fastest: far below the measurement noise."""
    c, mesh = setup3d
    g = operator_grid(eid)
    fi = PipelineForwardModel(bench, c, thermal="3d", mesh=mesh, interpolate=True)
    fd = PipelineForwardModel(bench, c, thermal="3d", mesh=mesh, interpolate=False)
    nominal = fd.predict(None)
    change = 0.0
    for f in factors:
        assert not np.any(np.isclose(g, f))
        e = fx.effect_inputs({eid: {"factor": f}})
        pi, pd = fi.predict(e), fd.predict(e)
        change = max(change, np.max(np.abs(pd.T_C - nominal.T_C)))
        assert np.max(np.abs(pi.T_C - pd.T_C)) < 0.1 * NOISE_K
        assert np.max(np.abs(pi.displacement_um - pd.displacement_um)) < 0.25 * NOISE_UM
    assert change > 0.3  # the factors matter


def test_factors_outside_the_grid_are_solved_not_extrapolated(bench, setup3d):
    c, mesh = setup3d
    fi = PipelineForwardModel(bench, c, thermal="3d", mesh=mesh, interpolate=True)
    fd = PipelineForwardModel(bench, c, thermal="3d", mesh=mesh, interpolate=False)
    e = fx.EffectInputs(conductance_factor=12.0)  # beyond the upper bound 10 (no bounds check here)
    np.testing.assert_array_equal(fi.predict(e).T_C, fd.predict(e).T_C)


def test_solves_are_shared_only_where_the_operator_is_shared(bench, setup3d):
    """The Young's modulus changes no thermal operator: its model reuses the solved responses;
    the conductivity does.  A test without heat is at the air temperature whatever the operator."""
    c, mesh = setup3d
    base = make_model("3d", bench, c, mesh=mesh)
    p0 = base.predict(None)
    young = make_model("3d", bench, c, nuisance={"youngs_modulus": 0.01}, mesh=mesh)
    py = young.predict(None)
    assert young.n_solves == 0
    np.testing.assert_array_equal(py.T_C, p0.T_C)
    assert not np.allclose(py.displacement_um, p0.displacement_um, rtol=0, atol=1e-6)
    cond = make_model("3d", bench, c, nuisance={"conductivity": 0.03}, mesh=mesh)
    pc = cond.predict(None)
    assert cond.n_solves >= 1
    assert not np.allclose(pc.T_C, p0.T_C, rtol=0, atol=1e-4)
    static = c.temperatures.test_id == "static"
    pe = base.predict({"contact_conductance": {"factor": 0.4}})
    np.testing.assert_array_equal(pe.T_C[static], c.tests[0].ambient_C)


def test_beam_solves_are_reused_for_unchanged_temperatures(bench, setup3d):
    """A sensor offset shifts the reading exactly and needs no new beam solve."""
    import beam

    c, mesh = setup3d
    fm = make_model("3d", bench, c, mesh=mesh)
    p0 = fm.predict(None)
    calls = []
    orig = beam.solve

    def counting(*a, **k):
        calls.append(1)
        return orig(*a, **k)

    beam.solve = counting
    try:
        p1 = fm.predict({"sensor_offset": {"offset_um": 0.7}})
        p2 = fm.predict({"preload_error": {"factor": 1.1}})
    finally:
        beam.solve = orig
    np.testing.assert_allclose(p1.displacement_um - p0.displacement_um, 0.7, atol=1e-12)
    assert len(calls) == len(c.tests)  # only the preload change re-solved, once per test
    assert not np.allclose(p2.displacement_um, p0.displacement_um)


def test_blindtest_rejects_an_unknown_backend(bench):
    from ballscrew.gap.blindtest import run_blindtest

    with pytest.raises(ValueError, match="backend 'fem'"):
        run_blindtest(bench, 1, 0, backend="fem")


@pytest.mark.parametrize("command", ["diagnose", "synth", "blindtest"])
def test_every_cli_option_states_its_unit_and_default(command):
    from ballscrew.gap.cli import add_subcommands

    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    add_subcommands(sub)
    sp = sub.choices[command]
    text = sp.format_help()
    for a in sp._actions:
        if not a.option_strings or a.dest == "help":
            continue
        assert a.help, f"{command} {a.option_strings[0]} has no help"
        assert any(u in a.help for u in ("[", "no unit", "path", "count")), f"{command} {a.option_strings[0]}: no unit"
    assert text.count("(default:") == sum(1 for a in sp._actions if a.option_strings and a.dest != "help")
