"""The sim-to-real gap diagnosis: where, which effect, how far (DESIGN 5).

:func:`diagnose` fits every catalogued effect alone (bounded least squares on residuals
normalised by the measurement std), ranks them by BIC, adds effects greedily while they pay
(Delta BIC >= 6), reports effects that the data cannot tell apart as indistinguishable (with the
measurement that would separate them), and measures the shrink of the residual on the fitted
data and on held-out tests (leave one test out).

Model covariance.  The material data are known within stated tolerances (:mod:`gap.nuisance`)
and the diagnosis runs a coarse discretisation; both are carried as a covariance of the
predictions, Sigma = I + sum_k j_k j_k^T / 3 + d d^T (uniform nuisance within +-tol has variance
tol^2/3; d the change from halving the cell size), in units of the measurement std.  Residuals
are whitened with its Cholesky factor, so chi2 and BIC stay on the measurement-noise scale.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import cholesky, solve_triangular

from . import effects as fx
from .forward import ForwardModel, measured_profiles
from .measurements import Campaign
from .nuisance import NUISANCE
from .pipeline_backend import make_model
from .stats import STRONG_EVIDENCE, chi2_above_noise, fit_bounded, forward_selection, noise_limit
from .where import decomposition_rows, load_step_rows, sensor_rows, stage_share

log = logging.getLogger(__name__)

DIAGNOSIS_DX_MM = 10.0
CORRELATED = 0.9  # |rho| above which two effects' parameters are called strongly correlated
CLOSE_BIC = 2.0  # BIC difference below which the data do not prefer one effect (Kass & Raftery)


@dataclass(frozen=True)
class EffectRow:
    """One effect fitted alone (a ``ranking`` row of report.json).

    RMS values are of the residuals normalised by the measurement std after the nuisance
    calibration (:meth:`_Problem.calibrated`); ``heldout_*`` leave one test out (fit on the
    others, nuisances calibrated on the others, predict it); ``*_K`` and ``*_um`` are the same
    residuals in physical units; ``rms_raw_*`` without the calibration.
    """

    effect: str
    params: dict
    param_std: dict
    delta_bic: float
    rms_before: float
    rms_after: float
    heldout_rms_before: float
    heldout_rms_after: float
    rms_K_before: float
    rms_K_after: float
    rms_um_before: float
    rms_um_after: float
    rms_raw_before: float  # without the nuisance calibration
    rms_raw_after: float
    heldout_rms_K_before: float
    heldout_rms_K_after: float
    heldout_rms_um_before: float
    heldout_rms_um_after: float
    chi2: float
    converged: bool

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class Diagnosis:
    verdict: str
    best: list
    ranking: list  # EffectRow, best first
    where: dict
    selection: list  # [{effects, params, param_std, delta_bic}]
    separating: dict | None
    n: int
    chi2_before: float
    chi2_after: float
    noise_level: dict
    baseline_T_C: np.ndarray
    baseline_um: np.ndarray
    best_T_C: np.ndarray | None
    best_um: np.ndarray | None
    best_fit: dict = field(default_factory=dict)
    timings_s: dict = field(default_factory=dict)
    verification: dict | None = None

    def to_json(self) -> dict:
        """The report.json structure (DESIGN 5 names; extra keys added, never renamed)."""
        return {
            "verdict": self.verdict,
            "best": list(self.best),
            "ranking": [r.as_dict() for r in self.ranking],
            "where": self.where,
            "selection": self.selection,
            "separating_measurement": self.separating,
            "n_observations": self.n,
            "chi2_before": self.chi2_before,
            "chi2_after": self.chi2_after,
            "noise_level": self.noise_level,
            "timings_s": self.timings_s,
            "verification": self.verification,
        }


class _Problem:
    """Data, whitening and parameter maps shared by every fit of one diagnosis."""

    def __init__(self, fm: ForwardModel, campaign: Campaign, dx_mm: float, backend: str = "reduced"):
        self.fm, self.c, self.backend = fm, campaign, backend
        self.y = np.concatenate([campaign.temperatures.T_C, campaign.displacement.displacement_um])
        self.sig = np.concatenate([campaign.temperatures.std_C, campaign.displacement.std_um])
        self.nT = len(campaign.temperatures)
        self.dx_mm = dx_mm
        p0 = fm.predict(None)
        self.p0 = np.concatenate([p0.T_C, p0.displacement_um])
        self.Jn = self.nuisance_columns(None)
        self.Sigma = np.eye(len(self.y)) + self.Jn @ self.Jn.T

    def nuisance_columns(self, effects: dict | None) -> np.ndarray:
        """Prediction changes per nuisance (1 std of a uniform within the tolerance) and from
        halving the cell size, at the state ``effects``, in units of the measurement std, (n, m)."""
        fm, campaign, dx_mm = self.fm, self.c, self.dx_mm
        p = self.predict(effects)
        cols = []
        mesh = getattr(fm, "mesh", None)
        for name, (_, tol) in NUISANCE.items():
            pk = make_model(self.backend, fm.base_spec, campaign, dx_mm, {name: tol}, mesh).predict(effects)
            cols.append((np.concatenate([pk.T_C, pk.displacement_um]) - p) / self.sig / np.sqrt(3.0))
        if self.backend == "reduced":
            ph = ForwardModel(fm.base_spec, campaign, dx_mm=0.5 * dx_mm).predict(effects)
            cols.append((np.concatenate([ph.T_C, ph.displacement_um]) - p) / self.sig)
        return np.column_stack(cols)

    def calibrated(
        self, z: np.ndarray, train: np.ndarray, evaluate: np.ndarray, Jn: np.ndarray | None = None
    ) -> np.ndarray:
        """Residuals z[evaluate] after the nuisance calibration learnt on z[train].

        nu = argmin |z_train + J_train nu|^2 + |nu|^2 (the nuisances within their tolerances;
        profiling nu out of this is the whitened chi2, Woodbury), applied to the evaluated rows.
        """
        Jn = self.Jn if Jn is None else Jn
        J = Jn[train]
        nu = -np.linalg.solve(J.T @ J + np.eye(J.shape[1]), J.T @ z[train])
        return z[evaluate] + Jn[evaluate] @ nu

    def rows(self, camp: Campaign) -> np.ndarray:
        mT = np.isin(self.c.temperatures.test_id, list(camp.test_ids))
        mD = np.isin(self.c.displacement.test_id, list(camp.test_ids))
        return np.concatenate([np.nonzero(mT)[0], self.nT + np.nonzero(mD)[0]])

    def whitener(self, idx: np.ndarray, Jn: np.ndarray | None = None):
        S = self.Sigma[np.ix_(idx, idx)] if Jn is None else np.eye(len(idx)) + Jn[idx] @ Jn[idx].T
        L = cholesky(S, lower=True)
        return lambda z: solve_triangular(L, z, lower=True)

    def predict(self, effects: dict, camp: Campaign | None = None) -> np.ndarray:
        p = self.fm.predict(effects, campaign=camp)
        return np.concatenate([p.T_C, p.displacement_um])


def _params(ids):
    ps = [(eid, p) for eid in ids for p in fx.get(eid).params]
    return ps


def _to_effects(ps, x) -> dict:
    out: dict = {}
    for (eid, p), v in zip(ps, x):
        out.setdefault(eid, {})[p.name] = float(v)
    return out


def _rms(z) -> float:
    return float(np.sqrt(np.mean(np.square(z)))) if len(z) else float("nan")


def diagnose(
    spec,
    campaign: Campaign,
    dx_mm: float = DIAGNOSIS_DX_MM,
    effect_ids=fx.EFFECT_IDS,
    threshold: float = STRONG_EVIDENCE,
    heldout: bool = True,
    backend: str = "reduced",
    mesh=None,
    scan: int = 13,
    verify: str | None = None,
) -> Diagnosis:
    """Diagnose the gap between ``spec``'s model and ``campaign``.

    Parameters
    ----------
    spec : spec.Spec
    campaign : Campaign
        validated measurements (:func:`gap.measurements.load_campaign`).
    dx_mm : float
        thermal cell size of the diagnosis model [mm].
    effect_ids : sequence of str
        catalogue effects to consider (DESIGN 5 ids).
    threshold : float
        Delta BIC an effect must reach to count (6: strong evidence).
    heldout : bool
        run the leave-one-test-out check for every effect.
    backend : str
        forward model: "reduced" (:class:`gap.forward.ForwardModel`, fast, the default), "1d" or
        "3d" (:class:`gap.pipeline_backend.PipelineForwardModel`: the project's stages).
    mesh : TetMesh, optional
        a mesh of ``spec`` for the "3d" backend (default: a coarse one is made).
    scan : int
        grid points of the start scan of each single-effect fit.
    verify : str, optional
        "1d" or "3d": refit the diagnosed effects on the project's stages
        (:func:`verify_on_pipeline`) and report the residual there before and after.
    """
    t0 = time.perf_counter()
    timings = {}
    for e in effect_ids:
        fx.get(e)
    fm = make_model(backend, spec, campaign, dx_mm, None, mesh)
    P = _Problem(fm, campaign, dx_mm, backend)
    all_idx = np.arange(len(P.y))
    W = P.whitener(all_idx)
    n = len(P.y)
    z0 = (P.p0 - P.y) / P.sig
    chi2_0 = float(np.sum(W(z0) ** 2))
    timings["setup"] = time.perf_counter() - t0

    def fit_on(ids, camp=None, x0=None, scan=0, Jn=None):
        ps = _params(ids)
        idx = all_idx if camp is None else P.rows(camp)
        Wi = W if (camp is None and Jn is None) else P.whitener(idx, Jn)
        y, sig = P.y[idx], P.sig[idx]

        def resid(x):
            return Wi((P.predict(_to_effects(ps, x), camp) - y) / sig)

        start = [fx.get(eid).off(spec)[p.name] for eid, p in ps] if x0 is None else x0
        return ps, fit_bounded(
            resid, start, [p.lower for _, p in ps], [p.upper for _, p in ps], [p.scale for _, p in ps], scan=scan
        )

    # ---- every effect alone
    singles: dict[str, tuple] = {}
    Jfit: dict[str, np.ndarray] = {}
    t1 = time.perf_counter()
    for eid in effect_ids:
        ps, f = fit_on([eid], scan=scan)
        # the nuisance scatter depends on the state (more heat, more scatter): re-evaluate the
        # model covariance at the fit and refit (the profiled chi2 of the linearised nuisances)
        Jfit[eid] = P.nuisance_columns(_to_effects(ps, f.x))
        ps, f = fit_on([eid], x0=f.x, Jn=Jfit[eid])
        singles[eid] = (ps, f)
        log.info("%s: chi2 %.1f -> %.1f (dBIC %.1f)", eid, chi2_0, f.chi2, chi2_0 - f.bic)
    timings["single_fits"] = time.perf_counter() - t1
    order = sorted(effect_ids, key=lambda e: singles[e][1].bic)

    # ---- how far: normalised and physical RMS, on the fitted data and held out
    t1 = time.perf_counter()
    rows = []
    nT = P.nT
    for eid in order:
        ps, f = singles[eid]
        eff = _to_effects(ps, f.x)
        pe = P.predict(eff)
        ze = (pe - P.y) / P.sig
        Je = Jfit[eid]
        c0 = P.calibrated(z0, all_idx, all_idx)
        ce = P.calibrated(ze, all_idx, all_idx, Je)
        ho_before, ho_after, ho_idx = c0, ce, all_idx
        if heldout and len(campaign.tests) > 1:
            hb, ha, hi = [], [], []
            for t in campaign.test_ids:
                rest = campaign.without(t)
                _, fl = fit_on([eid], camp=rest, x0=f.x, Jn=Je)
                tr, ev = P.rows(rest), P.rows(campaign.subset([t]))
                zl = (P.predict(_to_effects(ps, fl.x)) - P.y) / P.sig
                ha.append(P.calibrated(zl, tr, ev, Je))
                hb.append(P.calibrated(z0, tr, ev))
                hi.append(ev)
            ho_before, ho_after, ho_idx = np.concatenate(hb), np.concatenate(ha), np.concatenate(hi)
        isT = ho_idx < nT
        ho_sig = P.sig[ho_idx]
        sT, sU = P.sig[:nT], P.sig[nT:]
        rows.append(
            EffectRow(
                effect=eid,
                params={p.name: float(v) for (_, p), v in zip(ps, f.x)},
                param_std={p.name: float(s) for (_, p), s in zip(ps, f.std)},
                delta_bic=float(chi2_0 - f.bic),
                rms_before=_rms(c0),
                rms_after=_rms(ce),
                heldout_rms_before=_rms(ho_before),
                heldout_rms_after=_rms(ho_after),
                rms_K_before=_rms(c0[:nT] * sT),
                rms_K_after=_rms(ce[:nT] * sT),
                rms_um_before=_rms(c0[nT:] * sU),
                rms_um_after=_rms(ce[nT:] * sU),
                rms_raw_before=_rms(z0),
                rms_raw_after=_rms(ze),
                heldout_rms_K_before=_rms((ho_before * ho_sig)[isT]),
                heldout_rms_K_after=_rms((ho_after * ho_sig)[isT]),
                heldout_rms_um_before=_rms((ho_before * ho_sig)[~isT]),
                heldout_rms_um_after=_rms((ho_after * ho_sig)[~isT]),
                chi2=f.chi2,
                converged=f.converged,
            )
        )
    timings["heldout"] = time.perf_counter() - t1

    # ---- which: significance, forward selection, identifiability
    t1 = time.perf_counter()
    top = order[0]
    best_gain = chi2_0 - singles[top][1].bic
    selection, separating, best = [], None, []
    chi2_after = chi2_0
    best_fx = None
    if best_gain < threshold:
        verdict = "unexplained" if chi2_above_noise(chi2_0, n) else "none"
    else:
        significant = [e for e in order if chi2_0 - singles[e][1].bic >= threshold]

        def fit_set(ids):
            x0 = []
            for e in ids:
                x0 += list(singles[e][1].x)
            return fit_on(ids, x0=x0, Jn=Jfit[ids[0]])[1]

        steps = forward_selection(fit_set, [top], significant, singles[top][1], threshold)
        for ids, f, _gain in steps:
            ps = _params(ids)
            selection.append(
                {
                    "effects": ids,
                    "params": _to_effects(ps, f.x),
                    "param_std": _to_effects(ps, f.std),
                    "delta_bic": float(chi2_0 - f.bic),
                    "chi2": f.chi2,
                }
            )
        final = steps[-1][1]
        chi2_after = final.chi2
        best_fx = _to_effects(_params(steps[-1][0]), final.x)
        # effects the data cannot tell apart from the top one
        twins = []
        fA = singles[top][1]
        for e in significant[1:]:
            fB = singles[e][1]
            close = fB.bic - fA.bic < CLOSE_BIC
            ps, fj = fit_on([top, e], x0=list(fA.x) + list(fB.x), Jn=Jfit[top])
            kA = len(fA.x)
            rho = float(np.max(np.abs(fj.corr[:kA, kA:])))
            off = np.array([fx.get(eid).off(spec)[p.name] for eid, p in ps[:kA]])
            flat = bool(np.any(fj.std[:kA] > np.abs(fj.x[:kA] - off))) and fj.bic > fA.bic - threshold
            if close or (rho > CORRELATED and fB.bic - fA.bic < threshold) or (flat and fB.bic - fA.bic < threshold):
                twins.append((e, rho, close, flat))
        # the nuisance and discretisation scatter grow with the heat: judge the remaining residual
        # with the model covariance re-evaluated at the fitted state
        Jb = P.nuisance_columns(best_fx)
        zb = (P.predict(best_fx) - P.y) / P.sig
        chi2_after = float(zb @ np.linalg.solve(np.eye(n) + Jb @ Jb.T, zb))
        if chi2_above_noise(chi2_after, n, final.k):
            verdict, best = "unexplained", []
        elif twins:
            verdict = "indistinguishable"
            best = [top] + [t[0] for t in twins][:2]
            separating = separating_measurement(
                fm, campaign, _to_effects(*_pair(singles, top)), _to_effects(*_pair(singles, twins[0][0]))
            )
            separating["effects"] = [top, twins[0][0]]
            separating["correlation"] = twins[0][1]
        else:
            verdict, best = "effect", [top]
    timings["selection"] = time.perf_counter() - t1

    # ---- where: residuals, decomposition, stage substitution
    t1 = time.perf_counter()
    base = fm.predict(None)
    sub = fm.predict(None, measured_profiles=measured_profiles(campaign, base.profiles, spec))
    where = {
        "stage_share": stage_share(campaign, base.displacement_um, sub.displacement_um),
        "sensors": sensor_rows(campaign, base.T_C),
        "load_steps": load_step_rows(campaign, base.displacement_um),
        "decomposition": decomposition_rows(campaign, base.displacement_um),
    }
    bT = bU = None
    if best_fx is not None:
        pb = fm.predict(best_fx)
        bT, bU = pb.T_C, pb.displacement_um
        where["sensors_after"] = sensor_rows(campaign, bT)
        where["decomposition_after"] = decomposition_rows(campaign, bU)
    timings["where"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - t0
    timings["thermal_solves"] = fm.n_solves
    timings["backend"] = backend
    noise = {
        "std_C_median": float(np.median(campaign.temperatures.std_C)) if len(campaign.temperatures) else None,
        "std_um_median": float(np.median(campaign.displacement.std_um)),
        "chi2_noise_limit": noise_limit(n),
    }
    ver = None
    if verify is not None and best_fx:
        t1 = time.perf_counter()
        ver = verify_on_pipeline(spec, campaign, best_fx, verify, mesh)
        timings["verification"] = time.perf_counter() - t1
    return Diagnosis(
        verdict,
        best,
        rows,
        where,
        selection,
        separating,
        n,
        chi2_0,
        chi2_after,
        noise,
        base.T_C,
        base.displacement_um,
        bT,
        bU,
        best_fx or {},
        timings,
        ver,
    )


def verify_on_pipeline(spec, campaign: Campaign, effects: dict, backend: str = "1d", mesh=None) -> dict:
    """Refit ``effects`` (starting from the diagnosis's values) on the pipeline backend.

    Returns the normalised residual RMS of the pipeline model without and with the refitted
    effects (no nuisance calibration), the refitted parameters with their std, and the RMS in K
    and um: a check that the effect found with the fast model also closes the gap of the
    project's own stages.
    """
    fm = make_model(backend, spec, campaign, DIAGNOSIS_DX_MM, None, mesh)
    y = np.concatenate([campaign.temperatures.T_C, campaign.displacement.displacement_um])
    sig = np.concatenate([campaign.temperatures.std_C, campaign.displacement.std_um])
    nT = len(campaign.temperatures)
    ids = list(effects)
    ps = _params(ids)

    def z_of(eff):
        p = fm.predict(eff)
        return (np.concatenate([p.T_C, p.displacement_um]) - y) / sig

    z0 = z_of(None)
    x0 = [effects[e][p.name] for e, p in ps]
    f = fit_bounded(
        lambda x: z_of(_to_effects(ps, x)),
        x0,
        [p.lower for _, p in ps],
        [p.upper for _, p in ps],
        [p.scale for _, p in ps],
    )
    z1 = f.residual
    return {
        "backend": backend,
        "effects": ids,
        "params": _to_effects(ps, f.x),
        "param_std": _to_effects(ps, f.std),
        "rms_before": _rms(z0),
        "rms_after": _rms(z1),
        "rms_K_before": _rms(z0[:nT] * sig[:nT]),
        "rms_K_after": _rms(z1[:nT] * sig[:nT]),
        "rms_um_before": _rms(z0[nT:] * sig[nT:]),
        "rms_um_after": _rms(z1[nT:] * sig[nT:]),
        "converged": f.converged,
        "evaluations": f.nfev,
    }


def _pair(singles, eid):
    ps, f = singles[eid]
    return ps, f.x


def separating_measurement(fm: ForwardModel, campaign: Campaign, eff_a: dict, eff_b: dict) -> dict:
    """The single extra observation where two fitted explanations differ most, in noise units.

    Candidates: a temperature sensor anywhere along any component in any test (noise: the median
    temperature std), and the displacement at loads from -6 to +3 kN (noise: the median
    displacement std).
    """
    sT = float(np.median(campaign.temperatures.std_C)) if len(campaign.temperatures) else 0.05
    sU = float(np.median(campaign.displacement.std_um))
    best = {"z": -1.0}
    ea, eb = fx.effect_inputs(eff_a), fx.effect_inputs(eff_b)
    forces = np.linspace(-6000.0, 3000.0, 19)
    for t in campaign.tests:
        pa, pb = fm.thermal(t, ea), fm.thermal(t, eb)
        for comp in pa:
            x, Ta = pa[comp]
            dT = np.abs(Ta - pb[comp][1])
            i = int(np.argmax(dT))
            if dT[i] / sT > best["z"]:
                best = {
                    "kind": "temperature",
                    "test_id": t.id,
                    "component": comp,
                    "x_mm": float(x[i] * 1e3),
                    "difference": float(dT[i]),
                    "unit": "K",
                    "z": float(dT[i] / sT),
                }
        ua, _ = fm.structural(t, ea, pa, forces)
        ub, _ = fm.structural(t, eb, pb, forces)
        du = np.abs(ua - ub)
        i = int(np.argmax(du))
        if du[i] / sU > best["z"]:
            best = {
                "kind": "displacement",
                "test_id": t.id,
                "force_N": float(forces[i]),
                "difference": float(du[i]),
                "unit": "um",
                "z": float(du[i] / sU),
            }
    return best
