"""Convection correlations against hand-worked values and limits."""

import dataclasses
import math

import numpy as np
import pytest

from ballscrew import spec
from ballscrew.physics import convection as cv

REF = "examples/reference_bench.toml"


@pytest.fixture(scope="module")
def s():
    return spec.load(REF)


def test_radiation_linearisation_is_exact(s):
    # eps sigma (Ts^4 - Ta^4) = h_r (Ts - Ta), Stefan-Boltzmann (reference eq. 3.3)
    Ts, Ta, eps = np.array([25.0, 60.0, 300.0]), 20.0, 0.3
    q = eps * 5.670374419e-8 * ((Ts + 273.15) ** 4 - (Ta + 273.15) ** 4)
    assert np.allclose(cv.h_radiation_W_per_m2K(eps, Ts, Ta) * (Ts - Ta), q, rtol=1e-13)


def test_screw_forced_convection_hand_value(s):
    # eqs. 3.7-3.10 by hand: d = 39.4 mm, 150 rpm, nu = 1.57e-5, Pr = 0.71, k = 0.0262
    d = 0.0394
    speed = 150 / 60 * 2 * math.pi * d / 2
    Re = speed * d / 1.57e-5
    h = 0.664 * Re**0.5 * 0.71 ** (1 / 3) * 0.0262 / d
    assert math.isclose(float(cv.h_screw_W_per_m2K(s, 24.5)), h, rel_tol=1e-12)
    assert 5 < h < 20  # W/m2K, typical of a slowly rotating shaft


def test_morgan_table_is_continuous_enough():
    # Morgan's piecewise fits join within a few percent at the range limits (Incropera Table 9.1)
    for Ra in (1e-2, 1e2, 1e4, 1e7):
        lo, hi = cv.nusselt_free(np.array([Ra * (1 - 1e-9), Ra * (1 + 1e-9)]))
        assert abs(hi / lo - 1) < 0.06


def test_free_convection_hand_value(s):
    # D = 63 mm nut, 5 K above 24 C air: Ra = g/T_air dT D^3/nu^2 Pr; Ra in 1e4..1e7 -> 0.48 Ra^0.25
    D, dT = 0.063, 5.0
    Ra = 9.81 / (24 + 273.15) * dT * D**3 / 1.57e-5**2 * 0.71
    assert 1e4 < Ra < 1e7
    h = 0.48 * Ra**0.25 * 0.0262 / D
    assert math.isclose(float(cv.h_free_W_per_m2K(s, D, 29.0)), h, rel_tol=1e-12)


def test_combined_is_cube_rule(s):
    D, Ts = 0.063, 27.0
    v = 150 / 60 * 0.010
    Re = v * D / 1.57e-5
    nf = 0.664 * Re**0.5 * 0.71 ** (1 / 3)
    nn = float(cv.nusselt_free(cv.rayleigh(D, Ts, 24.0, s.thermal.air)))
    h = (nf**3 + nn**3) ** (1 / 3) * 0.0262 / D  # eq. 3.11
    assert math.isclose(float(cv.h_nut_W_per_m2K(s, D, Ts)), h, rel_tol=1e-12)


def test_resting_screw_still_cools(s):
    rest = dataclasses.replace(s, operation=dataclasses.replace(s.operation, rpm=0.0))
    h = float(cv.h_screw_W_per_m2K(rest, 30.0))
    assert h == pytest.approx(float(cv.h_free_W_per_m2K(rest, 0.0394, 30.0)), rel=1e-12)
    assert h > 1.0


def test_fixed_h_is_honoured(s):
    fixed = dataclasses.replace(
        s, thermal=dataclasses.replace(s.thermal, convection=dataclasses.replace(s.thermal.convection, nuts=12.5))
    )
    assert np.all(cv.h_nut_W_per_m2K(fixed, 0.063, [25.0, 40.0]) == 12.5)


def test_unknown_correlation_is_an_error(s):
    with pytest.raises(ValueError, match="correlation 'laminar' unknown"):
        cv.h_correlation("laminar", 0.04, 1.0, 30.0, 20.0, s.thermal.air)
