"""CSV writers for the beam results (column names fixed by DESIGN 4)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from .errors import BeamInputError
from .layout import NUTS

CASES = ("isothermal", "thermal")
LOAD_DISPLACEMENT_COLUMNS = ("case", "force_N", "displacement_um")
STIFFNESS_COLUMNS = ("case", "force_N", "displacement_um", "secant_N_per_um", "tangent_N_per_um")
BALL_LOADS_COLUMNS = ("case", "force_N", "nut", "ball", "x_mm", "normal_load_N", "axial_load_N")


def _checked(results) -> list:
    if not hasattr(results, "items"):
        raise BeamInputError(f"results: got {type(results).__name__}; allowed: dict case -> BeamResult")
    out = []
    for case, r in results.items():
        if case not in CASES:
            raise BeamInputError(f"results: case {case!r}; allowed: {list(CASES)}")
        if not r.converged:
            raise BeamInputError(
                f"results[{case!r}]: not converged ({r.failed_step}: {r.message}); a failed solve is not written"
            )
        out.append((case, r))
    return out


def _write(path, columns, rows) -> Path:
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        w.writerows(rows)
    return path


def _num(v: float) -> str:
    """Shortest round-trip text of ``v``; an empty cell for an undefined (non-finite) value."""
    v = float(v)
    return repr(v) if math.isfinite(v) else ""


def write_load_displacement_csv(path, results) -> Path:
    """``load_displacement.csv``: case, force_N, displacement_um (one row per load step)."""
    rows = [(case, _num(f), _num(d)) for case, r in _checked(results) for f, d in zip(r.force_N, r.displacement_um)]
    return _write(path, LOAD_DISPLACEMENT_COLUMNS, rows)


def write_stiffness_csv(path, results) -> Path:
    """``stiffness.csv``: case, force_N, displacement_um, secant_N_per_um, tangent_N_per_um.

    The secant stiffness of the first step (the zero-load reference of the curve) is undefined: an
    empty cell (pandas reads it as NaN).
    """
    rows = [
        (
            case,
            _num(row["force_N"]),
            _num(row["displacement_um"]),
            _num(row["secant_N_per_um"]),
            _num(row["tangent_N_per_um"]),
        )
        for case, r in _checked(results)
        for row in r.stiffness_rows()
    ]
    return _write(path, STIFFNESS_COLUMNS, rows)


def write_ball_loads_csv(path, results) -> Path:
    """``ball_loads.csv``: case, force_N, nut, ball, x_mm, normal_load_N, axial_load_N (ball numbered from 0)."""
    rows = []
    for case, r in _checked(results):
        for k, f in enumerate(r.force_N):
            for nut in NUTS:
                loads = zip(r.ball_x_mm[nut], r.ball_normal_load_N[nut][k], r.ball_axial_load_N[nut][k])
                for b, (x, q, qa) in enumerate(loads):
                    rows.append((case, _num(f), nut, b, _num(x), _num(q), _num(qa)))
    return _write(path, BALL_LOADS_COLUMNS, rows)
