"""Benchmark of the 3D thermal solve on examples/reference_bench.toml.

Prints, for the default mesh and a fine mesh (about 300k nodes): nodes, tetrahedra, seconds of
meshing, assembly and solve (the full problem with the h(T) fixed point, and one linear solve with
h frozen), the fixed-point and CG iterations, the heat-balance mismatch and the peak memory.  When
NGSolve is installed (benchmark-only extra ``bench``), the same linear problem is assembled and
solved in NGSolve on the same mesh and the time ratio is printed.

The frozen-h solves, ours and NGSolve's, each run in a fresh interpreter on the same saved mesh;
ours is cold (the scikit-fem mesh, its facet table and every matrix built anew).  Each is run
``--repeat`` times (default 3 on the default mesh, 1 on the fine one) and the fastest run counts.  The memory of
each is the rise of the peak resident set over the resident set before it (the peak is reset
through /proc/self/clear_refs, Linux), NGSolve's mesh construction included.

Run: ``.venv/bin/python benchmarks/thermal.py [--fine-size-mm 3.5 --fine-nut-size-mm 1.4]``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ballscrew import spec as specmod  # noqa: E402
from fem3d.linsolve import AMGCG  # noqa: E402
from fem3d.mesh import mesh_spec  # noqa: E402
from fem3d.problem import problem_from_spec  # noqa: E402
from fem3d.tetmesh import load_npz, save_npz  # noqa: E402
from fem3d.thermal import _Operator, solve  # noqa: E402


def peak_rss_GB() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


def _status_GB(field: str) -> float:
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024**2
    raise KeyError(field)


def peak_rise_GB(fn, *args):
    """``fn(*args)`` and the rise of the peak resident set it caused [GB] (None where the peak
    cannot be reset)."""
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")  # reset VmHWM to the current resident set
        before = _status_GB("VmRSS")
    except OSError:
        return fn(*args), None
    out = fn(*args)
    return out, _status_GB("VmHWM") - before


def linear_solve(mesh, prob, facet_h):
    """Assemble K + C + H with h frozen at ``facet_h`` and solve once, cold (a fresh mesh object:
    no assembled piece reused); (assembly s, solve s, CG stats, field)."""
    mesh = dataclasses.replace(mesh)
    t0 = time.perf_counter()
    op = _Operator(mesh, prob)
    A = (op.K + op.robin([0.0] * len(prob.faces), [facet_h[f.role] for f in prob.faces])).tocsr()
    b = op.load({s.name: s.power_W for s in op.sources if op.unit_loads[s.name] is not None})
    t1 = time.perf_counter()
    x, stats = AMGCG(A).solve(A, b, rtol=prob.linear_rtol)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, stats, x


def ngsolve_solve(mesh, prob, facet_h, rtol):
    """The same frozen-h problem in NGSolve (P1, h1amg-preconditioned CG): (assembly s, solve s);
    the times leave out the construction of NGSolve's mesh."""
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


def frozen_solve(which: str, mesh, prob, facet_h) -> dict:
    """One frozen-h assembly + solve, ours or NGSolve's, with the peak rise of the resident set."""
    if which == "ngsolve":
        import ngsolve  # noqa: F401  (imported before the measurement, as skfem is)

        (t_asm, t_sol), rise = peak_rise_GB(ngsolve_solve, mesh, prob, facet_h, prob.linear_rtol)
        return {"assembly": t_asm, "solve": t_sol, "rise_GB": rise}
    (t_asm, t_sol, stats, _), rise = peak_rise_GB(linear_solve, mesh, prob, facet_h)
    return {"assembly": t_asm, "solve": t_sol, "rise_GB": rise, "cg": stats.iterations, "residual": stats.residual}


def in_child(which: str, folder: Path) -> dict:
    """:func:`frozen_solve` in a fresh interpreter on the mesh and film coefficients in ``folder``,
    so that neither solver finds memory freed by an earlier one (the peak rise would hide it)."""
    out = subprocess.run(
        [sys.executable, __file__, "--child", which, "--folder", str(folder)],
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")},
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def child_main(which: str, folder: Path) -> int:
    spec = specmod.load(ROOT / "examples" / "reference_bench.toml")
    mesh = load_npz(folder / "mesh.npz")
    prob = problem_from_spec(spec, mesh)
    with np.load(folder / "facet_h.npz") as z:
        facet_h = {k: z[k] for k in z.files}
    print(json.dumps(frozen_solve(which, mesh, prob, facet_h)))
    return 0


def best_of(which: str, folder: Path, repeat: int) -> dict:
    """The fastest (assembly + solve) of ``repeat`` fresh-process runs, with the largest peak rise
    of them: on a shared machine the minimum is the run least slowed by other processes."""
    runs = [in_child(which, folder) for _ in range(max(1, repeat))]
    best = min(runs, key=lambda r: r["assembly"] + r["solve"])
    rises = [r["rise_GB"] for r in runs if r["rise_GB"] is not None]
    return {**best, "rise_GB": max(rises) if rises else None, "runs": len(runs)}


def run(spec, label, size_mm=None, nut_size_mm=None, repeat=1):
    t0 = time.perf_counter()
    mesh = mesh_spec(spec, size_mm=size_mm, nut_size_mm=nut_size_mm)
    t_mesh = time.perf_counter() - t0
    prob = problem_from_spec(spec, mesh)
    res = solve(mesh, prob)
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
        f"   heat balance mismatch   {res.heat_balance['relative_mismatch']:.2e}  "
        f"(in {res.heat_balance['total_in_W']:.3f} W), T_max {res.T_C.max():.3f} C"
    )
    print(f"   peak memory so far      {peak_rss_GB():8.2f} GB")
    with tempfile.TemporaryDirectory(prefix="bench-thermal-") as tmp:
        folder = Path(tmp)
        save_npz(mesh, folder / "mesh.npz")
        np.savez(folder / "facet_h.npz", **res.facet_h)
        ours = best_of("ours", folder, repeat)
        print(
            f"   one linear solve, h frozen (fresh process, best of {ours['runs']}): "
            f"assembly {ours['assembly']:.2f} s, solve {ours['solve']:.2f} s "
            f"({ours['cg']} CG iterations, residual {ours['residual']:.1e}), peak rise {_GB(ours['rise_GB'])}"
        )
        try:
            import ngsolve  # noqa: F401
        except ImportError:
            print("   NGSolve: not installed (benchmark extra 'bench'); comparison skipped")
            return mesh
        ng = best_of("ngsolve", folder, repeat)
    ratio = (ours["assembly"] + ours["solve"]) / (ng["assembly"] + ng["solve"])
    mem = ours["rise_GB"] / ng["rise_GB"] if ours["rise_GB"] and ng["rise_GB"] else None
    print(
        f"   NGSolve (fresh process, best of {ng['runs']}): "
        f"assembly {ng['assembly']:.2f} s, solve {ng['solve']:.2f} s, "
        f"peak rise {_GB(ng['rise_GB'])} (its mesh included)"
    )
    print(
        f"   ratio ours / NGSolve: time (assembly + solve) {ratio:.2f}, "
        f"peak memory rise {'n/a' if mem is None else f'{mem:.2f}'}"
    )
    return mesh


def _GB(value) -> str:
    return "n/a" if value is None else f"{value:.2f} GB"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fine-size-mm", type=float, default=3.5)
    ap.add_argument("--fine-nut-size-mm", type=float, default=1.4)
    ap.add_argument("--skip-fine", action="store_true")
    ap.add_argument("--repeat", type=int, default=3, help="fresh-process runs per solver on the default mesh")
    ap.add_argument("--fine-repeat", type=int, default=1, help="the same on the fine mesh")
    ap.add_argument("--child", choices=("ours", "ngsolve"), help=argparse.SUPPRESS)
    ap.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child_main(args.child, args.folder)
    spec = specmod.load(ROOT / "examples" / "reference_bench.toml")
    run(spec, f"default mesh (size {spec.mesh.size_mm} mm, nut {spec.mesh.nut_size_mm} mm)", repeat=args.repeat)
    if not args.skip_fine:
        run(
            spec,
            f"fine mesh (size {args.fine_size_mm} mm, nut {args.fine_nut_size_mm} mm)",
            args.fine_size_mm,
            args.fine_nut_size_mm,
            repeat=args.fine_repeat,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
