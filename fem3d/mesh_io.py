"""MSH 4.1 output of a :class:`~fem3d.tetmesh.TetMesh` with physical groups, and reading it back.

Roles overlap (``screw_band`` shares facets with ``screw_air``), and gmsh physical groups are sets
of entities, so the facets are split into one discrete surface per distinct set of roles and each
role becomes a physical group of those surfaces.  Volumes: one discrete volume and one physical
group per part.  MSH 2.2 is not used: it keeps one physical tag per element and so loses
overlapping groups.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ballscrew.errors import InputError

from .tetmesh import TetMesh

log = logging.getLogger(__name__)


def _role_atoms(mesh: TetMesh):
    """Facets grouped by the set of roles they carry: list of (roles tuple, facets (K, 3))."""
    keys, owners = [], []
    for k, (_role, f) in enumerate(mesh.facets.items()):
        keys.append(np.sort(f, axis=1))
        owners.append(np.full(len(f), k))
    if not keys:
        return []
    allf = np.concatenate(keys)
    own = np.concatenate(owners)
    uniq, inv = np.unique(allf, axis=0, return_inverse=True)
    inv = inv.ravel()
    names = list(mesh.facets)
    member = np.zeros((len(uniq), len(names)), dtype=bool)
    member[inv, own] = True
    sig, sig_inv = np.unique(member, axis=0, return_inverse=True)
    sig_inv = sig_inv.ravel()
    # the facet orientation as stored in its first role
    first = np.full(len(uniq), -1)
    order = np.arange(len(allf))[::-1]
    first[inv[order]] = order
    oriented = np.concatenate(list(mesh.facets.values()))[first]
    return [(tuple(n for n, m in zip(names, sig[k]) if m), oriented[sig_inv == k]) for k in range(len(sig))]


def write_msh(path, mesh) -> Path:
    """Write ``mesh`` as binary MSH 4.1 with a physical volume per part and a physical surface per role.

    Coordinates are written in metres (the TetMesh unit).  Binary, because the ASCII file of the
    bench mesh (123k tets) took 0.6-0.8 s to write and 0.2 s to read, the binary one 0.37 s and
    0.06 s; gmsh and meshio read either.

    Parameters
    ----------
    path : str or Path
        output file (``.msh``).
    mesh : TetMesh, or the ``gmsh`` module
        a TetMesh, or ``gmsh`` itself to write the current gmsh model as it is.

    Returns
    -------
    Path
    """
    import gmsh

    from .mesh_gmsh import gmsh_session

    path = Path(path)
    if mesh is gmsh:
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 1)
        gmsh.write(str(path))
        return path
    if not isinstance(mesh, TetMesh):
        raise TypeError(f"mesh must be a TetMesh or the gmsh module; got {type(mesh).__name__}")
    with gmsh_session():
        model = gmsh.model
        node_tags = np.arange(1, mesh.n_nodes + 1)
        next_elem = 1
        first = True
        for k, part in enumerate(mesh.part_names):
            vt = model.addDiscreteEntity(3)
            if first:
                model.mesh.addNodes(3, vt, node_tags, mesh.points_m.ravel())
                first = False
            t = mesh.tets[mesh.tet_part == k] + 1
            model.mesh.addElementsByType(vt, 4, np.arange(next_elem, next_elem + len(t)), t.ravel())
            next_elem += len(t)
            model.setPhysicalName(3, model.addPhysicalGroup(3, [vt]), part)
        role_tags: dict[str, list[int]] = {r: [] for r in mesh.facets}
        for roles, f in _role_atoms(mesh):
            st = model.addDiscreteEntity(2)
            model.mesh.addElementsByType(st, 2, np.arange(next_elem, next_elem + len(f)), (f + 1).ravel())
            next_elem += len(f)
            for r in roles:
                role_tags[r].append(st)
        for r, tags in role_tags.items():
            model.setPhysicalName(2, model.addPhysicalGroup(2, tags), r)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.SaveAll", 0)
        gmsh.option.setNumber("Mesh.Binary", 1)
        gmsh.write(str(path))
    log.info("wrote %s (%d nodes, %d tets, %d roles)", path, mesh.n_nodes, mesh.n_tets, len(mesh.facets))
    return path


def read_msh(path, reader: str = "gmsh", interfaces=None) -> TetMesh:
    """Read an MSH 4.1 file written by :func:`write_msh` back into a TetMesh.

    Parts come from the physical volumes, roles from the physical surfaces.  Interfaces are rebuilt
    from the role names: ``{nut}_bore`` / ``screw_under_{nut}`` (radial scaling from the mean radii)
    and every ``a__b`` / ``b__a`` pair (coincident nodes).

    Parameters
    ----------
    path : str or Path
    reader : {"gmsh", "meshio"}
        which library parses the file; with meshio, its ``gmsh:bounding_entities`` cell set (not a
        physical group) is skipped.
    interfaces : sequence of (outer_role, inner_role, scale), optional
        pairs to match instead of the naming convention (``scale`` = outer radius / inner radius).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if reader == "gmsh":
        pts, parts, tets, facets = _read_gmsh(path)
    elif reader == "meshio":
        pts, parts, tets, facets = _read_meshio(path)
    else:
        raise InputError(f"reader must be 'gmsh' or 'meshio'; got {reader!r}")
    tet_part = np.concatenate([np.full(len(t), k) for k, t in enumerate(tets)])
    if interfaces is None:
        ifaces = _interfaces(pts, facets)
    else:
        from .mesh_gmsh import match_interface

        ifaces = tuple(match_interface(pts, facets, o, i, s) for o, i, s in interfaces)
    return TetMesh(pts, np.concatenate(tets), tet_part, tuple(parts), facets, ifaces)


def _interfaces(points_m, facets):
    from .mesh_gmsh import match_interface

    out = []
    for role in facets:
        if role.endswith("_bore") and f"screw_under_{role[:-5]}" in facets:
            inner = f"screw_under_{role[:-5]}"
            r_out = np.hypot(*points_m[np.unique(facets[role])][:, 1:].T).mean()
            r_in = np.hypot(*points_m[np.unique(facets[inner])][:, 1:].T).mean()
            out.append(match_interface(points_m, facets, role, inner, r_out / r_in))
    from cad.roles import contact_pair

    pairs = []
    for role in facets:
        if "__" in role:
            a, b = contact_pair(*role.split("__"))
            if f"{a}__{b}" in facets and f"{b}__{a}" in facets and (a, b) not in pairs:
                pairs.append((a, b))
    # inner role: the first part in role-name order (as mesh_spec writes it), outer: the second
    out += [match_interface(points_m, facets, f"{b}__{a}", f"{a}__{b}", 1.0) for a, b in pairs]
    return tuple(out)


def _read_gmsh(path):
    import gmsh

    from .mesh_gmsh import gmsh_session

    with gmsh_session():
        gmsh.merge(str(path))
        tags, coords, _ = gmsh.model.mesh.getNodes()
        tags = np.asarray(tags, dtype=np.int64)
        lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
        lookup[tags] = np.arange(tags.size)
        pts = np.asarray(coords).reshape(-1, 3)
        parts, tets, facets = [], [], {}
        for dim, ptag in gmsh.model.getPhysicalGroups():
            if dim not in (2, 3):
                continue
            want, nper = (4, 4) if dim == 3 else (2, 3)
            blocks = []
            for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, ptag):
                types, _, nodes = gmsh.model.mesh.getElements(dim, ent)
                blocks += [np.asarray(n, dtype=np.int64).reshape(-1, nper) for t, n in zip(types, nodes) if t == want]
            arr = lookup[np.concatenate(blocks)] if blocks else np.empty((0, nper), dtype=np.int64)
            name = gmsh.model.getPhysicalName(dim, ptag)
            if dim == 3:
                parts.append(name)
                tets.append(arr)
            else:
                facets[name] = arr
    return pts, parts, tets, facets


def _read_meshio(path):
    import meshio

    m = meshio.read(path)
    dims = {name: int(v[1]) for name, v in m.field_data.items()}
    parts, tets, facets = [], [], {}
    for name, blocks in m.cell_sets.items():
        if name.startswith("gmsh:"):  # meshio's bookkeeping (gmsh:bounding_entities), not a group
            continue
        want, nper = ("tetra", 4) if dims[name] == 3 else ("triangle", 3)
        arr = [
            m.cells[k].data[idx]
            for k, idx in enumerate(blocks)
            if idx is not None and len(idx) and m.cells[k].type == want
        ]
        arr = np.concatenate(arr).astype(np.int64) if arr else np.empty((0, nper), dtype=np.int64)
        if dims[name] == 3:
            parts.append(name)
            tets.append(arr)
        else:
            facets[name] = arr
    return np.asarray(m.points, dtype=float), parts, tets, facets
