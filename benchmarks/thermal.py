"""Benchmark of the 3D thermal solve on examples/reference_bench.toml.

Prints, for the default mesh and a fine mesh (about 300k nodes): nodes, tetrahedra, seconds of
meshing, assembly and solve (the full problem with the h(T) fixed point, and one linear solve with
h frozen), the fixed-point and CG iterations, the heat-balance mismatch and the peak memory.  When
NGSolve is installed (benchmark-only extra ``bench``), the same linear problem is assembled and
solved in NGSolve on the same mesh and the time ratio is printed.

Run: ``.venv/bin/python benchmarks/thermal.py [--fine-size-mm 3.5 --fine-nut-size-mm 1.4]``
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ballscrew import spec as specmod  # noqa: E402
from fem3d.linsolve import AMGCG  # noqa: E402
from fem3d.mesh import mesh_spec  # noqa: E402
from fem3d.problem import problem_from_spec  # noqa: E402
from fem3d.thermal import _Operator, solve  # noqa: E402


def peak_rss_GB() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


def linear_solve(mesh, prob, facet_h):
    """Assemble K + C + H with h frozen at ``facet_h`` and solve once; (assembly s, solve s, CG its)."""
    t0 = time.perf_counter()
    op = _Operator(mesh, prob)
    A = (op.K + op.robin([facet_h[f.role] for f in prob.faces])).tocsr()
    b = op.load({s.name: s.power_W for s in op.sources if op.unit_loads[s.name] is not None})
    t1 = time.perf_counter()
    x, stats = AMGCG(A).solve(A, b, rtol=prob.linear_rtol)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, stats, x


def ngsolve_solve(mesh, prob, facet_h, rtol):
    """The same frozen-h problem in NGSolve (P1, h1amg-preconditioned CG): (assembly s, solve s)."""
    import ngsolve as ngs
    from netgen.meshing import FaceDescriptor
    from netgen.meshing import Mesh as NGMesh

    # vectorised netgen mesh construction (AddPoints / AddElements, 0-based node indices)
    ngm = NGMesh(dim=3)
    ngm.AddPoints(np.ascontiguousarray(mesh.points_m))
    for i, name in enumerate(mesh.part_names):
        ngm.SetMaterial(i + 1, name)
        ngm.AddElements(
            dim=3, index=i + 1, data=np.ascontiguousarray(mesh.tets[mesh.tet_part == i], dtype=np.int32), base=0
        )
    for k, face in enumerate(prob.faces):
        ngm.Add(FaceDescriptor(bc=k + 1, surfnr=k + 1))
        ngm.SetBCName(k, face.role)
        ngm.AddElements(dim=2, index=k + 1, data=np.ascontiguousarray(mesh.facets[face.role], dtype=np.int32), base=0)
    m = ngs.Mesh(ngm)
    t0 = time.perf_counter()
    fes = ngs.H1(m, order=1)
    u, v = fes.TnT()
    kcf = ngs.CoefficientFunction([prob.conductivity_W_per_mK[p] for p in mesh.part_names])
    a = ngs.BilinearForm(fes, symmetric=True)
    a += kcf * ngs.grad(u) * ngs.grad(v) * ngs.dx
    for face in prob.faces:
        h_mean = float(np.mean(facet_h[face.role]))
        a += h_mean * u * v * ngs.ds(face.role)
    pre = ngs.Preconditioner(a, "h1amg")
    a.Assemble()
    f = ngs.LinearForm(fes)
    f += 1.0 * v * ngs.ds(prob.faces[0].role)
    f.Assemble()
    t1 = time.perf_counter()
    gfu = ngs.GridFunction(fes)
    inv = ngs.krylovspace.CGSolver(a.mat, pre.mat, tol=rtol, maxiter=2000)
    gfu.vec.data = inv * f.vec
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1


def run(spec, label, size_mm=None, nut_size_mm=None):
    t0 = time.perf_counter()
    mesh = mesh_spec(spec, size_mm=size_mm, nut_size_mm=nut_size_mm)
    t_mesh = time.perf_counter() - t0
    prob = problem_from_spec(spec, mesh)
    res = solve(mesh, prob)
    t_asm, t_sol, stats, _ = linear_solve(mesh, prob, res.facet_h)
    total = t_mesh + res.timings_s["assembly"] + res.timings_s["solve"]
    print(f"== {label}: {mesh.n_nodes} nodes, {mesh.n_tets} tetrahedra")
    print(f"   meshing                 {t_mesh:8.2f} s")
    print(
        f"   full solve (h(T) fixed point, {res.iterations} iterations, converged={res.converged}): "
        f"assembly {res.timings_s['assembly']:.2f} s, solve {res.timings_s['solve']:.2f} s, "
        f"CG iterations {res.stats['cg_iterations']}"
    )
    print(f"   meshing + assembly + solve {total:8.2f} s")
    print(
        f"   one linear solve, h frozen: assembly {t_asm:.2f} s, solve {t_sol:.2f} s "
        f"({stats.iterations} CG iterations, residual {stats.residual:.1e})"
    )
    print(
        f"   heat balance mismatch   {res.heat_balance['relative_mismatch']:.2e}  "
        f"(in {res.heat_balance['total_in_W']:.3f} W), T_max {res.T_C.max():.3f} C"
    )
    print(f"   peak memory so far      {peak_rss_GB():8.2f} GB")
    try:
        import ngsolve  # noqa: F401
    except ImportError:
        print("   NGSolve: not installed (benchmark extra 'bench'); comparison skipped")
    else:
        n_asm, n_sol = ngsolve_solve(mesh, prob, res.facet_h, prob.linear_rtol)
        print(
            f"   NGSolve: assembly {n_asm:.2f} s, solve {n_sol:.2f} s; "
            f"ratio ours / NGSolve (assembly + solve) {(t_asm + t_sol) / (n_asm + n_sol):.2f}"
        )
    return mesh


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fine-size-mm", type=float, default=3.5)
    ap.add_argument("--fine-nut-size-mm", type=float, default=1.4)
    ap.add_argument("--skip-fine", action="store_true")
    args = ap.parse_args(argv)
    spec = specmod.load(ROOT / "examples" / "reference_bench.toml")
    run(spec, f"default mesh (size {spec.mesh.size_mm} mm, nut {spec.mesh.nut_size_mm} mm)")
    if not args.skip_fine:
        run(
            spec,
            f"fine mesh (size {args.fine_size_mm} mm, nut {args.fine_nut_size_mm} mm)",
            args.fine_size_mm,
            args.fine_nut_size_mm,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
