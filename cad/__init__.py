"""CAD assembly of a ball screw (cadquery): named solids, face roles by geometry, STEP export."""

from .assembly import build_assembly, export_step, part_solids, part_volumes_mm3
from .geometry import GeometryError
from .roles import Face, RoleRules, contact_role

__all__ = [
    "build_assembly",
    "export_step",
    "part_solids",
    "part_volumes_mm3",
    "GeometryError",
    "Face",
    "RoleRules",
    "contact_role",
]
