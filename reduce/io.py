"""File formats of the reduction: ``reduced_temperatures.csv`` and the beam ``.vtu`` (docs/formats.md)."""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path

import numpy as np

from .errors import ReductionError
from .result import ReducedTemperatures

log = logging.getLogger(__name__)

#: CSV columns (an interface: add, never rename) and the factor from the SI field to the column
CSV_COLUMNS = ("component", "node", "x_mm", "T_mean_C", "area_mm2", "T_min_C", "T_max_C", "T_std_K")
_SCALE = {
    "x_mm": ("x_m", 1e3),
    "T_mean_C": ("T_mean_C", 1.0),
    "area_mm2": ("area_m2", 1e6),
    "T_min_C": ("T_min_C", 1.0),
    "T_max_C": ("T_max_C", 1.0),
    "T_std_K": ("T_std_K", 1.0),
}


def write_csv(res: ReducedTemperatures, path) -> None:
    """Write ``res`` as ``reduced_temperatures.csv`` (mm, mm^2, degC, K), shortest round-trip floats.

    Parameters
    ----------
    res : ReducedTemperatures
    path : str or Path
    """
    cols = {c: getattr(res, f) * s for c, (f, s) in _SCALE.items()}
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for i in range(len(res)):
            name, node = res.components[res.component_index[i]], int(res.node[i])
            w.writerow([name, node] + [repr(float(cols[c][i])) for c in CSV_COLUMNS[2:]])
    log.info("wrote %d rows to %s", len(res), path)


def read_csv(path) -> ReducedTemperatures:
    """Read a ``reduced_temperatures.csv`` written by :func:`write_csv` (or by hand).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    ReducedTemperatures
        components in order of first appearance.

    Raises
    ------
    ReductionError
        missing columns, non-numeric or non-finite cells, node indices that do not run 0..n-1 per
        component, or x not strictly increasing along a component (file, line and column named).
    """
    path = Path(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, col = _header_columns(path, rows)
    names: list[str] = []
    comp, node, stats = [], [], {c: [] for c in CSV_COLUMNS[2:]}
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) < len(header):
            raise ReductionError(f"{path}: line {line} has {len(row)} cells; the header has {len(header)}")
        name = row[col["component"]].strip()
        if not name:
            raise ReductionError(f"{path}: line {line}, column component is empty")
        if name not in names:
            names.append(name)
        comp.append(names.index(name))
        node.append(_integer_cell(path, line, row[col["node"]]))
        for c in CSV_COLUMNS[2:]:
            stats[c].append(_finite_cell(path, line, c, row[col[c]]))
    comp_a = np.array(comp, dtype=np.intp)
    order = np.argsort(comp_a, kind="stable")
    comp_a, node_a = comp_a[order], np.array(node, dtype=np.intp)[order]
    fields = {f: np.array(stats[c])[order] / s for c, (f, s) in _SCALE.items()}
    _check_component_rows(path, names, comp_a, node_a, fields["x_m"])
    return ReducedTemperatures(tuple(names), comp_a, node_a, **fields)


def _header_columns(path: Path, rows: list) -> tuple[list, dict]:
    """(header cells, column -> its index in a row); raises on an empty file or missing columns."""
    if not rows:
        raise ReductionError(f"{path}: empty file; expected the header {','.join(CSV_COLUMNS)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        raise ReductionError(f"{path}: missing columns {missing}; the header must contain {list(CSV_COLUMNS)}")
    return header, {c: header.index(c) for c in CSV_COLUMNS}


def _integer_cell(path: Path, line: int, cell: str) -> int:
    """The node index in a cell of the ``node`` column."""
    cell = cell.strip()
    try:
        return int(cell)
    except ValueError:
        raise ReductionError(f"{path}: line {line}, column node: {cell!r} is not an integer") from None


def _finite_cell(path: Path, line: int, column: str, cell: str) -> float:
    """The finite number in a cell of a numeric column."""
    cell = cell.strip()
    try:
        val = float(cell)
    except ValueError:
        raise ReductionError(f"{path}: line {line}, column {column}: {cell!r} is not a number") from None
    if not math.isfinite(val):
        raise ReductionError(f"{path}: line {line}, column {column}: {cell!r} is not finite")
    return val


def _check_component_rows(path: Path, names: list, comp_a: np.ndarray, node_a: np.ndarray, x_m: np.ndarray) -> None:
    """Per component: nodes 0..n-1 in file order and x strictly increasing with node."""
    for k, name in enumerate(names):
        rows_k = comp_a == k
        if not np.array_equal(node_a[rows_k], np.arange(rows_k.sum())):
            raise ReductionError(
                f"{path}: nodes of component {name!r} must run 0..{rows_k.sum() - 1} in file order; "
                f"got {node_a[rows_k].tolist()[:10]}"
            )
        if np.any(np.diff(x_m[rows_k]) <= 0):
            raise ReductionError(f"{path}: x_mm of component {name!r} must be strictly increasing with node")


def write_vtu(res: ReducedTemperatures, path) -> None:
    """Write the beam as a VTK unstructured grid that ParaView and pyvista open.

    Each component gets its own points on the axis, ``(x_m, 0, 0)`` in metres like the 3D mesh
    (so the beam overlays ``temperature.vtu``), joined by line cells between consecutive nodes; a
    component with one node gets a vertex cell.

    Point data: ``T_mean_C``, ``area_mm2``, ``T_std_K``, ``T_min_C``, ``T_max_C``, ``x_mm``,
    ``node``.  Cell data: ``component`` (index into ``res.components``); field data: one
    integer array per component name holding its index (the convention of ``temperature.vtu``;
    numeric, so that meshio reads the file too).

    Parameters
    ----------
    res : ReducedTemperatures
    path : str or Path
        ending in ``.vtu``.
    """
    import pyvista as pv

    if Path(path).suffix != ".vtu":
        raise ReductionError(f"beam file path must end in .vtu; got {str(path)!r}")
    n = len(res)
    pts = np.column_stack([res.x_m, np.zeros(n), np.zeros(n)])
    same = res.component_index[1:] == res.component_index[:-1]
    first = np.r_[True, ~same]
    last = np.r_[~same, True]
    alone = np.flatnonzero(first & last)
    seg = np.flatnonzero(same)  # a line from row i to row i + 1 inside one component
    cells = np.concatenate(
        [
            np.column_stack([np.full(seg.size, 2), seg, seg + 1]).ravel(),
            np.column_stack([np.ones(alone.size, int), alone]).ravel(),
        ]
    )
    types = np.r_[np.full(seg.size, pv.CellType.LINE), np.full(alone.size, pv.CellType.VERTEX)].astype(np.uint8)
    grid = pv.UnstructuredGrid(cells.astype(np.int64), types, pts)
    for name, values in (
        ("T_mean_C", res.T_mean_C),
        ("area_mm2", res.area_m2 * 1e6),
        ("T_std_K", res.T_std_K),
        ("T_min_C", res.T_min_C),
        ("T_max_C", res.T_max_C),
        ("x_mm", res.x_m * 1e3),
        ("node", res.node.astype(np.int32)),
    ):
        grid.point_data[name] = np.asarray(values)
    grid.cell_data["component"] = res.component_index[np.r_[seg, alone]].astype(np.int32)
    for k, name in enumerate(res.components):
        grid.field_data[name] = np.array([k], dtype=np.int32)
    grid.save(str(path))
    log.info("wrote beam of %d components, %d nodes to %s", len(res.components), n, path)
