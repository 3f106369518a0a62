"""The 1D fast path against 3D conduction + reduction on the reference bench (docs/physics.md, beam model).

Issue 5 asks both to agree within 0.3 K per node at the nuts.  The 3D side is the project's own
pipeline (cad -> fem3d.mesh_spec -> fem3d.thermal -> reduce) at the spec's mesh sizes; the two
share only the spec, the convection correlations and the friction-heat formula.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

import beam

pytest.importorskip("gmsh")
pytest.importorskip("cadquery")

log = logging.getLogger(__name__)


@pytest.mark.parametrize("pad_W", [0.0, 20.0])
def test_1d_agrees_with_3d_and_reduce_at_the_nuts(bench_spec, bench_mesh, pad_W, capsys):
    import reduce
    from fem3d import thermal
    from fem3d.problem import problem_from_spec

    base, mesh = bench_spec, bench_mesh
    s = base.with_value("operation.heat_pad_W", pad_W)
    lay = beam.layout(s)
    res3 = thermal.solve(mesh, problem_from_spec(s, mesh))
    assert res3.converged
    red = reduce.reduce_field(mesh.points_m, mesh.tets, res3.T_C, mesh.tet_part, mesh.part_names, lay.nodes_x_m)
    one = beam.thermal1d.solve(s, lay)
    diffs = {}
    for comp in lay.components:
        diffs[comp] = float(np.max(np.abs(one.temperatures[comp] - red.component(comp).T_mean_C)))
    with capsys.disabled():
        print(
            f"\nheat pad {pad_W:g} W: largest |T_1D - T_3D| per node: "
            + ", ".join(f"{c} {d:.3f} K" for c, d in diffs.items())
        )
    assert diffs["nut1"] < 0.3 and diffs["nut2"] < 0.3
    assert diffs["screw"] < 0.5
