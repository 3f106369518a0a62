"""End-to-end time of `ballscrew run` on the reference bench: cold (no cache) and warm (cached).

Target (issue 6): cold run at the default mesh within 60 s on a 2-core machine; a warm rerun at
least 5x faster.  Prints the seconds per stage.

    .venv/bin/python benchmarks/pipeline.py [SPEC]
"""

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ballscrew.pipeline.run import run  # noqa: E402


def main(spec_path=ROOT / "examples" / "reference_bench.toml"):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = []
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            res = run(spec_path, tmp / "out", cache_dir=tmp / "cache", render=True)
            wall = time.perf_counter() - t0
            rows.append((label, wall, res.timings_s, res.cache_hits))
        stages = sorted({k for _, _, t, _ in rows for k in t})
        print(f"spec: {spec_path}")
        print(f"mesh: {res.mesh.n_nodes} nodes, {res.mesh.n_tets} tetrahedra")
        print(f"{'run':<6}{'wall_s':>9}" + "".join(f"{s:>10}" for s in stages))
        for label, wall, t, _ in rows:
            print(f"{label:<6}{wall:>9.2f}" + "".join(f"{t.get(s, 0.0):>10.2f}" for s in stages))
        print(f"warm / cold speed-up: {rows[0][1] / rows[1][1]:.1f}x  (cache hits warm: {rows[1][3]})")
        print(f"cold within 60 s: {rows[0][1] <= 60.0}")


if __name__ == "__main__":
    main(*sys.argv[1:])
