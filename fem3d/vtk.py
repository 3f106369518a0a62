"""The temperature field as a VTK unstructured grid (``temperature.vtu``) via meshio.

Point data ``T_C``; cell data ``component`` (index into the mesh's part names).  The part names go
into the file's field data ``component_names`` (one array per part, its value the index), so
ParaView and pyvista show which index is which part.
"""

from __future__ import annotations

import numpy as np
import meshio

from .tetmesh import TetMesh


def write_temperature_vtu(path, mesh: TetMesh, T_C: np.ndarray) -> None:
    """Write the nodal field ``T_C`` (N,) [C] on ``mesh`` as a VTU file at ``path``.

    Raises
    ------
    ValueError
        if ``T_C`` is not finite or does not have one value per node.
    """
    T = np.asarray(T_C, dtype=float)
    if T.shape != (mesh.n_nodes,):
        raise ValueError(f"T_C: shape {T.shape}; allowed: ({mesh.n_nodes},), one value per node")
    if not np.all(np.isfinite(T)):
        raise ValueError(f"T_C: {int(np.sum(~np.isfinite(T)))} non-finite values; allowed: finite temperatures")
    out = meshio.Mesh(
        points=np.asarray(mesh.points_m, dtype=float),
        cells=[("tetra", np.asarray(mesh.tets, dtype=np.int64))],
        point_data={"T_C": T},
        cell_data={"component": [np.asarray(mesh.tet_part, dtype=np.int32)]},
        field_data={name: np.array([i]) for i, name in enumerate(mesh.part_names)},
    )
    meshio.write(str(path), out, file_format="vtu", binary=True)
