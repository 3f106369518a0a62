"""Mesh timings and sizes of the example specs (default and fine), with quality and volume figures.

Run: ``.venv/bin/python benchmarks/mesh.py [--fine SIZE NUT_SIZE]``.  Prints one row per mesh:
nodes, tets, seconds, worst and 1st-percentile tet quality (6 sqrt(2) V / l_rms^3, 1 for the
regular tet) and the largest relative part-volume error against the CAD.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cad  # noqa: E402
from ballscrew import spec  # noqa: E402
from fem3d.mesh import mesh_spec  # noqa: E402


def quality(m) -> np.ndarray:
    p = m.points_m[m.tets]
    i, j = np.array([0, 0, 0, 1, 1, 2]), np.array([1, 2, 3, 2, 3, 3])
    l_rms = np.sqrt((np.linalg.norm(p[:, i] - p[:, j], axis=2) ** 2).mean(axis=1))
    return 6.0 * np.sqrt(2.0) * m.tet_volumes_m3() / l_rms**3


def row(s, size, nut_size):
    t0 = time.perf_counter()
    m = mesh_spec(s, size_mm=size, nut_size_mm=nut_size)
    dt = time.perf_counter() - t0
    q = quality(m)
    vc = cad.part_volumes_mm3(cad.build_assembly(s))
    vm = np.bincount(m.tet_part, weights=m.tet_volumes_m3()) * 1e9
    err = {p: vm[k] / vc[p] - 1 for k, p in enumerate(m.part_names)}
    worst = max(err, key=lambda p: abs(err[p]))
    print(
        f"{s.name:<16}{size:>6.2f}{nut_size:>6.2f}{m.n_nodes:>10d}{m.n_tets:>10d}{dt:>8.2f}"
        f"{q.min():>8.3f}{np.percentile(q, 1):>8.3f}   {worst} {err[worst]:+.2e}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fine", nargs=2, type=float, default=(3.6, 1.4), metavar=("SIZE", "NUT_SIZE"))
    args = ap.parse_args(argv)
    print(
        f"{'spec':<16}{'size':>6}{'nut':>6}{'nodes':>10}{'tets':>10}{'s':>8}{'q_min':>8}{'q_1%':>8}   "
        "worst volume error"
    )
    for f in sorted((ROOT / "examples").glob("*.toml")):
        s = spec.load(f)
        row(s, s.mesh.size_mm, s.mesh.nut_size_mm)
    s = spec.load(ROOT / "examples" / "reference_bench.toml")
    row(s, *args.fine)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
