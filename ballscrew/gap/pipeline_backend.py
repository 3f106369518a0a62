"""The forward model on the project's own stages: 1D or 3D thermal, then the beam model.

:class:`PipelineForwardModel` has the interface of :class:`gap.forward.ForwardModel` (``predict``,
``thermal``, ``structural``) but runs

- thermal ``"1d"``: :func:`beam.thermal1d.solve` (the reference's 1D model, section 4.3) with the
  thermal effects as its arguments, at the beam layout nodes;
- thermal ``"3d"``: one mesh (:func:`fem3d.mesh.mesh_spec`) for the campaign, per test and
  thermal operator (conductance factor, convection factor) the unit responses of every named
  source (:func:`fem3d.thermal.unit_responses`, h frozen at the operating point), each reduced
  once onto the beam nodes (:class:`reduce.PlaneCuts`, the reduction is linear in the field), so
  a new set of source powers or ambient costs a weighted sum of reduced responses.  The two
  effects that change the operator (``contact_conductance``, ``convection``) are tabulated once
  per campaign on a log-spaced grid of factors inside their bounds (:func:`operator_grid`, the
  nominal factor 1 a grid point) and the reduced responses interpolated per beam node by a cubic
  spline in log(factor) (:class:`scipy.interpolate.CubicSpline`, not-a-knot); a state with both
  factors off nominal is solved directly.  Solved operators are kept in a module-wide cache keyed
  by the thermal problem itself, so models that differ only in structural data (the Young's
  modulus nuisance) or are rebuilt for the same campaign share them; a test whose sources are all
  zero is at the air temperature whatever the operator and solves nothing;
- structure: :func:`beam.solve` on those temperatures, with ``preload_error`` as a scaled preload
  and ``contact_stiffness`` as a scaled Hertz constant (compliance eta / f, so Q = f K delta^1.5).
  ``radial_expansion`` as the beam model's radial thermal growth of raceways and balls
  (``beam.solve(radial_factor=...)``, on top of the spec's ``beam.radial_thermal_growth``).

Beam solves are cached by their inputs (test, preload and contact factors, node temperatures,
loads), so effects that leave a test's temperatures unchanged do not re-solve its beam.

The measured friction torque of the campaign replaces the spec's (eq. 3.5), as in the reduced
model.
"""

from __future__ import annotations

import dataclasses
import logging
import weakref
from collections import OrderedDict
from types import SimpleNamespace

import numpy as np

from ballscrew.errors import InputError, SolveError

from . import effects as fx
from .effects import EffectInputs
from .forward import ForwardModel, radial_growth_factor
from .measurements import Campaign, TestPoint

log = logging.getLogger(__name__)

BACKENDS = ("reduced", "1d", "3d")
GRID_PER_SIDE = 5  # grid factors on each side of the nominal 1 (11 per effect)
_SHARED: OrderedDict = OrderedDict()  # (mesh, thermal problem) -> reduced unit responses (n_sources, n_rows)
_SHARED_SIZE = 1000  # a few hundred kB: reduced responses are (n_sources, n_rows) arrays


def operator_grid(effect_id: str, per_side: int = GRID_PER_SIDE) -> np.ndarray:
    """Factors at which the reduced responses of ``effect_id`` are tabulated, shape (2 per_side + 1,).

    Log-spaced from the lower bound to 1 and from 1 to the upper bound, so that the nominal
    operator is a grid point and the off state is exact.
    """
    p = fx.get(effect_id).params[0]
    if effect_id not in fx.THERMAL_OPERATOR_EFFECTS:
        raise InputError(
            f"operator_grid: {effect_id!r} does not change the thermal operator; allowed {fx.THERMAL_OPERATOR_EFFECTS}"
        )
    if not (isinstance(per_side, int) and per_side >= 2):
        raise InputError(f"per_side = {per_side!r}: allowed an integer >= 2")
    lo = np.geomspace(p.lower, 1.0, per_side + 1)
    hi = np.geomspace(1.0, p.upper, per_side + 1)
    return np.concatenate([lo[:-1], [1.0], hi[1:]])


class PipelineError(SolveError):
    """A stage of the pipeline backend did not converge."""


class PipelineForwardModel(ForwardModel):
    """Forward model on beam.thermal1d or fem3d + reduce, and beam.solve.

    Parameters
    ----------
    spec, campaign, nuisance : as :class:`ForwardModel`
    thermal : "1d" | "3d"
    size_mm, nut_size_mm : float
        mesh sizes of the 3D model (default: coarse, 14 and 6 mm).
    mesh : TetMesh, optional
        a mesh of ``spec`` to reuse (3D).
    interpolate : bool
        3D: interpolate the reduced responses over :func:`operator_grid` for a changed
        conductance or convection factor (True: for fits, which evaluate many factors), or solve
        every factor directly (False: exact, for models evaluated at few states, such as the
        synthetic truth and nuisance models).
    grid_per_side : int
        grid factors on each side of 1 (:func:`operator_grid`).
    """

    def __init__(
        self,
        spec,
        campaign: Campaign,
        thermal: str = "1d",
        nuisance: dict | None = None,
        size_mm: float = 14.0,
        nut_size_mm: float = 6.0,
        mesh=None,
        cache_size: int = 64,
        interpolate: bool = False,
        grid_per_side: int = GRID_PER_SIDE,
    ):
        if thermal not in ("1d", "3d"):
            raise InputError(f"thermal backend {thermal!r}; allowed '1d', '3d'")
        super().__init__(spec, campaign, dx_mm=10.0, nuisance=nuisance, cache_size=cache_size)
        import beam

        self.kind = thermal
        if campaign.friction_rpm is not None:
            from ballscrew.spec.model import FrictionTorqueCurve

            curve = FrictionTorqueCurve(
                tuple(float(v) for v in campaign.friction_rpm), tuple(float(v) for v in campaign.friction_torque_Nm)
            )
            self._specs = {
                k: s.replace(operation=dataclasses.replace(s.operation, friction_torque=curve))
                for k, s in self._specs.items()
            }
        self._layouts = {k: beam.layout(s) for k, s in self._specs.items()}
        self._pipe_cache: OrderedDict = OrderedDict()
        self._beam_cache: OrderedDict = OrderedDict()
        self._splines: dict = {}
        self._source_names = None
        self.interpolate = bool(interpolate)
        self.grid_per_side = grid_per_side
        self.mesh = None
        if thermal == "3d":
            if any(t.nut_position_mm is not None for t in campaign.tests):
                raise InputError("3d backend: tests with nut_position_mm need one mesh per position; use '1d'")
            from fem3d.mesh import mesh_spec
            from reduce import cut_planes

            self.mesh = mesh if mesh is not None else mesh_spec(self.spec, size_mm=size_mm, nut_size_mm=nut_size_mm)
            lay = next(iter(self._layouts.values()))
            nodes = {c: x for c, x in lay.nodes_x_m.items() if c in self.mesh.part_names}
            for p in self.mesh.part_names:  # parts without beam nodes (table, bearings): a node row for sensors
                if p not in nodes:
                    a, b = (v * 1e-3 for v in self.spec.part_range_mm(p))
                    nodes[p] = np.linspace(a + 1e-4, b - 1e-4, max(3, int((b - a) / 0.01)))
            self._cuts = cut_planes(self.mesh.points_m, self.mesh.tets, self.mesh.tet_part, self.mesh.part_names, nodes)
            off = self._cuts.row_offsets
            self._x_rows = [np.array(self._cuts.x_m[off[k] : off[k + 1]]) for k in range(len(self._cuts.components))]

    # ------------------------------------------------------------------ thermal stage
    def _solve_operator(self, test_id: str, cond: float, conv: float) -> np.ndarray:
        """Reduced unit responses of test ``test_id`` at (cond, conv) [K/W], (n_sources, n_rows)."""
        from fem3d.problem import problem_from_spec
        from fem3d.thermal import unit_responses

        s = self._specs[test_id]
        prob = dataclasses.replace(
            problem_from_spec(s, self.mesh), nut_screw_conductance_factor=cond, convection_factor=conv
        )
        # the operator is fixed by the problem (conductivities, faces, sources that freeze h) and the
        # spec's operation and thermal settings (the correlations read them); the mesh by identity
        key = (id(self.mesh), self.mesh.n_nodes, repr(prob), repr(s.operation), repr(s.thermal))
        hit = _SHARED.get(key)
        if hit is not None and hit[0]() is self.mesh:  # the id of a freed mesh may be reused
            _SHARED.move_to_end(key)
            self._check_sources(test_id, hit[1])
            return hit[2]
        ur = unit_responses(self.mesh, prob)
        if not ur.converged:
            raise PipelineError(
                f"3d thermal of test {test_id!r} (conductance x{cond:.3g}, convection x{conv:.3g}) did not converge"
            )
        self.n_solves += 1
        names = tuple(sorted(ur.responses_K_per_W))
        self._check_sources(test_id, names)
        R = np.vstack([self._cuts.reduce(ur.responses_K_per_W[n]).T_mean_C for n in names])
        R.flags.writeable = False
        _SHARED[key] = (weakref.ref(self.mesh), names, R)
        if len(_SHARED) > _SHARED_SIZE:
            _SHARED.popitem(last=False)
        return R

    def _check_sources(self, test_id: str, names: tuple) -> None:
        if self._source_names is None:
            self._source_names = names
        elif names != self._source_names:
            raise PipelineError(
                f"3d model of test {test_id!r}: sources {list(names)}, expected {list(self._source_names)}"
            )

    def _spline(self, test_id: str, effect_id: str):
        """Cubic spline in log(factor) of the reduced responses over :func:`operator_grid`."""
        from scipy.interpolate import CubicSpline

        key = (test_id, effect_id)
        sp = self._splines.get(key)
        if sp is None:
            g = operator_grid(effect_id, self.grid_per_side)
            ops = [
                self._solve_operator(test_id, f, 1.0)
                if effect_id == "contact_conductance"
                else self._solve_operator(test_id, 1.0, f)
                for f in g
            ]
            sp = CubicSpline(np.log(g), np.stack(ops), axis=0)
            self._splines[key] = sp
        return sp

    def _reduced_responses(self, test_id: str, cond: float, conv: float) -> np.ndarray:
        """Reduced unit responses (n_sources, n_rows) [K/W] of a test at (cond, conv).

        With ``interpolate`` and one factor off nominal (inside the grid): from the spline over
        the grid; else a direct solve (cached)."""
        key = (test_id, round(cond, 12), round(conv, 12))
        hit = self._pipe_cache.get(key)
        if hit is not None:
            self._pipe_cache.move_to_end(key)
            return hit
        eid, f = ("contact_conductance", cond) if conv == 1.0 else ("convection", conv)
        sp = None
        if self.interpolate and (cond == 1.0) != (conv == 1.0):
            sp = self._spline(test_id, eid)
        if sp is not None and sp.x[0] <= np.log(f) <= sp.x[-1]:  # no extrapolation
            R = sp(np.log(f))
        else:
            R = self._solve_operator(test_id, cond, conv)
        self._pipe_cache[key] = R
        if len(self._pipe_cache) > self._cache_size:
            self._pipe_cache.popitem(last=False)
        return R

    def thermal(self, t: TestPoint, eff: EffectInputs):
        s = self._specs[t.id]
        if self.kind == "1d":
            from beam import thermal1d

            share = s.operation.heat_partition_nut if eff.nut_share is None else eff.nut_share
            r = thermal1d.solve(
                s,
                self._layouts[t.id],
                heat_partition_nut=share,
                nut_screw_conductance_factor=eff.conductance_factor,
                convection_factor=eff.convection_factor,
                table_heat_W=eff.table_heat_W,
                bearing_heat_W=2.0 * eff.bearing_heat_W,
                ambient_offset_K=eff.ambient_offset_K,
            )
            self.n_solves += 1
            if not r.converged:
                raise PipelineError(f"1d thermal of test {t.id!r} did not converge ({r.iterations} iterations)")
            return {c: (np.asarray(x), np.asarray(T)) for c, (x, T) in r.fields.items()}
        powers = self.sources_W(t, eff)
        air = t.ambient_C + eff.ambient_offset_K
        if any(P != 0.0 for P in powers.values()):
            R = self._reduced_responses(t.id, eff.conductance_factor, eff.convection_factor)
            missing = [n for n, P in powers.items() if P != 0.0 and n not in self._source_names]
            if missing:
                raise PipelineError(f"3d model of test {t.id!r} has no source {missing}")
            T = air + np.array([powers.get(n, 0.0) for n in self._source_names]) @ R
        else:  # no heat: the air temperature whatever the operator
            T = np.full(self._cuts.x_m.size, air)
        off = self._cuts.row_offsets
        return {c: (self._x_rows[k], T[off[k] : off[k + 1]]) for k, c in enumerate(self._cuts.components)}

    # ------------------------------------------------------------------ structural stage
    def structural(self, t: TestPoint, eff: EffectInputs, profiles, force_N: np.ndarray):
        import beam
        from beam import hertz as bh

        s = self._specs[t.id]
        lay = self._layouts[t.id]
        temps = {c: np.interp(x, *profiles[c]) for c, x in lay.nodes_x_m.items() if c in profiles}
        force = np.asarray(force_N, dtype=float)
        radial = radial_growth_factor(s, eff)
        key = (
            t.id,
            eff.preload_factor,
            eff.contact_factor,
            radial,
            force.tobytes(),
            tuple((c, v.tobytes()) for c, v in sorted(temps.items())),
        )
        hit = self._beam_cache.get(key)
        if hit is None:
            s_eff = s.replace(
                loads=dataclasses.replace(s.loads, force_N=tuple(float(f) for f in force)),
                preload=dataclasses.replace(s.preload, force_N=s.preload.force_N * eff.preload_factor),
            )
            contact = bh.ball_contact(s_eff)
            if eff.contact_factor != 1.0:
                # Q = f K delta^1.5: the compliances eta scale by 1 / f
                f = eff.contact_factor
                contact = dataclasses.replace(
                    contact,
                    screw=dataclasses.replace(contact.screw, eta_per_Pa=contact.screw.eta_per_Pa / f),
                    nut=dataclasses.replace(contact.nut, eta_per_Pa=contact.nut.eta_per_Pa / f),
                )
            res = beam.solve(s_eff, temps, layout=lay, contact=contact, radial_factor=radial)
            if not res.converged:
                raise PipelineError(f"beam solve of test {t.id!r} failed at {res.failed_step}: {res.message}")
            hit = (
                np.asarray(res.displacement_um, dtype=float),
                res.preload_N["nut1"]["after"],
                res.preload_N["nut2"]["after"],
            )
            self._beam_cache[key] = hit
            if len(self._beam_cache) > 4 * self._cache_size:
                self._beam_cache.popitem(last=False)
        else:
            self._beam_cache.move_to_end(key)
        u_beam, F1, F2 = hit
        u = u_beam + eff.sensor_offset_um
        return u, SimpleNamespace(force1_N=np.array([F1]), force2_N=np.array([F2]), converged=True)


def make_model(backend: str, spec, campaign: Campaign, dx_mm: float = 10.0, nuisance: dict | None = None, mesh=None):
    """A forward model of ``backend`` ("reduced", "1d", "3d").

    The 3D diagnosis model (``nuisance`` None) interpolates over the operator grid: the optimiser
    evaluates it at many factors.  A nuisance model is evaluated at a few states (the model
    covariance at the start and at each fit) and solves them directly."""
    if backend == "reduced":
        return ForwardModel(spec, campaign, dx_mm=dx_mm, nuisance=nuisance)
    if backend in ("1d", "3d"):
        return PipelineForwardModel(
            spec, campaign, thermal=backend, nuisance=nuisance, mesh=mesh, interpolate=nuisance is None
        )
    raise InputError(f"backend {backend!r}; allowed {BACKENDS}")
