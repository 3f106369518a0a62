"""Benchmark: the cost of a measurement folder at the row limit (2000 data rows per CSV file).

Synthesizes the reference bench's four-test campaign on the 1D backend, then writes it again with
1999 load steps (the measured curve of each test resampled at evenly spaced forces, its own noise
kept) and 1999 temperature readings (each Pt100 repeated as further sensors at the same point,
fresh noise), and runs ``ballscrew diagnose --backend 1d --no-heldout`` on it in a fresh
process: prints the wall time and the process's peak memory (ru_maxrss).  A folder one row over
the limit is refused (exit 2), timed too.

Run: .venv/bin/python benchmarks/rowlimit.py [--rows 1999] [--seed 1]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "reference_bench.toml"
BIN = Path(sys.executable).parent / "ballscrew"


def _grow(folder: Path, rows: int, rng) -> None:
    """Rewrite the campaign's two CSV files with ``rows`` data rows each."""
    d = pd.read_csv(folder / "load_displacement.csv")
    tests = list(dict.fromkeys(d.test_id))
    per = [rows // len(tests) + (k < rows % len(tests)) for k in range(len(tests))]
    parts = []
    for t, n in zip(tests, per):
        g = d[d.test_id == t].sort_values("force_N")
        F = np.linspace(g.force_N.min(), g.force_N.max(), n)
        u = np.interp(F, g.force_N, g.displacement_um) + rng.normal(0.0, g.std_um.iloc[0], n)
        parts.append(pd.DataFrame({"test_id": t, "force_N": F, "displacement_um": u, "std_um": g.std_um.iloc[0]}))
    pd.concat(parts).to_csv(folder / "load_displacement.csv", index=False, float_format="%.6f")
    T = pd.read_csv(folder / "temperatures.csv")
    reps = -(-rows // len(T))
    out = []
    for k in range(reps):
        c = T.copy()
        c["sensor"] = c.sensor + f"_r{k}"
        c["T_C"] = c.T_C + rng.normal(0.0, 1.0, len(c)) * c.std_C
        out.append(c)
    pd.concat(out).iloc[:rows].to_csv(folder / "temperatures.csv", index=False, float_format="%.5f")


def _diagnose(folder: Path, out: Path) -> tuple[int, float, float]:
    """Exit code, wall time [s] and peak memory [GB] of one diagnose process."""
    cmd = [str(BIN), "diagnose", str(SPEC), "--measured", str(folder), "--out", str(out), "--backend", "1d",
           "--no-heldout", "--no-plots"]  # fmt: skip
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    rc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if rc.returncode not in (0, 2):
        print(rc.stderr[-2000:])
    return rc.returncode, wall, max(peak, before) / 1024**2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1999, help="data rows per CSV file")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory(prefix="bench-rows-") as tmp:
        m = Path(tmp) / "m"
        subprocess.run([str(BIN), "synth", str(SPEC), "--backend", "1d", "--seed", str(args.seed), "--out", str(m)],
                       check=True, capture_output=True)  # fmt: skip
        over = Path(tmp) / "over"
        shutil.copytree(m, over)
        _grow(m, args.rows, rng)
        _grow(over, 2001, rng)
        rc, wall, gb = _diagnose(over, Path(tmp) / "r_over")
        print(f"2001 rows per file: exit {rc} in {wall:.1f} s")
        rc, wall, gb = _diagnose(m, Path(tmp) / "r")
        print(f"{args.rows} load steps and {args.rows} temperatures, 4 tests, diagnose --backend 1d --no-heldout: "
              f"exit {rc}, {wall:.1f} s, peak memory {gb:.2f} GB (load average {os.getloadavg()[0]:.2f})")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
