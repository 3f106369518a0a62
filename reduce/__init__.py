"""Reduction of the 3D temperature field onto the beam nodes (DESIGN 3.4, reference section 4.4).

``reduce_field(points_m, tets, T_C, tet_part, part_names, nodes_x_m)`` cuts each component's
tetrahedra with the plane x = x_i of each of its beam nodes and integrates the P1 field exactly
over the cut: mean, area, min, max and standard deviation per component and node.
"""

from .errors import ReductionError
from .io import CSV_COLUMNS, read_csv, write_csv, write_vtu
from .planes import PlaneCuts, cut_planes, reduce_field
from .result import ComponentSections, ReducedTemperatures

__all__ = [
    "reduce_field", "cut_planes", "PlaneCuts", "ReducedTemperatures", "ComponentSections", "ReductionError",
    "read_csv", "write_csv", "write_vtu", "CSV_COLUMNS",
]
