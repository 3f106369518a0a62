"""Checks of the reduction's inputs: each raises ReductionError naming the field, the value and
what is allowed, and the ``validate_*`` helpers return a clean (copied) array."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .errors import ReductionError


def _describe(a: np.ndarray) -> str:
    return f"array of shape {a.shape} and dtype {a.dtype}"


def validate_points(points_m) -> np.ndarray:
    p = np.asarray(points_m)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0 or not np.issubdtype(p.dtype, np.number):
        raise ReductionError(f"points_m must be a non-empty numeric (N, 3) array [m]; got {_describe(p)}")
    p = np.array(p, dtype=np.float64)
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise ReductionError(f"points_m must be finite; row {bad} is {p[bad].tolist()}")
    return p


def validate_tets(tets, n_points: int) -> np.ndarray:
    t = np.asarray(tets)
    if t.ndim != 2 or t.shape[1] != 4 or t.shape[0] == 0 or not np.issubdtype(t.dtype, np.integer):
        raise ReductionError(f"tets must be a non-empty integer (M, 4) array of node indices; got {_describe(t)}")
    lo, hi = int(t.min()), int(t.max())
    if lo < 0 or hi >= n_points:
        raise ReductionError(f"tets must index points_m (0..{n_points - 1}); found node indices {lo}..{hi}")
    # int32 halves the memory traffic of the gathers; indices beyond it stay int64
    return np.array(t, dtype=np.int32 if n_points < np.iinfo(np.int32).max else np.intp)


def validate_part_names(part_names) -> tuple[str, ...]:
    if isinstance(part_names, str) or not all(isinstance(n, str) for n in part_names):
        raise ReductionError(f"part_names must be a sequence of str; got {part_names!r}")
    names = tuple(part_names)
    if len(set(names)) != len(names) or not names:
        raise ReductionError(f"part_names must be non-empty and unique; got {names!r}")
    return names


def validate_tet_part(tet_part, n_tets: int, n_parts: int) -> np.ndarray:
    tp = np.asarray(tet_part)
    if tp.shape != (n_tets,) or not np.issubdtype(tp.dtype, np.integer):
        raise ReductionError(f"tet_part must be an integer array of shape ({n_tets},); got {_describe(tp)}")
    lo, hi = int(tp.min()), int(tp.max())
    if lo < 0 or hi >= n_parts:
        raise ReductionError(f"tet_part must index part_names (0..{n_parts - 1}); found {lo}..{hi}")
    return np.array(tp, dtype=np.intp)


def validate_field(T_C, n_points: int) -> np.ndarray:
    T = np.asarray(T_C)
    if T.shape != (n_points,) or not np.issubdtype(T.dtype, np.number):
        raise ReductionError(f"T_C must be a numeric nodal field of shape ({n_points},); got {_describe(T)}")
    T = np.array(T, dtype=np.float64)
    if not np.all(np.isfinite(T)):
        bad = int(np.flatnonzero(~np.isfinite(T))[0])
        raise ReductionError(f"T_C must be finite; node {bad} has {float(T[bad])!r}")
    return T


def validate_nodes(nodes_x_m, part_names: tuple[str, ...]) -> dict[str, np.ndarray]:
    if not isinstance(nodes_x_m, Mapping) or not nodes_x_m:
        raise ReductionError(
            "nodes_x_m must be a non-empty mapping component name -> (n,) x positions [m]; "
            f"got {type(nodes_x_m).__name__} {nodes_x_m!r:.60}"
        )
    out: dict[str, np.ndarray] = {}
    for name, xs in nodes_x_m.items():
        if name not in part_names:
            raise ReductionError(f"nodes_x_m names component {name!r}, which is not in part_names {list(part_names)}")
        x = np.asarray(xs)
        if x.ndim != 1 or x.size == 0 or not np.issubdtype(x.dtype, np.number):
            raise ReductionError(f"nodes_x_m[{name!r}] must be a non-empty 1-D numeric array [m]; got {_describe(x)}")
        x = np.array(x, dtype=np.float64)
        if not np.all(np.isfinite(x)):
            raise ReductionError(f"nodes_x_m[{name!r}] must be finite; got {x[~np.isfinite(x)][:3].tolist()}")
        if x.size > 1 and not np.all(np.diff(x) > 0):
            i = int(np.flatnonzero(np.diff(x) <= 0)[0])
            raise ReductionError(
                f"nodes_x_m[{name!r}] must be strictly increasing; "
                f"x[{i}] = {float(x[i])!r} m, x[{i + 1}] = {float(x[i + 1])!r} m"
            )
        out[name] = x
    return out


def check_snap_tol(snap_tol_m: float) -> None:
    if not (np.isfinite(snap_tol_m) and snap_tol_m >= 0):
        raise ReductionError(f"snap_tol_m must be a finite length >= 0 [m]; got {float(snap_tol_m)!r}")
