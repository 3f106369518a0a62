"""The neutral tetrahedral mesh that passes from meshing to the thermal solve and the reduction.

gmsh stays inside :mod:`fem3d.mesh`; everything after it sees this frozen dataclass of arrays.

Boundary roles (keys of ``TetMesh.facets``), by convention:

- ``{part}_air``: faces of ``part`` exposed to air (convection, radiation);
- ``nut1_bore``, ``nut2_bore``: the nut raceway surfaces (nut side of the nut-screw gap);
- ``screw_under_nut1``, ``screw_under_nut2``: screw surface facing each nut bore;
- ``screw_band``: screw lateral surface over the working band (overlaps other screw roles);
- ``table_top``: upper face of the table (heat pad; also part of ``table_air``);
- ``{a}__{b}``: faces of part ``a`` touching part ``b`` (``nut1__table``, ``nut1__spacer``,
  ``spacer__nut2``, ``screw__bearing_fixed``, ...).  For a bonded pair (shared nodes) only one of
  ``a__b``/``b__a`` exists; for a pair joined by a contact conductance both exist and are listed in
  ``interfaces``.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Interface:
    """Two facet groups that match node for node (a contact-conductance pair).

    ``outer_nodes[i]`` and ``inner_nodes[i]`` are corresponding nodes; mapping the facets of
    ``outer_role`` through that correspondence gives the facets of ``inner_role``.  The
    conductance acts per unit area of the outer face (docs/physics.md, heat loss).
    """

    outer_role: str
    inner_role: str
    outer_nodes: np.ndarray  # (P,) int
    inner_nodes: np.ndarray  # (P,) int


@dataclass(frozen=True)
class TetMesh:
    """P1 tetrahedral mesh with named parts and boundary roles.

    Attributes
    ----------
    points_m : ndarray, shape (N, 3)
        node coordinates [m], x along the screw axis.
    tets : ndarray, shape (M, 4)
        node indices of each tetrahedron (positive orientation).
    tet_part : ndarray, shape (M,)
        index into ``part_names`` of each tetrahedron.
    part_names : tuple of str
        solid names (``screw``, ``nut1``, ...).
    facets : dict of str to ndarray, shape (K, 3)
        boundary triangles per role.
    interfaces : tuple of Interface
        contact-conductance pairs whose facets match node for node.
    """

    points_m: np.ndarray
    tets: np.ndarray
    tet_part: np.ndarray
    part_names: tuple[str, ...]
    facets: dict[str, np.ndarray] = field(default_factory=dict)
    interfaces: tuple[Interface, ...] = ()

    @property
    def n_nodes(self) -> int:
        return int(self.points_m.shape[0])

    @property
    def n_tets(self) -> int:
        return int(self.tets.shape[0])

    def part_index(self, name: str) -> int:
        try:
            return self.part_names.index(name)
        except ValueError:
            raise KeyError(f"part {name!r} not in mesh; parts: {list(self.part_names)}") from None

    def tet_volumes_m3(self) -> np.ndarray:
        p = self.points_m[self.tets]
        return np.abs(np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])) / 6.0

    def facet_areas_m2(self, role: str) -> np.ndarray:
        p = self.points_m[self.facets[role]]
        return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


#: id(mesh) -> (weak reference to the mesh, its derived objects)
_DERIVED: dict[int, tuple[weakref.ref, dict]] = {}


def derived(mesh: TetMesh) -> dict:
    """A dict for objects derived from ``mesh`` alone (assembled matrices, plane cuts), kept as
    long as the mesh object lives and dropped with it.  Keyed by identity: a TetMesh holds
    arrays, so it is neither hashable nor compared by value."""
    key = id(mesh)
    hit = _DERIVED.get(key)
    if hit is None or hit[0]() is not mesh:
        hit = _DERIVED[key] = (weakref.ref(mesh, lambda _, k=key: _DERIVED.pop(k, None)), {})
    return hit[1]


def save_npz(mesh: TetMesh, path) -> None:
    """Store a mesh losslessly (arrays, role names, interfaces) in one ``.npz`` file."""
    arrays = {
        "points_m": mesh.points_m,
        "tets": mesh.tets,
        "tet_part": mesh.tet_part,
        "part_names": np.array(mesh.part_names, dtype=str),
        "roles": np.array(list(mesh.facets), dtype=str),
        "n_interfaces": np.array(len(mesh.interfaces)),
    }
    for i, role in enumerate(mesh.facets):
        arrays[f"facets_{i}"] = mesh.facets[role]
    for i, itf in enumerate(mesh.interfaces):
        arrays[f"itf_{i}_roles"] = np.array([itf.outer_role, itf.inner_role], dtype=str)
        arrays[f"itf_{i}_outer"] = itf.outer_nodes
        arrays[f"itf_{i}_inner"] = itf.inner_nodes
    np.savez(path, **arrays)  # uncompressed: 6.6 MB for the reference mesh in 0.01 s (compressed: 1.7 MB in 0.23 s)


def load_npz(path) -> TetMesh:
    """Read a mesh written by :func:`save_npz`."""
    with np.load(path, allow_pickle=False) as z:
        roles = [str(r) for r in z["roles"]]
        facets = {r: z[f"facets_{i}"] for i, r in enumerate(roles)}
        interfaces = tuple(
            Interface(
                str(z[f"itf_{i}_roles"][0]), str(z[f"itf_{i}_roles"][1]), z[f"itf_{i}_outer"], z[f"itf_{i}_inner"]
            )
            for i in range(int(z["n_interfaces"]))
        )
        return TetMesh(
            points_m=z["points_m"],
            tets=z["tets"],
            tet_part=z["tet_part"],
            part_names=tuple(str(p) for p in z["part_names"]),
            facets=facets,
            interfaces=interfaces,
        )
