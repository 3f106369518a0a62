"""Synthetic measurement campaigns from the forward model with hidden effects (the blind check).

The campaign of the issue: a static test at ambient from 0 to -3 kN in 0.5 kN steps, thermal tests
at two speeds, a heat-pad test; temperature sensors on the screw (three or more positions), on both
nuts and on the table; noise 0.05 K and 0.02 um by default.  The truth runs on a finer
discretisation than the diagnosis, with the nuisance parameters jittered within their tolerances;
the folder carries no trace of the effect (the truth goes to a separate file).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ballscrew import jsonio
from ballscrew.errors import SolveError

from .effects import effect_inputs
from .forward import ForwardModel
from .measurements import Campaign, DisplacementTable, TemperatureTable, TestPoint, write_campaign
from .nuisance import NUISANCE

SYNTH_DX_MM = 2.0  # the truth's cell size; the diagnosis runs at 10 mm
LOAD_STEPS_N = tuple(-500.0 * i for i in range(7))  # 0 to -3 kN in 0.5 kN steps (reference sec. 6.1)
TORQUE_RPM = (0.0, 50.0, 150.0, 300.0, 450.0, 600.0, 1000.0)


@dataclass(frozen=True)
class SynthResult:
    campaign: Campaign
    truth: dict


def default_sensors(spec) -> list[tuple[str, str, float]]:
    """(sensor, component, x_mm): the spec's sensors, completed to the issue's minimum set."""
    out = [(t.name, t.component, t.x_mm) for t in spec.sensors.temperature]
    comps = [c for _, c, _ in out]
    L = spec.screw.length_mm
    if comps.count("screw") < 3:
        lo, hi = spec.working_band_mm
        cand = [0.2 * L, 0.5 * (spec.seat_fixed_end_mm + lo), 0.5 * (hi + spec.seat_floating_start_mm), 0.9 * L]
        covered = [spec.part_range_mm(p) for p in ("nut1", "nut2", "spacer") if p in spec.parts]
        for x in cand:
            if comps.count("screw") >= 3:
                break
            if any(a <= x <= b for a, b in covered) or any(abs(x - xx) < 20 for _, c, xx in out if c == "screw"):
                continue
            out.append((f"screw_{x:.0f}", "screw", round(x, 1)))
            comps.append("screw")
    for nut in ("nut1", "nut2"):
        if nut not in comps:
            a, b = getattr(spec, nut).body_range_mm
            out.append((nut, nut, 0.5 * (a + b)))
    if spec.table is not None and "table" not in comps:
        out.append(("table", "table", spec.table.x_start_mm + 0.5 * spec.table.length_mm))
    return out


def default_tests(spec, heat_pad_W: float = 20.0) -> tuple[TestPoint, ...]:
    amb = spec.operation.ambient_C
    n1 = spec.operation.rpm if spec.operation.rpm > 0 else 150.0
    tests = [
        TestPoint("static", "static", amb, 0.0, note="static stiffness at ambient"),
        TestPoint(f"run_{n1:.0f}rpm", "thermal", amb, n1),
        TestPoint(f"run_{3 * n1:.0f}rpm", "thermal", amb, 3.0 * n1),
    ]
    if spec.table is not None:
        tests.append(TestPoint("heat_pad", "thermal", amb, 0.0, heat_pad_W=heat_pad_W, note="heating mat on the table"))
    return tuple(tests)


def design_campaign(spec, tests=None, sensors=None, noise_K: float = 0.05, noise_um: float = 0.02) -> Campaign:
    """The observation layout (values NaN) of a campaign on ``spec``."""
    tests = default_tests(spec) if tests is None else tuple(tests)
    sensors = default_sensors(spec) if sensors is None else sensors
    dt, df = [], []
    for t in tests:
        dt += [t.id] * len(LOAD_STEPS_N)
        df += list(LOAD_STEPS_N)
    nd = len(dt)
    tt, ts, tc, tx = [], [], [], []
    for t in tests:
        for name, comp, x in sensors:
            tt.append(t.id)
            ts.append(name)
            tc.append(comp)
            tx.append(float(x))
    nt = len(tt)
    return Campaign(
        tests=tests,
        displacement=DisplacementTable(
            np.array(dt, dtype=object), np.array(df), np.full(nd, np.nan), np.full(nd, noise_um)
        ),
        temperatures=TemperatureTable(
            np.array(tt, dtype=object),
            np.array(ts, dtype=object),
            np.array(tc, dtype=object),
            np.array(tx),
            np.full(nt, np.nan),
            np.full(nt, noise_K),
        ),
    )


def friction_curve(spec, preload_factor: float = 1.0):
    """Friction torque M = F_n mu r_c (eq. 3.6) at TORQUE_RPM, as a bench would log it."""
    rpm = np.array(TORQUE_RPM)
    if spec.operation.friction_torque is not None:
        ft = spec.operation.friction_torque
        return rpm, np.interp(rpm, ft.rpm, ft.torque_Nm)
    mu = spec.operation.friction_coefficient or 0.004
    sa = math.sin(math.radians(spec.contact.contact_angle_deg)) * math.cos(spec.lead_angle_rad)
    Fn = 2.0 * spec.preload.force_N * preload_factor / sa
    rc = (spec.operation.action_radius_mm or spec.screw.pitch_diameter_mm / 2.0) * 1e-3
    return rpm, np.where(rpm > 0, Fn * mu * rc, 0.0)


def synthesize(
    spec,
    effects: dict | None = None,
    seed: int = 0,
    perturb: dict | None = None,
    noise_K: float = 0.05,
    noise_um: float = 0.02,
    dx_mm: float = SYNTH_DX_MM,
    jitter: bool = True,
    backend: str = "reduced",
    tests=None,
) -> SynthResult:
    """A noisy campaign from the model with ``effects`` on (``{id: {param: value}}``).

    Parameters
    ----------
    perturb : dict, optional
        spec field -> value (``{"nut2.length_mm": 78.0}``), for data the catalogue cannot explain.
    jitter : bool
        draw the nuisance parameters uniformly within their tolerances.
    backend : str
        truth model: "reduced" (cells of ``dx_mm``), "1d" (beam.thermal1d + beam.solve with half
        the spec's beam element size) or "3d" (fem3d with half the spec's mesh sizes + beam).
    tests : sequence of TestPoint, optional
        the tests (default: :func:`default_tests`).
    """
    rng = np.random.default_rng(seed)
    design = design_campaign(spec, tests=tests, noise_K=noise_K, noise_um=noise_um)
    true_spec = spec
    for path, value in (perturb or {}).items():
        true_spec = true_spec.with_value(path, value)
    nuis = {k: float(rng.uniform(-tol, tol)) for k, (_, tol) in NUISANCE.items()} if jitter else {}
    eff = effect_inputs(effects)
    rpm, torque = friction_curve(true_spec, eff.preload_factor)
    design = Campaign(design.tests, design.displacement, design.temperatures, rpm, torque)
    if backend == "reduced":
        truth_model = ForwardModel(true_spec, design, dx_mm=dx_mm, nuisance=nuis)
    else:
        from .pipeline_backend import PipelineForwardModel

        fine = true_spec.with_value("beam.element_size_mm", 0.5 * true_spec.beam.element_size_mm)
        truth_model = PipelineForwardModel(
            fine, design, thermal=backend, nuisance=nuis, size_mm=0.5 * 14.0, nut_size_mm=0.5 * 6.0
        )
    pred = truth_model.predict(eff)
    if not pred.converged:
        raise SolveError("synthetic truth: structural solve did not converge")
    d, t = design.displacement, design.temperatures
    u = pred.displacement_um + rng.normal(0.0, noise_um, len(d))
    T = pred.T_C + rng.normal(0.0, noise_K, len(t))
    camp = Campaign(
        design.tests,
        DisplacementTable(d.test_id, d.force_N, u, d.std_um),
        TemperatureTable(t.test_id, t.sensor, t.component, t.x_mm, T, t.std_C),
        rpm,
        torque,
    )
    truth = {
        "effects": effects or {},
        "seed": seed,
        "perturb": perturb or {},
        "nuisance": nuis,
        "dx_mm": dx_mm,
        "backend": backend,
        "noise_K": noise_K,
        "noise_um": noise_um,
    }
    return SynthResult(camp, truth)


def write_synth(out: str | Path, result: SynthResult, truth_file: str | Path | None = None) -> None:
    """Write the campaign folder and, separately, the truth."""
    write_campaign(out, result.campaign)
    if truth_file is not None:
        jsonio.write(truth_file, result.truth)
