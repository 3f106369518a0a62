"""The forward model on the project's own stages: 1D or 3D thermal, then the beam model.

:class:`PipelineForwardModel` has the interface of :class:`gap.forward.ForwardModel` (``predict``,
``thermal``, ``structural``) but runs

- thermal ``"1d"``: :func:`beam.thermal1d.solve` (the reference's 1D model, section 4.3) with the
  thermal effects as its arguments, at the beam layout nodes;
- thermal ``"3d"``: one mesh (:func:`fem3d.mesh.mesh_spec`) for the campaign, per test and
  thermal operator (conductance factor, convection factor) the unit responses of every named
  source (:func:`fem3d.thermal.unit_responses`, h frozen at the operating point), each reduced
  once onto the beam nodes (:class:`reduce.PlaneCuts`, the reduction is linear in the field), so
  a new set of source powers or ambient costs a weighted sum of reduced responses;
- structure: :func:`beam.solve` on those temperatures, with ``preload_error`` as a scaled preload
  and ``contact_stiffness`` as a scaled Hertz constant (compliance eta / f, so Q = f K delta^1.5).
  ``radial_expansion`` has no counterpart in the beam model: its change of the reading is taken
  from the rigid-body double nut (:mod:`gap.double_nut`) on the same temperatures.

The measured friction torque of the campaign replaces the spec's (eq. 3.5), as in the reduced
model.  Slower than the reduced model by two to three orders of magnitude: use it to check a
diagnosis, or for campaigns with few tests and effects.
"""

from __future__ import annotations

import dataclasses
import logging
from collections import OrderedDict
from types import SimpleNamespace

import numpy as np

from .effects import EffectInputs
from .forward import ForwardModel
from .measurements import Campaign, TestPoint

log = logging.getLogger(__name__)

BACKENDS = ("reduced", "1d", "3d")


class PipelineError(RuntimeError):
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
    """

    def __init__(self, spec, campaign: Campaign, thermal: str = "1d", nuisance: dict | None = None,
                 size_mm: float = 14.0, nut_size_mm: float = 6.0, mesh=None, cache_size: int = 64):
        if thermal not in ("1d", "3d"):
            raise ValueError(f"thermal backend {thermal!r}; allowed '1d', '3d'")
        super().__init__(spec, campaign, dx_mm=10.0, nuisance=nuisance, cache_size=cache_size)
        import beam

        self.kind = thermal
        if campaign.friction_rpm is not None:
            from spec.model import FrictionTorqueCurve

            curve = FrictionTorqueCurve(tuple(float(v) for v in campaign.friction_rpm),
                                        tuple(float(v) for v in campaign.friction_torque_Nm))
            self._specs = {k: s.replace(operation=dataclasses.replace(s.operation, friction_torque=curve))
                           for k, s in self._specs.items()}
        self._layouts = {k: beam.layout(s) for k, s in self._specs.items()}
        self._pipe_cache: OrderedDict = OrderedDict()
        self.mesh = None
        if thermal == "3d":
            if any(t.nut_position_mm is not None for t in campaign.tests):
                raise ValueError("3d backend: tests with nut_position_mm need one mesh per position; use '1d'")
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

    # ------------------------------------------------------------------ thermal stage
    def _reduced_responses(self, test_id: str, cond: float, conv: float):
        key = (test_id, round(cond, 12), round(conv, 12))
        hit = self._pipe_cache.get(key)
        if hit is not None:
            self._pipe_cache.move_to_end(key)
            return hit
        from fem3d.problem import problem_from_spec
        from fem3d.thermal import unit_responses

        s = self._specs[test_id]
        prob = dataclasses.replace(problem_from_spec(s, self.mesh), nut_screw_conductance_factor=cond,
                                   convection_factor=conv)
        ur = unit_responses(self.mesh, prob)
        if not ur.converged:
            raise PipelineError(f"3d thermal of test {test_id!r} (conductance x{cond:.3g}, convection x{conv:.3g}) did not converge")
        self.n_solves += 1
        comps = self._cuts.components
        red = {}
        for name, u in ur.responses_K_per_W.items():
            r = self._cuts.reduce(u)
            red[name] = {c: (np.asarray(r.component(c).x_m), np.asarray(r.component(c).T_mean_C)) for c in comps}
        self._pipe_cache[key] = red
        if len(self._pipe_cache) > self._cache_size:
            self._pipe_cache.popitem(last=False)
        return red

    def thermal(self, t: TestPoint, eff: EffectInputs):
        s = self._specs[t.id]
        if self.kind == "1d":
            from beam import thermal1d

            share = s.operation.heat_partition_nut if eff.nut_share is None else eff.nut_share
            r = thermal1d.solve(s, self._layouts[t.id], heat_partition_nut=share,
                                nut_screw_conductance_factor=eff.conductance_factor,
                                convection_factor=eff.convection_factor, table_heat_W=eff.table_heat_W,
                                bearing_heat_W=2.0 * eff.bearing_heat_W, ambient_offset_K=eff.ambient_offset_K)
            self.n_solves += 1
            if not r.converged:
                raise PipelineError(f"1d thermal of test {t.id!r} did not converge ({r.iterations} iterations)")
            return {c: (np.asarray(x), np.asarray(T)) for c, (x, T) in r.fields.items()}
        red = self._reduced_responses(t.id, eff.conductance_factor, eff.convection_factor)
        powers = self.sources_W(t, eff)
        missing = [n for n, P in powers.items() if P != 0.0 and n not in red]
        if missing:
            raise PipelineError(f"3d model of test {t.id!r} has no source {missing}")
        air = t.ambient_C + eff.ambient_offset_K
        out = {}
        for c in self._cuts.components:
            x = next(iter(red.values()))[c][0]
            out[c] = (x, air + sum(P * red[n][c][1] for n, P in powers.items() if n in red))
        return out

    # ------------------------------------------------------------------ structural stage
    def structural(self, t: TestPoint, eff: EffectInputs, profiles, force_N: np.ndarray):
        import beam
        from beam import hertz as bh

        s = self._specs[t.id]
        lay = self._layouts[t.id]
        s_eff = s.replace(loads=dataclasses.replace(s.loads, force_N=tuple(float(f) for f in force_N)),
                          preload=dataclasses.replace(s.preload, force_N=s.preload.force_N * eff.preload_factor))
        contact = bh.ball_contact(s_eff)
        if eff.contact_factor != 1.0:
            f = eff.contact_factor
            contact = dataclasses.replace(contact, screw=dataclasses.replace(contact.screw, eta_per_Pa=contact.screw.eta_per_Pa / f),
                                          nut=dataclasses.replace(contact.nut, eta_per_Pa=contact.nut.eta_per_Pa / f))
        temps = {c: np.interp(x, *profiles[c]) for c, x in lay.nodes_x_m.items() if c in profiles}
        res = beam.solve(s_eff, temps, layout=lay, contact=contact)
        if not res.converged:
            raise PipelineError(f"beam solve of test {t.id!r} failed at {res.failed_step}: {res.message}")
        u = np.asarray(res.displacement_um, dtype=float) + eff.sensor_offset_um
        if eff.radial_factor != 0.0:
            with_r, _ = ForwardModel.structural(self, t, eff, profiles, force_N)
            without, _ = ForwardModel.structural(self, t, dataclasses.replace(eff, radial_factor=0.0), profiles, force_N)
            u = u + (with_r - without)
        F1 = res.preload_N["nut1"]["after"]
        F2 = res.preload_N["nut2"]["after"]
        return u, SimpleNamespace(force1_N=np.array([F1]), force2_N=np.array([F2]), converged=True)


def make_model(backend: str, spec, campaign: Campaign, dx_mm: float = 10.0, nuisance: dict | None = None, mesh=None):
    """A forward model of ``backend`` ("reduced", "1d", "3d")."""
    if backend == "reduced":
        return ForwardModel(spec, campaign, dx_mm=dx_mm, nuisance=nuisance)
    if backend in ("1d", "3d"):
        return PipelineForwardModel(spec, campaign, thermal=backend, nuisance=nuisance, mesh=mesh)
    raise ValueError(f"backend {backend!r}; allowed {BACKENDS}")
