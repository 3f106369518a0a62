"""The statistics engine on synthetic problems with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew.gap.stats import bic, chi2_above_noise, fit_bounded, forward_selection


def test_linear_fit_recovers_parameters_and_covariance():
    rng = np.random.default_rng(4)
    x = np.linspace(0, 1, 60)
    sigma = 0.1
    y = 2.0 * x - 0.5 + rng.normal(0, sigma, x.size)
    X = np.column_stack([x, np.ones_like(x)]) / sigma
    f = fit_bounded(lambda p: (p[0] * x + p[1] - y) / sigma, [0.0, 0.0], [-10, -10], [10, 10])
    beta = np.linalg.lstsq(X, y / sigma, rcond=None)[0]
    np.testing.assert_allclose(f.x, beta, rtol=1e-6)
    np.testing.assert_allclose(f.cov, np.linalg.inv(X.T @ X), rtol=1e-4)
    assert abs(f.x[0] - 2.0) < 3 * f.std[0] and abs(f.x[1] + 0.5) < 3 * f.std[1]
    assert f.bic == pytest.approx(f.chi2 + 2 * math.log(60))


def test_bound_is_respected():
    f = fit_bounded(lambda p: np.array([p[0] - 5.0]), [0.5], [0.0], [1.0])
    assert f.x[0] == pytest.approx(1.0, abs=1e-6)


def test_scan_escapes_a_local_minimum():
    # chi2 with a shallow local minimum near 1 and the global one near 4
    def r(p):
        t = p[0]
        return np.array([(t - 1) * (t - 4) * 0.5, 0.3 * (t - 4)])

    assert fit_bounded(r, [1.0], [0.0], [5.0], scan=11).x[0] == pytest.approx(4.0, abs=1e-4)


def test_forward_selection_finds_the_true_terms():
    rng = np.random.default_rng(7)
    x = np.linspace(-1, 1, 80)
    basis = {"a": x, "b": x**2, "c": np.sin(3 * x), "d": np.exp(x)}
    y = 1.5 * basis["b"] - 0.8 * basis["c"] + rng.normal(0, 0.05, x.size)

    def fit_set(ids):
        return fit_bounded(
            lambda p: (sum(pi * basis[i] for pi, i in zip(p, ids)) - y) / 0.05,
            np.zeros(len(ids)),
            -5 * np.ones(len(ids)),
            5 * np.ones(len(ids)),
        )

    singles = {k: fit_set([k]) for k in basis}
    first = min(singles, key=lambda k: singles[k].bic)
    steps = forward_selection(fit_set, [first], list(basis), singles[first])
    assert sorted(steps[-1][0]) == ["b", "c"]
    assert not chi2_above_noise(steps[-1][1].chi2, 80, 2)


def test_strongly_correlated_parameters_show_in_the_covariance():
    x = np.linspace(0, 1, 50)
    y = 0.7 * x

    f = fit_bounded(lambda p: (p[0] * x + p[1] * 1.001 * x - y) / 0.01, [0.1, 0.1], [-5, -5], [5, 5])
    assert abs(f.corr[0, 1]) > 0.99


def test_bic_and_noise_limit():
    assert bic(10.0, 2, 100) == pytest.approx(10 + 2 * math.log(100))
    assert not chi2_above_noise(100.0, 100)
    assert chi2_above_noise(200.0, 100)
