"""reduced_temperatures.csv and the beam .vtu: exact columns, round trip, readable by meshio and
pyvista, bad files named by line and column."""

from __future__ import annotations

import csv

import meshio
import numpy as np
import pytest

from reduce import CSV_COLUMNS, ReducedTemperatures, ReductionError, read_csv, reduce_field


@pytest.fixture
def reduced():
    """Two components from a two-tet mesh of the unit corner prism, plus a one-node component."""
    points = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]]) * 0.01
    tets = np.array([[0, 1, 2, 3], [1, 2, 3, 4]])
    T = np.array([20.0, 21.5, 19.25, 22.0, 30.0])
    return reduce_field(
        points,
        tets,
        T,
        np.array([0, 1]),
        ("screw", "nut1"),
        {"screw": np.array([0.0, 0.0031, 0.006]), "nut1": np.array([0.005])},
    )


def test_csv_columns_and_round_trip(reduced, tmp_path):
    path = tmp_path / "reduced_temperatures.csv"
    reduced.to_csv(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    expected = ("component", "node", "x_mm", "T_mean_C", "area_mm2", "T_min_C", "T_max_C", "T_std_K")
    assert tuple(rows[0]) == CSV_COLUMNS == expected
    assert [r[0] for r in rows[1:]] == ["screw"] * 3 + ["nut1"]
    assert float(rows[2][2]) == pytest.approx(3.1) and float(rows[2][4]) == pytest.approx(reduced.area_m2[1] * 1e6)
    back = read_csv(path)
    assert back.components == reduced.components
    np.testing.assert_array_equal(back.component_index, reduced.component_index)
    np.testing.assert_array_equal(back.node, reduced.node)
    for f in ("x_m", "T_mean_C", "area_m2", "T_min_C", "T_max_C", "T_std_K"):
        np.testing.assert_allclose(getattr(back, f), getattr(reduced, f), rtol=1e-15, atol=0)


def test_vtu_opens_in_meshio_and_pyvista(reduced, tmp_path):
    import pyvista as pv

    path = tmp_path / "beam.vtu"
    reduced.write_vtu(path)
    m = meshio.read(path)
    np.testing.assert_allclose(m.points[:, 0], reduced.x_m)
    assert np.all(m.points[:, 1:] == 0)
    np.testing.assert_allclose(m.point_data["T_mean_C"], reduced.T_mean_C)
    np.testing.assert_allclose(m.point_data["area_mm2"], reduced.area_m2 * 1e6)
    blocks = {c.type: c.data for c in m.cells}
    np.testing.assert_array_equal(blocks["line"], [[0, 1], [1, 2]])
    np.testing.assert_array_equal(blocks["vertex"], [[3]])
    assert {k: int(v[0]) for k, v in m.field_data.items()} == {"screw": 0, "nut1": 1}
    grid = pv.read(path)
    assert grid.n_points == 4 and grid.n_cells == 3
    np.testing.assert_array_equal(np.sort(grid.cell_data["component"]), [0, 0, 1])
    np.testing.assert_allclose(grid.point_data["T_std_K"], reduced.T_std_K)
    assert {k: int(grid.field_data[k][0]) for k in grid.field_data} == {"screw": 0, "nut1": 1}


def test_vtu_path_must_end_in_vtu(reduced, tmp_path):
    with pytest.raises(ReductionError, match=r"\.vtu"):
        reduced.write_vtu(tmp_path / "beam.vtk")


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda rows: [[c for c in r[:-1]] for r in rows], ["missing columns", "T_std_K"]),
        (lambda rows: rows[:2] + [rows[2][:3] + ["warm"] + rows[2][4:]] + rows[3:], ["line 3", "T_mean_C", "'warm'"]),
        (lambda rows: rows[:2] + [rows[2][:4] + ["nan"] + rows[2][5:]] + rows[3:], ["line 3", "area_mm2", "finite"]),
        (lambda rows: rows[:1] + rows[2:3] + rows[1:2] + rows[3:], ["'screw'", "0..2"]),
        (lambda rows: rows[:2] + [rows[2][:1] + ["x"] + rows[2][2:]] + rows[3:], ["line 3", "node", "'x'"]),
    ],
)
def test_read_csv_errors(reduced, tmp_path, edit, words):
    path = tmp_path / "reduced_temperatures.csv"
    reduced.to_csv(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(edit(rows))
    with pytest.raises(ReductionError) as err:
        read_csv(path)
    for w in words:
        assert w in str(err.value)


def test_component_lookup(reduced):
    sec = reduced.component("nut1")
    assert len(sec) == 1 and sec.name == "nut1" and sec.node.tolist() == [0]
    with pytest.raises(ReductionError, match="'table'"):
        reduced.component("table")


def test_result_checks_shapes():
    with pytest.raises(ReductionError, match="T_mean_C"):
        ReducedTemperatures(("s",), [0, 0], [0, 1], [0.0, 1.0], [1.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [0.0, 0.0])
