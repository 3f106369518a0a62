"""gmsh meshers: the ball-screw assembly of a spec, and two analytic test bodies.

Public API::

    mesh_spec(spec, size_mm=None, nut_size_mm=None) -> TetMesh
    mesh_cylinder(radius_m, length_m, size_m, band_m=None) -> TetMesh
    mesh_coaxial(inner_radius_m, outer_radius_m, length_m, size_m) -> TetMesh
    write_msh(path, mesh)        # MSH 4.1 with physical groups
    MeshingError

All meshes are P1 tetrahedra, points in metres, x along the axis, with boundary roles named as in
:mod:`fem3d.tetmesh`.  gmsh runs with one thread and a fixed seed so reruns reproduce.
"""

from __future__ import annotations

import logging

import gmsh
import numpy as np

from . import mesh_gmsh as g
from .mesh_gmsh import MeshingError, MeshInputError
from .mesh_io import write_msh
from .tetmesh import TetMesh

log = logging.getLogger(__name__)

__all__ = ["mesh_spec", "mesh_cylinder", "mesh_coaxial", "write_msh", "MeshingError", "MeshInputError"]


def _check_positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MeshInputError(f"{name} must be a positive number; got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise MeshInputError(f"{name} must be a positive finite number; got {value!r}")
    return v


def _near(a: float, b: float) -> bool:
    return abs(a - b) < g.GEOM_TOL_MM


def mesh_cylinder(radius_m: float, length_m: float, size_m: float, band_m=None) -> TetMesh:
    """Solid cylinder along x from 0 to L, part ``cyl``.

    Parameters
    ----------
    radius_m, length_m : float
        radius R and length L [m].
    size_m : float
        target element size [m].
    band_m : (float, float), optional
        (x0, x1) with 0 < x0 < x1 < L [m]: the lateral surface is split there and role ``band``
        holds the part between.

    Returns
    -------
    TetMesh
        roles ``side`` (whole lateral surface, band included), ``end0`` (x = 0), ``end1`` (x = L),
        and ``band`` if requested.
    """
    R = _check_positive("radius_m", radius_m) * 1e3
    L = _check_positive("length_m", length_m) * 1e3
    h = _check_positive("size_m", size_m) * 1e3
    xs = [0.0, L]
    if band_m is not None:
        try:
            x0, x1 = (float(v) * 1e3 for v in band_m)
        except (TypeError, ValueError):
            raise MeshInputError(f"band_m must be a pair (x0, x1) in metres; got {band_m!r}") from None
        if not (0.0 < x0 < x1 < L):
            raise MeshInputError(f"band_m must satisfy 0 < x0 < x1 < length_m={length_m}; got {band_m!r}")
        xs = [0.0, x0, x1, L]
    profile = [(0.0, 0.0), (L, 0.0)] + [(x, R) for x in reversed(xs)]
    with g.gmsh_session():
        vol = g.revolve_profile(profile)
        gmsh.model.occ.synchronize()
        roles: dict[str, list[int]] = {"side": [], "end0": [], "end1": []}
        if band_m is not None:
            roles["band"] = []
        for s in g.describe_surfaces():
            if s.kind == "xplane":
                roles["end0" if _near(s.x_max, 0.0) else "end1"].append(s.tag)
            elif s.kind == "cylinder":
                roles["side"].append(s.tag)
                if band_m is not None and s.x_min > x0 - g.GEOM_TOL_MM and s.x_max < x1 + g.GEOM_TOL_MM:
                    roles["band"].append(s.tag)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        g.generate(3)
        raw = g.extract({"cyl": [vol]}, roles)
    log.info("mesh_cylinder: %d nodes, %d tets", raw.points_m.shape[0], raw.tets.shape[0])
    return TetMesh(raw.points_m, raw.tets, raw.tet_part, raw.part_names, raw.facets)


def mesh_coaxial(inner_radius_m: float, outer_radius_m: float, length_m: float, size_m: float) -> TetMesh:
    """A solid cylinder inside a tube, touching at r = a without shared nodes.

    Parameters
    ----------
    inner_radius_m, outer_radius_m : float
        a < b [m].
    length_m : float
        both bodies span x in [0, L] [m].
    size_m : float
        target element size [m].

    Returns
    -------
    TetMesh
        parts ``inner`` (r < a) and ``outer`` (a < r < b); roles ``inner_surface``, ``outer_bore``
        (both at r = a), ``outer_side`` (r = b), ``inner_end0``, ``inner_end1``, ``outer_end0``,
        ``outer_end1``; one Interface(outer_role="outer_bore", inner_role="inner_surface") whose
        paired nodes coincide.
    """
    a = _check_positive("inner_radius_m", inner_radius_m) * 1e3
    b = _check_positive("outer_radius_m", outer_radius_m) * 1e3
    L = _check_positive("length_m", length_m) * 1e3
    h = _check_positive("size_m", size_m) * 1e3
    if not b > a:
        raise MeshInputError(f"outer_radius_m must exceed inner_radius_m={inner_radius_m}; got {outer_radius_m}")
    with g.gmsh_session():
        vin = g.revolve_profile([(0.0, 0.0), (L, 0.0), (L, a), (0.0, a)])
        vout = g.revolve_profile([(0.0, a), (L, a), (L, b), (0.0, b)])
        gmsh.model.occ.synchronize()
        owner = {vin: "inner", vout: "outer"}
        roles = {
            k: []
            for k in (
                "inner_surface",
                "outer_bore",
                "outer_side",
                "inner_end0",
                "inner_end1",
                "outer_end0",
                "outer_end1",
            )
        }
        for s in g.describe_surfaces():
            part = owner[s.volumes[0]]
            if s.kind == "xplane":
                roles[f"{part}_end{0 if _near(s.x_max, 0.0) else 1}"].append(s.tag)
            elif s.kind == "cylinder" and _near(s.radius, a):
                roles["inner_surface" if part == "inner" else "outer_bore"].append(s.tag)
            elif s.kind == "cylinder" and _near(s.radius, b):
                roles["outer_side"].append(s.tag)
        if len(roles["outer_bore"]) != 1 or len(roles["inner_surface"]) != 1:
            raise MeshingError(f"coaxial geometry: expected one bore and one inner surface, got {roles}")
        g.set_periodic_radial(roles["outer_bore"][0], roles["inner_surface"][0], 1.0)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        g.generate(3)
        raw = g.extract({"inner": [vin], "outer": [vout]}, roles)
    iface = g.match_interface(raw.points_m, raw.facets, "outer_bore", "inner_surface", 1.0)
    log.info("mesh_coaxial: %d nodes, %d tets", raw.points_m.shape[0], raw.tets.shape[0])
    return TetMesh(raw.points_m, raw.tets, raw.tet_part, raw.part_names, raw.facets, (iface,))


def mesh_spec(spec, size_mm: float | None = None, nut_size_mm: float | None = None, step=None) -> TetMesh:
    """Mesh the CAD assembly of ``spec`` (or its STEP file); see :func:`fem3d.mesh_spec.mesh_spec`."""
    from .mesh_spec import mesh_spec as _mesh_spec

    return _mesh_spec(spec, size_mm=size_mm, nut_size_mm=nut_size_mm, step=step)
