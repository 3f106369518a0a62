"""Wall time of a 20-point preload x speed sweep of the reference example on 1 and 2 workers,
against a cold ``ballscrew run`` (issue 13).

Targets: the sweep on 2 workers at least 1.6x faster than on 1 (needs the second core free: the
load average is printed with every figure); the per-point cost with a shared mesh (the sweep's
wall time on one worker over its 20 points, its one meshing and the cluster start included) at
most a quarter of a cold ``ballscrew run`` (a fresh process, an empty cache, every output).
Every run is a fresh ``ballscrew`` process with its own empty stage cache; the two sweeps'
sweep.csv must be identical.

    .venv/bin/python benchmarks/sweep.py [--workers 1,2] [--spec SPEC]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent / "ballscrew"
VARY = ["--vary", "preload.force_N=2000:6000:5", "--vary", "operation.rpm=50,150,300,450"]


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def timed(cmd, cache: Path) -> float:
    env = {**os.environ, "BALLSCREW_CACHE": str(cache), "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--spec", default=str(ROOT / "examples" / "reference_bench.toml"))
    args = ap.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        print(f"load before: {load()}")
        cold = timed([str(BIN), "run", args.spec, "--out", str(tmp / "run")], tmp / "cache-run")
        print(f"cold ballscrew run: {cold:6.1f} s   (load {load()})")
        walls, csvs = {}, {}
        for w in counts:
            out = tmp / f"sweep-{w}"
            walls[w] = timed([str(BIN), "sweep", args.spec, *VARY, "--workers", str(w), "--out", str(out)],
                             tmp / f"cache-{w}")  # fmt: skip
            meta = json.loads((out / "sweep.json").read_text())
            csvs[w] = (out / "sweep.csv").read_bytes()
            print(f"sweep of {meta['points']} points on {w} worker(s): {walls[w]:6.1f} s wall "
                  f"({meta['wall_s']:.1f} s in the engine), {walls[w] / meta['points']:.2f} s per point, "
                  f"{meta['failed']} failed   (load {load()})")  # fmt: skip
        if 1 in walls:
            per_point = walls[1] / 20
            print(f"per-point cost on 1 worker / cold run: {per_point / cold:.3f} (target <= 0.25)")
        if 1 in walls and 2 in walls:
            print(f"speed-up 2 workers / 1: {walls[1] / walls[2]:.2f}x (target >= 1.6)")
        print(f"sweep.csv identical for {counts} workers: {len(set(csvs.values())) == 1}")
        print(f"load after: {load()}")


if __name__ == "__main__":
    main()
