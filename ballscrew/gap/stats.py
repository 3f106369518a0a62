"""Statistics of the diagnosis: bounded least squares, BIC, forward selection, identifiability.

Everything works on whitened residuals r(theta) (model minus data, divided by the measurement std
and decorrelated by the model covariance), so chi2 = r . r.

- Fit: ``scipy.optimize.least_squares`` (trust-region reflective, bounds), parameter covariance
  (J^T J)^-1 from the Jacobian at the optimum (Gauss-Newton; Seber & Wild, Nonlinear
  Regression, sec. 2.1), scaled by chi2 / dof when the fit leaves more than the noise (Seber &
  Wild, sec. 2.2, the residual variance estimate).
- Honesty: a parameter within 1e-4 of its range from a bound (other than its off value) is
  reported *at the bound*: the effect would need more than its physical range.  A parameter is
  *not identifiable* when the chi2 profile over its range (the start scan) stays within 1 of its
  minimum, or its standard deviation exceeds half the range.
- BIC = chi2 + k ln n (Schwarz 1978, Gaussian likelihood with known variances); an effect pays
  when it lowers BIC by 6 or more ("strong" evidence, Kass & Raftery 1995).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ballscrew.errors import InputError

log = logging.getLogger(__name__)

STRONG_EVIDENCE = 6.0  # Kass & Raftery (1995): Delta BIC >= 6 is strong evidence


def bic(chi2: float, k: int, n: int) -> float:
    """Schwarz's criterion for Gaussian errors with known variance: chi2 + k ln n."""
    return float(chi2 + k * math.log(n))


@dataclass(frozen=True)
class FitResult:
    """Outcome of a bounded least-squares fit.

    x, std : ndarray, shape (k,)   fitted parameters and their standard deviations
    cov, corr : ndarray, shape (k, k)
    chi2 : float   at the optimum; n, k: observations and parameters; bic
    at_bound : ndarray (k,) of bool   at a bound that is not the parameter's off value
    identifiable : ndarray (k,) of bool
    profile : (grid (g,), chi2 (g,)) of the start scan (one parameter), or None
    """

    x: np.ndarray
    std: np.ndarray
    cov: np.ndarray
    corr: np.ndarray
    chi2: float
    n: int
    k: int
    bic: float
    converged: bool
    nfev: int
    message: str
    residual: np.ndarray
    at_bound: np.ndarray
    identifiable: np.ndarray
    profile: tuple | None = None

    @property
    def any_at_bound(self) -> bool:
        return bool(np.any(self.at_bound))

    @property
    def all_identifiable(self) -> bool:
        return bool(np.all(self.identifiable))


def covariance(J: np.ndarray) -> np.ndarray:
    """(J^T J)^-1 via the pseudo-inverse (a flat direction gets a huge variance, not an error)."""
    JTJ = J.T @ J
    w, V = np.linalg.eigh(JTJ)
    floor = max(1e-12 * float(w.max()), 1e-30)
    inv = 1.0 / np.maximum(w, floor)
    return (V * inv) @ V.T


def _scan(resid, x0, lo, hi, scan):
    """Start point and chi2 profile from ``scan`` points across the range (one parameter)."""
    grid = np.linspace(lo[0], hi[0], scan)
    vals = np.array([float(np.sum(resid(np.array([g])) ** 2)) for g in grid])
    if vals.min() < float(np.sum(resid(x0) ** 2)):
        x0 = np.array([grid[int(np.argmin(vals))]])
    return x0, (grid, vals)


def fit_bounded(resid, x0, lower, upper, scale=None, scan: int = 0, off=None) -> FitResult:
    """Minimise ||resid(x)||^2 within [lower, upper].

    Parameters
    ----------
    resid : callable, x (k,) -> ndarray (n,)
        whitened residuals.
    x0, lower, upper, scale : array_like, shape (k,)
        start, bounds and typical size of each parameter.
    scan : int
        for k = 1, evaluate ``scan`` points across the bounds first and start at the best (guards
        against a local minimum of a nonlinear effect); they also give the chi2 profile.
    off : array_like, shape (k,), optional
        the off values: a fit at a bound equal to its off value is not "at a bound" (the effect
        is simply absent).
    """
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    x0 = np.clip(np.asarray(x0, dtype=float), lo, hi)
    scale = np.ones_like(x0) if scale is None else np.asarray(scale, dtype=float)
    if not np.all(hi > lo):
        raise InputError(f"bounds must satisfy lower < upper, got {lo} and {hi}")
    profile = None
    if scan and len(x0) == 1:
        x0, profile = _scan(resid, x0, lo, hi, scan)
    span = hi - lo
    x0 = np.clip(x0, lo + 1e-6 * span, hi - 1e-6 * span)  # trf needs an interior start
    r = least_squares(
        resid, x0, bounds=(lo, hi), x_scale=scale, method="trf", diff_step=1e-4,
        xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200,
    )  # fmt: skip
    chi2 = float(np.sum(r.fun**2))
    n, k = len(r.fun), len(x0)
    cov = covariance(np.asarray(r.jac)) * max(1.0, chi2 / max(n - k, 1))
    std = np.sqrt(np.abs(np.diag(cov)))
    d = np.where(std > 0, std, 1.0)
    off = np.full(k, np.nan) if off is None else np.asarray(off, dtype=float)
    tol = 1e-4 * span
    near_lo, near_hi = r.x - lo < tol, hi - r.x < tol
    at_bound = (near_lo & ~(np.abs(off - lo) < tol)) | (near_hi & ~(np.abs(off - hi) < tol))
    identifiable = std < 0.5 * span
    if profile is not None:
        identifiable &= bool(np.max(profile[1]) - min(chi2, np.min(profile[1])) > 1.0)
    return FitResult(
        r.x, std, cov, cov / np.outer(d, d), chi2, n, k, bic(chi2, k, n), bool(r.status > 0), int(r.nfev),
        str(r.message), r.fun, at_bound, identifiable, profile,
    )  # fmt: skip


MODEL_FORM_RMS = 1.5  # residual RMS, in measurement stds, still taken as explained


def chi2_above_noise(chi2: float, n: int, k: int = 0, p: float = 1e-4) -> bool:
    """Is chi2 beyond what noise explains?  Above :func:`noise_limit`."""
    return bool(chi2 > noise_limit(n, k, p))


def noise_limit(n: int, k: int = 0, p: float = 1e-4) -> float:
    """The larger of the (1 - p) quantile of chi2 with n - k degrees of freedom and a residual RMS
    of :data:`MODEL_FORM_RMS` stds: a fit is taken as explaining the data when what it leaves is
    noise, or within 1.5 times the stated noise (the model-form error of a coarse discretisation
    and of linearised film coefficients, which the model covariance carries only in part)."""
    from scipy.stats import chi2 as chi2_dist

    dof = max(n - k, 1)
    return float(max(chi2_dist.ppf(1.0 - p, dof), MODEL_FORM_RMS**2 * dof))


def forward_selection(
    fit_set,
    first: list[str],
    candidates: list[str],
    first_fit: FitResult,
    threshold: float = STRONG_EVIDENCE,
    max_size: int = 3,
):
    """Greedy additions while they pay: add the candidate that lowers BIC most, if by >= threshold.

    A set whose fit puts a parameter at a bound or leaves one not identifiable is not added: it
    would need more than the physical range, or the data cannot fix it.
    ``fit_set(list of ids) -> FitResult``.  Returns the steps as (ids, FitResult, delta_bic).
    """
    current, cur_fit = list(first), first_fit
    steps = [(list(current), cur_fit, 0.0)]
    while len(current) < max_size:
        best = None
        for c in candidates:
            if c in current:
                continue
            f = fit_set(current + [c])
            if f.any_at_bound or not f.all_identifiable:
                continue
            gain = cur_fit.bic - f.bic
            if best is None or gain > best[2]:
                best = (c, f, gain)
        if best is None or best[2] < threshold:
            break
        current = current + [best[0]]
        cur_fit = best[1]
        steps.append((list(current), cur_fit, best[2]))
        log.info("forward selection: + %s (BIC -%.1f)", best[0], best[2])
    return steps
