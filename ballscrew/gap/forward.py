"""The forward model: the thermal-elastic chain at each test's operating point, with effects.

:class:`ForwardModel` is built once per (spec, campaign, discretisation).  It keeps, per test and
per thermal operator (conductance factor, convection factor), the unit responses of the thermal
model to every named source, so that effects that only change sources or the ambient
(``heat_partition``, ``table_heat``, ``bearing_heat``, ``ambient_offset``) cost one matrix-vector
product, and only ``contact_conductance`` and ``convection`` re-solve (cached by factor value).
The structural stage (:mod:`gap.double_nut`) runs on the component temperature profiles, either
the computed ones or, for the substitution of DESIGN 5, the measured ones.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ballscrew.errors import InputError
from ballscrew.physics import friction as fsrc
from ballscrew.spec.model import FrictionTorqueCurve
from beam.hertz import nut_axial_constant
from beam.sensor import sensor_points_mm

from .bench_thermal import build_responses
from .double_nut import preload_approach_m, solve_double_nut
from .effects import EffectInputs, effect_inputs
from .measurements import Campaign, TestPoint
from .nuisance import apply_nuisance

log = logging.getLogger(__name__)

Profiles = dict  # component -> (x_m ndarray (n,), T_C ndarray (n,)), piecewise linear in x


@dataclass(frozen=True)
class Prediction:
    """Model values at the campaign's observations.

    T_C : ndarray, shape (m,)           at the rows of ``campaign.temperatures``
    displacement_um : ndarray, shape (n,)   at the rows of ``campaign.displacement``
    preload_N : dict test id -> (nut 1, nut 2) force at the first load step [N]
    converged : bool   every structural solve converged
    """

    T_C: np.ndarray
    displacement_um: np.ndarray
    preload_N: dict
    converged: bool
    profiles: dict  # test id -> Profiles


def _mean(profile, a_m: float, b_m: float) -> float:
    """Mean of a piecewise-linear profile over [a, b] (constant beyond its ends)."""
    x, T = profile
    if b_m <= a_m:
        return float(np.interp(a_m, x, T))
    s = np.linspace(a_m, b_m, 65)
    return float(np.trapezoid(np.interp(s, x, T), s) / (b_m - a_m))


def radial_growth_factor(spec, eff: EffectInputs) -> float:
    """Scale of the radial thermal growth in the ball interference: the spec's own
    (``beam.radial_thermal_growth``, 1 or 0) plus the ``radial_expansion`` effect's factor."""
    return (1.0 if spec.beam.radial_thermal_growth else 0.0) + eff.radial_factor


class ForwardModel:
    """The chain spec -> thermal -> structure for every test of a campaign, effects switchable.

    Parameters
    ----------
    spec : spec.Spec
    campaign : Campaign
        operating points and observation rows (sensors, load steps).
    dx_mm : float
        largest thermal cell [mm] (the diagnosis runs coarse, the synthetic truth fine).
    nuisance : dict, optional
        nuisance deviations (:mod:`gap.nuisance`), used by the synthetic truth.
    """

    def __init__(
        self, spec, campaign: Campaign, dx_mm: float = 10.0, nuisance: dict | None = None, cache_size: int = 512
    ):
        if not dx_mm > 0:
            raise InputError(f"dx_mm = {dx_mm}: must be > 0")
        self.base_spec = spec
        self.spec = apply_nuisance(spec, nuisance)
        self.campaign = campaign
        self.dx_m = dx_mm * 1e-3
        self.T_ref_C = spec.operation.ref_temperature_C
        self._specs = {t.id: self._test_spec(t) for t in campaign.tests}
        # nut axial constants C_i of the exact Hertz contact (beam.hertz), per test (no effect changes them
        # but for the ``contact_stiffness`` factor)
        self._C = {
            tid: (nut_axial_constant(s, "nut1"), nut_axial_constant(s, "nut2")) for tid, s in self._specs.items()
        }
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = cache_size
        self.n_solves = 0
        d, tt = campaign.displacement, campaign.temperatures
        self._disp_rows = {t: np.nonzero(d.test_id == t)[0] for t in campaign.test_ids}
        self._temp_rows = {t: np.nonzero(tt.test_id == t)[0] for t in campaign.test_ids}

    # ------------------------------------------------------------------ operating points
    def _test_spec(self, t: TestPoint):
        s = self.spec
        op = s.operation
        s = s.replace(
            operation=dataclasses.replace(
                op, rpm=t.rpm, ambient_C=t.ambient_C, heat_pad_W=t.heat_pad_W, reference_temperature_C=self.T_ref_C
            )
        )
        if t.nut_position_mm is not None:
            shift = t.nut_position_mm - s.nut1.x_start_mm
            for path, v in (("nut1.x_start_mm", s.nut1.x_start_mm), ("nut2.x_start_mm", s.nut2.x_start_mm)):
                s = s.with_value(path, v + shift)
            if s.table is not None:
                s = s.with_value("table.x_start_mm", s.table.x_start_mm + shift)
            for key in ("nut_x_mm", "screw_x_mm"):
                v = getattr(s.sensors.displacement, key)
                if v is not None:
                    s = s.with_value(f"sensors.displacement.{key}", v + shift)
        return s

    def friction_heat_W(self, t: TestPoint, eff: EffectInputs) -> float:
        """Q_ns = M omega (eq. 3.5) by :func:`ballscrew.physics.friction.friction_heat_W`: M from the campaign's
        measured torque curve, else the spec's curve, else M = F_n mu r_c (eq. 3.6) at the preload
        (scaled by ``preload_error``)."""
        if t.rpm == 0.0:
            return 0.0
        c, s = self.campaign, self._specs[t.id]
        if c.friction_rpm is not None:
            curve = FrictionTorqueCurve(
                tuple(float(v) for v in c.friction_rpm), tuple(float(v) for v in c.friction_torque_Nm)
            )
            s = dataclasses.replace(s, operation=dataclasses.replace(s.operation, friction_torque=curve))
        if eff.preload_factor != 1.0:
            s = dataclasses.replace(
                s, preload=dataclasses.replace(s.preload, force_N=s.preload.force_N * eff.preload_factor)
            )
        try:
            return fsrc.friction_heat_W(s)[0]
        except fsrc.SourceError as exc:
            raise InputError(
                f"test {t.id!r} at {t.rpm} rpm: no friction torque ({exc}; or give friction_torque.csv)"
            ) from exc

    # ------------------------------------------------------------------ thermal stage
    def _responses(self, test_id: str, cond: float, conv: float):
        key = (test_id, round(cond, 12), round(conv, 12))
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        ur = build_responses(self._specs[test_id], self.dx_m, conductance_factor=cond, convection_factor=conv)
        self.n_solves += 1
        self._cache[key] = ur
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return ur

    def sources_W(self, t: TestPoint, eff: EffectInputs) -> dict[str, float]:
        """Named heat sources of a test [W] (DESIGN 3.2) with the effects' additions."""
        s = self._specs[t.id]
        q = self.friction_heat_W(t, eff)
        share = s.operation.heat_partition_nut if eff.nut_share is None else eff.nut_share
        return {
            # Q_ns = Q_n + Q_s (eq. 3.4); Q_n shared by the nuts in proportion to their ball loads,
            # equal at the preloaded zero-load state of a thermal run
            "nut1_raceway": 0.5 * share * q,
            "nut2_raceway": 0.5 * share * q,
            "screw_band": (1.0 - share) * q,
            "bearing_fixed": s.operation.bearing_heat_fixed_W + eff.bearing_heat_W,
            "bearing_floating": s.operation.bearing_heat_floating_W + eff.bearing_heat_W,
            "heat_pad": t.heat_pad_W,
            "table_heat": eff.table_heat_W,
        }

    def thermal(self, t: TestPoint, eff: EffectInputs) -> Profiles:
        """Component temperature profiles of test ``t``: component -> (x_m, T_C)."""
        ur = self._responses(t.id, eff.conductance_factor, eff.convection_factor)
        powers = self.sources_W(t, eff)
        missing = [n for n, P in powers.items() if P != 0.0 and n not in ur.names]
        if missing:
            raise InputError(
                f"test {t.id!r}: heat source {missing} has no place in this assembly "
                f"(heat_pad_W needs a table); sources here: {list(ur.names)}"
            )
        T = ur.field({n: P for n, P in powers.items() if n in ur.names}, t.ambient_C + eff.ambient_offset_K)
        return {b.name: (b.x_m, T[b.name]) for b in ur.assembly.bars}

    # ------------------------------------------------------------------ structural stage
    def structural(self, t: TestPoint, eff: EffectInputs, profiles: Profiles, force_N: np.ndarray):
        """Displacement nut 1 to screw at the sensor [um] for each load, and the nut forces [N]."""
        s = self._specs[t.id]
        mm = 1e-3
        C1, C2 = (C * eff.contact_factor for C in self._C[t.id])
        Fp = s.preload.force_N * eff.preload_factor
        d01, d02 = preload_approach_m(C1, Fp), preload_approach_m(C2, Fp)
        c1 = 0.5 * sum(s.thread_range_mm("nut1")) * mm
        c2 = 0.5 * sum(s.thread_range_mm("nut2")) * mm
        e1, a2 = s.nut1.x_end_mm * mm, s.nut2.x_start_mm * mm
        xs = sensor_points_mm(s)[0] * mm  # the reduced model reads nut and screw at one x
        alpha = {p: s.material_of(p).thermal_expansion_per_K for p in s.parts}
        Tr = self.T_ref_C

        def dT(p, a, b):
            return _mean(profiles[p], a, b) - Tr

        # axial growth of the nut pair between the ball centroids against the screw's
        grow = alpha["nut1"] * (e1 - c1) * dT("nut1", c1, e1) + alpha["nut2"] * (c2 - a2) * dT("nut2", a2, c2)
        if "spacer" in profiles and a2 > e1:
            grow += alpha["spacer"] * (a2 - e1) * dT("spacer", e1, a2)
        grow -= alpha["screw"] * (c2 - c1) * dT("screw", c1, c2)
        # radial growth: interference alpha r (dT_screw - dT_nut) per nut, projected onto the
        # contact normal (cos alpha) and expressed as an axial approach (/ sin alpha cos phi)
        ca = math.radians(s.contact.contact_angle_deg)
        proj = math.cos(ca) / (math.sin(ca) * math.cos(s.lead_angle_rad))
        r0 = 0.5 * s.screw.pitch_diameter_mm * mm
        radial = radial_growth_factor(s, eff)
        rad = []
        for nut in ("nut1", "nut2"):
            a, b = (v * mm for v in s.thread_range_mm(nut))
            rad.append(radial * alpha["screw"] * r0 * (dT("screw", a, b) - dT(nut, a, b)) * proj)
        # sign convention of beam.solve: a tensile (negative) load presses nut 1 onto its balls,
        # and more approach of nut 1 moves it toward -x against the screw (a negative reading)
        force = np.asarray(force_N, dtype=float)
        res = solve_double_nut(-force, C1, C2, d01 + d02 + grow, rad[0], rad[1])
        # sensor path: nut 1 from its flange to the ball centroid and the screw from there back to
        # the sensor carry the load (bar: delta = F L / (E A)); both also grow thermally
        E = s.material_of("screw").youngs_modulus_GPa * 1e9
        En = s.material_of("nut1").youngs_modulus_GPa * 1e9
        As = math.pi / 4.0 * (s.screw.root_diameter_mm * mm) ** 2
        An = math.pi / 4.0 * ((s.nut1.outer_diameter_mm * mm) ** 2 - (s.nut1.bore_diameter_mm * mm) ** 2)
        lo, hi = min(xs, c1), max(xs, c1)
        Ls = c1 - xs
        elastic = force * Ls * (1.0 / (E * As) + 1.0 / (En * An))
        thermal = -Ls * (alpha["nut1"] * dT("nut1", lo, hi) - alpha["screw"] * dT("screw", lo, hi))
        u = -(res.delta1_m - d01) + elastic + thermal
        return u * 1e6 + eff.sensor_offset_um, res

    # ------------------------------------------------------------------ the chain
    def predict(
        self,
        effects: dict | EffectInputs | None = None,
        measured_profiles: dict | None = None,
        campaign: Campaign | None = None,
    ) -> Prediction:
        """Predict every observation of ``campaign`` (default: the model's own).

        ``measured_profiles`` (test id -> Profiles) replaces the computed temperatures of the
        components it names in the structural stage (the stage substitution of DESIGN 5).
        """
        eff = effects if isinstance(effects, EffectInputs) else effect_inputs(effects)
        c = self.campaign if campaign is None else campaign
        T = np.full(len(c.temperatures), np.nan)
        U = np.full(len(c.displacement), np.nan)
        pre, profs, ok = {}, {}, True
        tt, d = c.temperatures, c.displacement
        for t in c.tests:
            prof = self.thermal(t, eff)
            profs[t.id] = prof
            rows = np.nonzero(tt.test_id == t.id)[0]
            for i in rows:
                x, Tc = prof[tt.component[i]]
                T[i] = np.interp(tt.x_mm[i] * 1e-3, x, Tc)
            sprof = dict(prof)
            if measured_profiles is not None and t.id in measured_profiles:
                sprof.update(measured_profiles[t.id])
            rows = np.nonzero(d.test_id == t.id)[0]
            u, res = self.structural(t, eff, sprof, d.force_N[rows])
            U[rows] = u
            pre[t.id] = (float(res.force1_N[0]), float(res.force2_N[0]))
            ok &= res.converged
        return Prediction(T, U, pre, bool(ok), profs)

    def temperature_at(self, effects, test: TestPoint, component: str, x_mm) -> np.ndarray:
        """Model temperature of ``component`` at ``x_mm`` (array) in ``test`` [C]."""
        eff = effects if isinstance(effects, EffectInputs) else effect_inputs(effects)
        x, T = self.thermal(test, eff)[component]
        return np.interp(np.asarray(x_mm, dtype=float) * 1e-3, x, T)


def measured_profiles(campaign: Campaign, model_profiles: dict | None = None, spec=None) -> dict:
    """Measured temperatures interpolated along each component, per test: test -> Profiles.

    Without ``model_profiles`` the profile is piecewise linear through the sensors (constant
    beyond the outermost ones).  With them (test -> Profiles of the model) the model's profile
    gives the interpolant its shape and the residual at the sensors (measured - model) is
    interpolated and added, T = T_model + e(x), so that a component with one sensor keeps its
    computed axial shape at the measured level.  With ``spec`` as well, the parts the sensors
    cannot see take the residual of their closest neighbours: the screw under a nut without a screw
    sensor there takes that nut's residual (the balls couple the two closely), and a spacer without
    a sensor the mean residual of the two nuts.  Other components without a sensor are left out
    (the structural stage keeps the computed ones).
    """
    tt = campaign.temperatures
    out = {}
    for t in campaign.test_ids:
        prof = {}
        m = tt.test_id == t
        pts = {}
        for comp in sorted(set(tt.component[m])):
            sel = m & (tt.component == comp)
            order = np.argsort(tt.x_mm[sel])
            xs = tt.x_mm[sel][order] * 1e-3
            Ts = tt.T_C[sel][order]
            if model_profiles is None:
                prof[comp] = (xs, Ts)
                continue
            xm, Tm = model_profiles[t][comp]
            pts[comp] = (xs, Ts - np.interp(xs, xm, Tm))
        if model_profiles is not None:
            if spec is not None:
                nut_res = {n: float(np.mean(pts[n][1])) for n in ("nut1", "nut2") if n in pts}
                if "screw" in pts:
                    xs, es = pts["screw"]
                    for n, e in nut_res.items():
                        a, b = (v * 1e-3 for v in spec.thread_range_mm(n))
                        if not np.any((xs >= a) & (xs <= b)):
                            xs, es = np.append(xs, 0.5 * (a + b)), np.append(es, e)
                    order = np.argsort(xs)
                    pts["screw"] = (xs[order], es[order])
                if "spacer" in model_profiles[t] and "spacer" not in pts and len(nut_res) == 2:
                    xm = model_profiles[t]["spacer"][0]
                    pts["spacer"] = (xm[:1], np.array([np.mean(list(nut_res.values()))]))
            for comp, (xs, es) in pts.items():
                xm, Tm = model_profiles[t][comp]
                prof[comp] = (xm, Tm + np.interp(xm, xs, es))
        out[t] = prof
    return out
