"""Beam model benchmark: the reference bench's full curve, thermal load first.

Runs the 1D thermal fast path (friction heat at the spec's rpm plus a 20 W heat pad, the
reference's section 6.2 set-up), then the beam model from the preload reference state through
the thermal load (continuation) and the load steps 0 to -3 kN in 0.5 kN steps.  Prints ball count,
Newton iterations, wall times and the stiffness table (reference Table 2 layout).

    .venv/bin/python benchmarks/beam.py [spec.toml]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# this script is named beam.py: keep its own folder off the path so that `import beam` is the package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(ROOT))

import beam  # noqa: E402
from ballscrew import spec  # noqa: E402


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0]) if argv else ROOT / "examples" / "reference_bench.toml"
    s = spec.load(path)
    s = s.with_value("loads.force_N", [-500.0 * i for i in range(7)])
    s_pad = s.with_value("operation.heat_pad_W", 20.0)

    t0 = time.perf_counter()
    lay = beam.layout(s)
    t_layout = time.perf_counter() - t0

    t0 = time.perf_counter()
    th = beam.thermal1d.solve(s_pad, lay)
    t_thermal = time.perf_counter() - t0

    runs = {}
    for case, temps in (("isothermal", None), ("thermal", th.temperatures)):
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            r = beam.solve(s_pad, temps, lay)
            times.append(time.perf_counter() - t0)
        runs[case] = (r, min(times))

    print(f"spec: {path.name}")
    print(f"balls: nut1 {r.n_balls['nut1']}, nut2 {r.n_balls['nut2']}; beam nodes {lay.n_nodes()}")
    print(
        f"layout {t_layout * 1e3:.1f} ms; 1D thermal {t_thermal * 1e3:.1f} ms "
        f"({th.iterations} h iterations, heat-balance mismatch {th.heat_balance['relative_mismatch']:.1e})"
    )
    for part, (_x, T) in th.fields.items():
        print(f"  T {part:16s} mean {T.mean():7.3f} C  min {T.min():7.3f}  max {T.max():7.3f}")
    for case, (r, t) in runs.items():
        if not r.converged:
            print(f"{case}: NOT CONVERGED at {r.failed_step}: {r.message} (residual {r.residual_N:.3g} N)")
            return 1
        print(
            f"{case}: {t * 1e3:.1f} ms (best of 5); Newton iterations: reference {r.reference_iterations}, "
            f"thermal {sum(r.thermal_iterations)} in {len(r.thermal_iterations)} increments, "
            f"load steps {list(r.iterations)}, total {r.total_iterations}"
        )
        print(
            f"  preload nut1 {r.preload_N['nut1']['before']:.1f} -> {r.preload_N['nut1']['after']:.1f} N, "
            f"nut2 {r.preload_N['nut2']['before']:.1f} -> {r.preload_N['nut2']['after']:.1f} N; "
            f"misfit {r.misfit_um:.3f} um"
        )
        print("  force_N  displacement_um  secant_N_per_um  tangent_N_per_um  Q_nut1 min..max N  Q_nut2 min..max N")
        for k, row in enumerate(r.stiffness_rows()):
            q1, q2 = r.ball_normal_load_N["nut1"][k], r.ball_normal_load_N["nut2"][k]
            print(
                f"  {row['force_N']:7.0f}  {row['displacement_um']:15.4f}  {row['secant_N_per_um']:15.1f}  "
                f"{row['tangent_N_per_um']:16.1f}  {q1.min():7.2f}..{q1.max():7.2f}  {q2.min():7.2f}..{q2.max():7.2f}"
            )
    t_total = t_thermal + runs["thermal"][1]
    print(
        f"full thermal curve (1D thermal + beam): {t_total * 1e3:.1f} ms  "
        f"[{'OK' if t_total < 1.0 else 'SLOW'}: target < 1 s]"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
