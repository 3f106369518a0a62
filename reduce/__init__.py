"""Reduction of the 3D temperature field onto the beam nodes (docs/physics.md, reduction, reference section 4.4).

``reduce_field(points_m, tets, T_C, tet_part, part_names, nodes_x_m)`` cuts each component's
tetrahedra with the plane x = x_i of each of its beam nodes and integrates the P1 field exactly
over the cut: mean, area, min, max and standard deviation per component and node.

>>> res = reduce_field(mesh.points_m, mesh.tets, T_C, mesh.tet_part, mesh.part_names,
...                    {"screw": x_screw_m, "nut1": x_nut1_m})       # doctest: +SKIP
>>> res.component("nut1").T_mean_C                                    # doctest: +SKIP
>>> res.to_csv("reduced_temperatures.csv"); res.write_vtu("beam.vtu")  # doctest: +SKIP

For many fields on one mesh (fits, superposition), cut once and reduce each field:
``cuts = cut_planes(points_m, tets, tet_part, part_names, nodes_x_m)``, then ``cuts.reduce(T_C)``.
Files: :mod:`reduce.io`; what a section is at nodes, faces and end faces: :mod:`reduce.planes`.
"""

from .errors import ReductionError
from .io import CSV_COLUMNS, read_csv, write_csv, write_vtu
from .planes import PlaneCuts, cut_planes, reduce_field
from .result import ComponentSections, ReducedTemperatures

__all__ = [
    "reduce_field",
    "cut_planes",
    "PlaneCuts",
    "ReducedTemperatures",
    "ComponentSections",
    "ReductionError",
    "read_csv",
    "write_csv",
    "write_vtu",
    "CSV_COLUMNS",
]
