"""Wall time of a few 3D blind-check trials on 1 and 2 workers, and their confusion matrices
(issue 13).

Target: 2 workers at least 1.6x faster than 1 (needs the second core free: the load average is
printed with every figure), the same trials and verdicts.  Each configuration is a fresh
``ballscrew blindtest --backend 3d`` process with its own empty stage cache.  The full blind check
(14 physical cases x 2 per case and 4 null trials, about an hour on one core) is
``ballscrew blindtest --backend 3d --workers N``.

    .venv/bin/python benchmarks/blindtest_workers.py [--workers 1,2] [--cases conductance,preload,...] [--null 0]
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


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--cases", default="conductance,preload,partition,sensor_zero", help="truth cases, one trial each")
    ap.add_argument("--null", type=int, default=0, help="null trials")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]
    walls, outcomes = {}, {}
    with tempfile.TemporaryDirectory(prefix="bench-blind-") as tmp:
        tmp = Path(tmp)
        print(f"load before: {load()}")
        for w in counts:
            env = {**os.environ, "BALLSCREW_CACHE": str(tmp / f"cache-{w}"), "OPENBLAS_NUM_THREADS": "1",
                   "MPLBACKEND": "Agg"}  # fmt: skip
            js = tmp / f"blind-{w}.json"
            cmd = [str(BIN), "blindtest", "--backend", "3d", "--per-case", "1", "--null", str(args.null), "--cases",
                   args.cases, "--seed", str(args.seed), "--json", str(js)]  # fmt: skip
            if w > 1 or len(counts) > 1:
                cmd += ["--workers", str(w)]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, check=True, env=env, cwd=ROOT, capture_output=True, text=True)
            walls[w] = time.perf_counter() - t0
            res = json.loads(js.read_text())
            outcomes[w] = [(t["case"], t["truth"], t["verdict"], tuple(t["best"]), t["right"]) for t in res["trials"]]
            print(f"{len(res['trials'])} trials on {w} worker(s): {walls[w]:6.1f} s   (load {load()})")
            print("\n".join("    " + line for line in proc.stdout.splitlines() if line.strip()))
        if 1 in walls and 2 in walls:
            print(f"speed-up 2 workers / 1: {walls[1] / walls[2]:.2f}x (target >= 1.6)")
        print(f"same trials and verdicts for {counts} workers: {len(set(map(tuple, outcomes.values()))) == 1}")
        print(f"load after: {load()}")


if __name__ == "__main__":
    main()
