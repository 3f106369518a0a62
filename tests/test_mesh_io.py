"""MSH 4.1 output: physical groups survive a round trip through gmsh and meshio."""

import gmsh
import meshio
import numpy as np
import pytest

from fem3d.mesh import mesh_coaxial, mesh_cylinder, mesh_spec, write_msh
from fem3d.mesh_io import read_msh


@pytest.fixture(scope="module")
def cond_mesh(bench_spec):
    s = bench_spec.with_value("thermal.nut_table_conductance_W_per_m2K", 500.0)
    return mesh_spec(s, size_mm=16.0, nut_size_mm=7.0)


def _rows(f):
    return {tuple(r) for r in np.sort(f, axis=1)}


def _same_mesh(a, b):
    assert a.part_names == b.part_names
    assert np.allclose(a.points_m, b.points_m, rtol=0, atol=1e-15)
    for k in range(len(a.part_names)):
        assert _rows(a.tets[a.tet_part == k]) == _rows(b.tets[b.tet_part == k])
    assert set(a.facets) == set(b.facets)
    for role in a.facets:
        assert len(a.facets[role]) == len(b.facets[role]) and _rows(a.facets[role]) == _rows(b.facets[role]), role
    ia = {(i.outer_role, i.inner_role): dict(zip(i.outer_nodes, i.inner_nodes)) for i in a.interfaces}
    ib = {(i.outer_role, i.inner_role): dict(zip(i.outer_nodes, i.inner_nodes)) for i in b.interfaces}
    assert ia == ib


@pytest.mark.parametrize("reader", ["gmsh", "meshio"])
@pytest.mark.parametrize("which", ["spec", "coaxial"])
def test_round_trip(which, reader, cond_mesh, tmp_path):
    m = cond_mesh if which == "spec" else mesh_coaxial(0.02, 0.03, 0.1, 0.008)
    before = (m.points_m.copy(), m.tets.copy(), {r: f.copy() for r, f in m.facets.items()})
    path = write_msh(tmp_path / "m.msh", m)
    assert path.read_bytes().split(b"\n")[1].startswith(b"4.1 1 ")  # MSH 4.1, binary (file-type 1)
    pairs = None if which == "spec" else [("outer_bore", "inner_surface", 1.0)]
    back = read_msh(path, reader=reader, interfaces=pairs)
    _same_mesh(m, back)
    # the input is unchanged
    assert np.array_equal(before[0], m.points_m) and np.array_equal(before[1], m.tets)
    assert all(np.array_equal(before[2][r], m.facets[r]) for r in m.facets)


def test_meshio_bounding_entities_is_not_a_part(cond_mesh, tmp_path):
    path = write_msh(tmp_path / "m.msh", cond_mesh)
    raw = meshio.read(path)
    assert "gmsh:bounding_entities" in raw.cell_sets  # meshio's bookkeeping set
    assert read_msh(path, reader="meshio").part_names == cond_mesh.part_names


def test_physical_groups_per_part_and_role(cond_mesh, tmp_path):
    path = write_msh(tmp_path / "m.msh", cond_mesh)
    raw = meshio.read(path)
    vols = {n for n, (_, d) in raw.field_data.items() if d == 3}
    surfs = {n for n, (_, d) in raw.field_data.items() if d == 2}
    assert vols == set(cond_mesh.part_names)
    assert surfs == set(cond_mesh.facets)


def test_msh22_would_lose_overlapping_roles(tmp_path, monkeypatch):
    """Why 4.1: in MSH 2.2 an element carries one physical tag, so overlapping roles come back wrong."""
    m = mesh_cylinder(0.02, 1.0, 0.02, band_m=(0.4, 0.6))
    set_number = gmsh.option.setNumber

    def force_22(name, value):
        set_number(name, 2.2 if name == "Mesh.MshFileVersion" else value)

    monkeypatch.setattr(gmsh.option, "setNumber", force_22)
    path = write_msh(tmp_path / "old.msh", m)
    monkeypatch.undo()
    back = read_msh(path, reader="gmsh")
    assert len(back.facets["side"]) != len(m.facets["side"]) or len(back.facets["band"]) != len(m.facets["band"])
    good = read_msh(write_msh(tmp_path / "new.msh", m))
    assert all(len(good.facets[r]) == len(m.facets[r]) for r in m.facets)


def test_write_rejects_other_objects(tmp_path):
    with pytest.raises(TypeError, match="TetMesh"):
        write_msh(tmp_path / "x.msh", {"points": []})


def test_read_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_msh(tmp_path / "absent.msh")


def test_write_the_live_gmsh_model(tmp_path):
    from fem3d import mesh_gmsh as g

    with g.gmsh_session():
        g.revolve_profile([(0, 0), (10, 0), (10, 3), (0, 3)])
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 2.0)
        g.generate(3)
        n = gmsh.model.mesh.getNodes()[0].size
        path = write_msh(tmp_path / "live.msh", gmsh)
    assert path.read_bytes().split(b"\n")[1].startswith(b"4.1 1 ")  # MSH 4.1, binary (file-type 1)
    assert len(meshio.read(path).points) == n
