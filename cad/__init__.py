"""CAD assembly of a ball screw (cadquery): named solids, face roles by geometry, STEP export.

The names of :mod:`.assembly` are imported on first use (PEP 562): cadquery and OCC take about
2.5 s to import, and the sensor points (:mod:`.sensors`), the geometry and the face roles need
neither, so a run whose mesh comes from the cache, or a sweep's client, never loads them.
"""

import importlib

from .geometry import GeometryError
from .roles import Face, RoleRules, contact_role

_LAZY = {name: "assembly" for name in ("build_assembly", "export_step", "part_solids", "part_volumes_mm3")}

__all__ = [*_LAZY, "GeometryError", "Face", "RoleRules", "contact_role"]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
