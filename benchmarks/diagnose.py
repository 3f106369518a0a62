"""Benchmark: one `diagnose` of a four-test campaign with all ten effects (target: under 5 min).

Synthesises the issue's campaign on the reference bench (static, two speeds, heat pad; noise
0.05 K / 0.02 um; nuisances jittered; fine truth model) with one hidden effect, then diagnoses it
with every catalogued effect, the forward selection and the leave-one-test-out check, and prints
the wall time per phase, the thermal solves and the verdict.

Run: .venv/bin/python benchmarks/diagnose.py [EFFECT=VALUE] [--backend reduced|1d|3d] [--no-heldout]
(the 5-minute target holds for the reduced and the 3d backend; 3d: the coarse mesh, the operator
grid of contact_conductance and convection solved once, :mod:`gap.pipeline_backend`)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ballscrew import spec as spec_mod  # noqa: E402
from ballscrew.gap.diagnose import diagnose  # noqa: E402
from ballscrew.gap.effects import EFFECT_IDS, parse_assignment  # noqa: E402
from ballscrew.gap.synth import synthesize  # noqa: E402


def main(argv):
    backend = "reduced"
    if "--backend" in argv:
        backend = argv[argv.index("--backend") + 1]
        argv = [a for a in argv if a not in ("--backend", backend)]
    heldout = "--no-heldout" not in argv
    argv = [a for a in argv if a != "--no-heldout"]
    s = spec_mod.load(ROOT / "examples" / "reference_bench.toml")
    eid, params = parse_assignment(argv[0] if argv else "contact_conductance=0.5")
    t0 = time.perf_counter()
    # the truth runs on the same kind of model as the diagnosis, on a finer discretisation
    camp = synthesize(s, {eid: params}, seed=42, backend=backend).campaign
    t_synth = time.perf_counter() - t0
    t0 = time.perf_counter()
    d = diagnose(s, camp, effect_ids=EFFECT_IDS, heldout=heldout, backend=backend)
    wall = time.perf_counter() - t0
    print(
        f"campaign: {len(camp.tests)} tests, {len(camp.temperatures)} temperatures, {len(camp.displacement)} load steps"
    )
    print(f"hidden effect: {eid} {params}")
    print(f"synth: {t_synth:.2f} s")
    print(
        f"diagnose, {backend} backend (10 effects, selection{', leave-one-test-out' if heldout else ''}): "
        f"{wall:.1f} s wall (target < 300 s)"
    )
    for k, v in d.timings_s.items():
        print(f"  {k:<16} {v:.2f}" if isinstance(v, float) else f"  {k:<16} {v}")
    print(f"verdict: {d.verdict} {d.best}")
    print(f"{'effect':<20}{'delta_BIC':>12}{'rms':>14}{'held-out rms':>16}")
    for r in d.ranking:
        print(
            f"{r.effect:<20}{r.delta_bic:12.1f}{r.rms_before:7.2f}->{r.rms_after:5.2f}"
            f"{r.heldout_rms_before:9.2f}->{r.heldout_rms_after:5.2f}"
        )
    if backend == "3d" and d.best_fit:
        # the operator grid's interpolation against a direct 3D solve at the fitted state
        import numpy as np

        from ballscrew.gap.pipeline_backend import PipelineForwardModel

        interp = PipelineForwardModel(s, camp, thermal="3d", interpolate=True)
        direct = PipelineForwardModel(s, camp, thermal="3d", mesh=interp.mesh, interpolate=False)
        pi, pd = interp.predict(d.best_fit), direct.predict(d.best_fit)
        print(
            f"interpolated vs direct at {d.best_fit}: max |dT| {np.max(np.abs(pi.T_C - pd.T_C)):.2e} K, "
            f"max |du| {np.max(np.abs(pi.displacement_um - pd.displacement_um)):.2e} um"
        )
    return 0 if wall < 300 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
