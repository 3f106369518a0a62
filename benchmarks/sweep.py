"""Wall time of a 20-point preload x speed sweep of the reference example on 1 and 2 workers,
against a cold ``ballscrew run`` (issue 13).

Targets: the sweep on 2 workers at least 1.6x faster than on 1 (needs the second core free: the
load average is printed with every figure); the per-point cost with a shared mesh (the sweep's
wall time on one worker over its 20 points, its one meshing and the cluster start included) at
most a quarter of a cold ``ballscrew run`` (a fresh process, an empty cache, every output).
Every run is a fresh ``ballscrew`` process with its own empty stage cache; the sweeps'
sweep.csv must be identical.  The machine's speed drifts by 10-20 % over minutes (another
tenant of the host: the same 1-worker sweep took 47.7 s and 58.6 s a few minutes apart), so the
cold run and each sweep run ``--repeat`` times, interleaved (cold, 1 worker, 2 workers, cold,
...); every run is printed, and the figures use each one's fastest run (as ``timeit`` does).

    .venv/bin/python benchmarks/sweep.py [--workers 1,2] [--repeat 3] [--spec SPEC]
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
    ap.add_argument("--repeat", type=int, default=3, help="runs of each configuration; the fastest counts")
    ap.add_argument("--spec", default=str(ROOT / "examples" / "reference_bench.toml"))
    args = ap.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]
    colds, walls, csvs = [], {w: [] for w in counts}, set()
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        print(f"load before: {load()}")
        for rep in range(args.repeat):
            run = [str(BIN), "run", args.spec, "--out", str(tmp / f"run-{rep}")]
            colds.append(timed(run, tmp / f"cache-run-{rep}"))
            print(f"cold ballscrew run: {colds[-1]:6.1f} s   (load {load()})")
            for w in counts:
                out = tmp / f"sweep-{w}-{rep}"
                walls[w].append(timed([str(BIN), "sweep", args.spec, *VARY, "--workers", str(w), "--out", str(out)],
                                      tmp / f"cache-{w}-{rep}"))  # fmt: skip
                meta = json.loads((out / "sweep.json").read_text())
                csvs.add((out / "sweep.csv").read_bytes())
                print(f"sweep of {meta['points']} points on {w} worker(s): {walls[w][-1]:6.1f} s wall "
                      f"({meta['wall_s']:.1f} s in the engine), {walls[w][-1] / meta['points']:.2f} s per point, "
                      f"{meta['failed']} failed   (load {load()})")  # fmt: skip
        cold = min(colds)
        print(f"fastest of {args.repeat}: cold run {cold:.1f} s; "
              + "; ".join(f"{w} worker(s) {min(walls[w]):.1f} s" for w in counts))  # fmt: skip
        if 1 in walls:
            print(f"per-point cost on 1 worker / cold run: {min(walls[1]) / 20 / cold:.3f} (target <= 0.25)")
        if 1 in walls and 2 in walls:
            print(f"speed-up 2 workers / 1: {min(walls[1]) / min(walls[2]):.2f}x (target >= 1.6)")
        print(f"sweep.csv identical over every sweep run: {len(csvs) == 1}")
        print(f"load after: {load()}")


if __name__ == "__main__":
    main()
