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


def test_bound_is_respected_and_a_fit_there_says_so():
    """The optimum 5 lies beyond the range [0, 1]: the fit stops at 1 and flags it; a fit at a bound
    that is the parameter's off value (an effect simply absent) is not flagged."""
    f = fit_bounded(lambda p: np.array([p[0] - 5.0]), [0.5], [0.0], [1.0], off=[0.0])
    assert f.x[0] == pytest.approx(1.0, abs=1e-6) and f.any_at_bound
    g = fit_bounded(lambda p: np.array([p[0] + 5.0]), [0.5], [0.0], [1.0], off=[0.0])
    assert g.x[0] == pytest.approx(0.0, abs=1e-6) and not g.any_at_bound


def test_a_flat_profile_is_not_identifiable():
    """chi2 that changes by less than 1 over the whole range: the data cannot fix the parameter."""
    z = np.random.default_rng(0).normal(size=30)
    flat = fit_bounded(lambda p: z + 1e-3 * p[0], [0.0], [-1.0], [1.0], scan=7)
    assert not flat.all_identifiable
    sharp = fit_bounded(lambda p: z + 10.0 * (p[0] - 0.2), [0.0], [-1.0], [1.0], scan=7)
    assert sharp.all_identifiable and sharp.x[0] == pytest.approx(0.2 - z.mean() / 10.0, abs=1e-6)


def test_std_is_scaled_by_chi2_per_dof_when_the_fit_leaves_more_than_noise():
    """A straight-line fit to data with 3x the stated noise: the std grows by about 3 (Seber & Wild 2.2)."""
    rng = np.random.default_rng(5)
    x = np.linspace(0, 1, 200)
    y = 1.0 + 2.0 * x + rng.normal(0, 0.3, x.size)  # stated std 0.1
    f = fit_bounded(lambda p: (p[0] + p[1] * x - y) / 0.1, [0.0, 0.0], [-10, -10], [10, 10])
    X = np.column_stack([np.ones_like(x), x]) / 0.1
    plain = np.sqrt(np.diag(np.linalg.inv(X.T @ X)))
    assert f.std == pytest.approx(plain * np.sqrt(f.chi2 / 198), rel=1e-4)
    assert 2.5 < f.std[1] / plain[1] < 3.5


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
    """The limit is the chi2 quantile, or a residual RMS of 1.5 stds when that is larger."""
    from scipy.stats import chi2 as chi2_dist

    from ballscrew.gap.stats import noise_limit

    assert bic(10.0, 2, 100) == pytest.approx(10 + 2 * math.log(100))
    assert not chi2_above_noise(100.0, 100)
    assert chi2_above_noise(230.0, 100)
    assert noise_limit(100) == pytest.approx(2.25 * 100)
    assert noise_limit(5) == pytest.approx(chi2_dist.ppf(1 - 1e-4, 5))  # few data: the quantile is larger
