"""Benchmark of the reduction: 500 planes over a gmsh tetra mesh of about 1.5 million tetrahedra.

Mesh: a solid cylinder R = 20 mm, L = 1 m along x (the reference screw's size), meshed by gmsh with
a uniform size.  Planes: 498 uniform random positions plus both end faces.  Prints the time of the
vectorised reduction (geometry of the cuts, then the field statistics) and of a plain loop over
planes (the same function called with one plane at a time, so that every call scans all
tetrahedra), measured on a subset of planes and scaled to 500, and the speed-up; also a leaner loop
that precomputes the tetrahedra's x-extents and masks all of them per plane.

Usage: ``python benchmarks/reduce.py [--h-mm 1.55] [--planes 500] [--loop-planes 50] [--cache mesh.npz]``
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

# run as a script, this file's folder comes first on sys.path and its name would hide the package
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import gmsh  # noqa: E402
import numpy as np  # noqa: E402

from reduce import cut_planes, reduce_field  # noqa: E402

R_M, L_M = 0.02, 1.0


def mesh_cylinder(h_m: float):
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)  # reproducible mesh
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.add("bench")
        gmsh.model.occ.addCylinder(0, 0, 0, L_M, 0, 0, R_M)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", h_m)
        gmsh.option.setNumber("Mesh.MeshSizeMin", h_m)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.mesh.generate(3)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        index = np.full(int(tags.max()) + 1, -1)
        index[tags.astype(np.int64)] = np.arange(tags.size)
        _, _, nodes = gmsh.model.mesh.getElements(3, -1)
        return xyz.reshape(-1, 3), index[np.asarray(nodes[0], dtype=np.int64)].reshape(-1, 4)
    finally:
        gmsh.finalize()


def best_of(n, fn):
    """Best wall time and best CPU time of this process over n calls, and the last result.

    The machine is shared: CPU time shows the cost when other jobs compete for the two cores."""
    wall, cpu, out = [], [], None
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu), out


def _mesh(h_mm: float, cache):
    """The cylinder's points [m] and tetrahedra, from ``cache`` if it exists; and the time to get them."""
    t0 = time.perf_counter()
    if cache and Path(cache).exists():
        with np.load(cache) as f:
            points, tets = f["points_m"], f["tets"]
    else:
        points, tets = mesh_cylinder(h_mm * 1e-3)
        if cache:
            np.savez(cache, points_m=points, tets=tets)
    return points, tets, time.perf_counter() - t0


def _loops(points, tets, T, part, xs, sub, res):
    """Wall and CPU time of the plain loop over planes (and its largest difference from the
    vectorised means), and of the loop with the tetrahedra's extents precomputed, each measured on
    the planes ``sub`` and scaled to all of ``xs``."""
    scale = xs.size / sub.size
    t0, c0 = time.perf_counter(), time.process_time()
    loop = [reduce_field(points, tets, T, part, ("screw",), {"screw": xs[[i]]}) for i in sub]
    plain = ((time.perf_counter() - t0) * scale, (time.process_time() - c0) * scale)
    diff = max(abs(r.T_mean_C[0] - res.T_mean_C[i]) for r, i in zip(loop, sub))
    # a leaner loop: the tetrahedra's x-extents computed once, then per plane a mask over all of
    # them and the same cut on the hits
    t0, c0 = time.perf_counter(), time.process_time()
    tx = points[tets, 0]
    xmin, xmax = tx.min(axis=1), tx.max(axis=1)
    for i in sub:
        hit = np.flatnonzero((xmin <= xs[i]) & (xmax >= xs[i]))
        reduce_field(points, tets[hit], T, part[hit], ("screw",), {"screw": xs[[i]]})
    masked = ((time.perf_counter() - t0) * scale, (time.process_time() - c0) * scale)
    return (*plain, diff), masked


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h-mm", type=float, default=1.55, help="gmsh element size [mm]")
    ap.add_argument("--planes", type=int, default=500)
    ap.add_argument("--loop-planes", type=int, default=50, help="planes timed in the plain loop (scaled)")
    ap.add_argument("--cache", help="an .npz file to keep the mesh in between runs (read if it exists)")
    args = ap.parse_args(argv)

    points, tets, t_mesh = _mesh(args.h_mm, args.cache)
    part = np.zeros(len(tets), dtype=np.int64)
    rng = np.random.default_rng(0)
    xs = np.unique(np.concatenate([[0.0, L_M], rng.uniform(0, L_M, args.planes - 2)]))
    T = 20.0 + 15.0 * np.exp(-(((points[:, 0] - 0.5) / 0.1) ** 2)) * (1 + 2 * points[:, 1] / R_M)
    nodes = {"screw": xs}
    print(f"mesh: {len(points):,} nodes, {len(tets):,} tetrahedra ({t_mesh:.1f} s to mesh or load); {xs.size} planes")

    t_first, c_first, _ = best_of(1, lambda: reduce_field(points, tets, T, part, ("screw",), nodes))
    t_cut, c_cut, cuts = best_of(3, lambda: cut_planes(points, tets, part, ("screw",), nodes))
    t_field, c_field, res = best_of(3, lambda: cuts.reduce(T))
    t_total, c_total, _ = best_of(3, lambda: reduce_field(points, tets, T, part, ("screw",), nodes))
    print(f"cut polygons: {cuts.n_cuts:,} ({cuts.n_cuts / xs.size:.0f} per plane)")
    print(
        f"vectorised  reduce_field: {t_total:.3f} s wall, {c_total:.3f} s CPU (best of 3; first call "
        f"{t_first:.3f} s wall)"
    )
    print(
        f"  cut geometry {t_cut:.3f} s wall / {c_cut:.3f} s CPU, field statistics {t_field:.3f} s "
        f"wall / {c_field:.3f} s CPU"
    )

    sub = np.sort(rng.choice(xs.size, min(args.loop_planes, xs.size), replace=False))
    (t_loop, c_loop, diff), (t_mask, c_mask) = _loops(points, tets, T, part, xs, sub, res)
    print(
        f"plain loop over planes:   {t_loop:.1f} s wall, {c_loop:.1f} s CPU (measured on {sub.size} "
        f"planes, scaled to {xs.size})"
    )
    print(
        f"speed-up: {t_loop / t_total:.0f}x wall, {c_loop / c_total:.0f}x CPU   (max |mean "
        f"difference| on the common planes {diff:.1e} K)"
    )
    print(
        f"loop over planes, extents precomputed, mask per plane: {t_mask:.1f} s wall, {c_mask:.1f} s CPU -> "
        f"speed-up {t_mask / t_total:.1f}x wall, {c_mask / c_total:.1f}x CPU"
    )
    area_err = np.abs(res.area_m2 / (np.pi * R_M**2) - 1).max()
    print(
        f"section area vs pi R^2: max relative deviation {area_err:.1e}; T_mean "
        f"{res.T_mean_C.min():.3f}..{res.T_mean_C.max():.3f} C"
    )
    print(f"peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
