"""CSV writers for the beam results (column names fixed by docs/formats.md)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from .compliance import CONTACT_PARTS, NUT_PARTS, PARTS, rigidity_N_per_um
from .errors import BeamInputError
from .layout import NUTS

CASES = ("isothermal", "thermal")
LOAD_DISPLACEMENT_COLUMNS = ("case", "force_N", "displacement_um", "displacement_ball_centre_um")
STIFFNESS_COLUMNS = ("case", "force_N", "displacement_um", "secant_N_per_um", "tangent_N_per_um")
BALL_LOADS_COLUMNS = ("case", "force_N", "nut", "ball", "x_mm", "normal_load_N", "axial_load_N")
STIFFNESS_BREAKDOWN_COLUMNS = (
    "case",
    "force_N",
    *(f"{p}_um_per_kN" for p in PARTS),
    "total_um_per_kN",
    "table_rigidity_N_per_um",
    "contact_rigidity_N_per_um",
    "nut_rigidity_N_per_um",
    "sensor_um_per_kN",
)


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
    """``load_displacement.csv``: case, force_N, displacement_um (the sensor's reading),
    displacement_ball_centre_um (nut 1 to screw at the centre of its ball zone); one row per load step."""
    rows = [
        (case, _num(f), _num(d), _num(c))
        for case, r in _checked(results)
        for f, d, c in zip(r.force_N, r.displacement_um, r.displacement_ball_centre_um)
    ]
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


def stiffness_breakdown_rows(results) -> list[dict]:
    """One dict per case and load step with the columns of ``stiffness_breakdown.csv``."""
    rows = []
    for case, r in _checked(results):
        c = r.compliance_um_per_kN
        for k, f in enumerate(r.force_N):
            row = {"case": case, "force_N": float(f)}
            row.update({f"{p}_um_per_kN": float(c[p][k]) for p in PARTS})
            row["total_um_per_kN"] = float(c["total"][k])
            row["table_rigidity_N_per_um"] = 1e3 / float(c["total"][k])
            row["contact_rigidity_N_per_um"] = rigidity_N_per_um(c, CONTACT_PARTS, k)
            row["nut_rigidity_N_per_um"] = rigidity_N_per_um(c, NUT_PARTS, k)
            row["sensor_um_per_kN"] = 1e3 / float(r.tangent_N_per_um[k])
            rows.append(row)
    return rows


def write_stiffness_breakdown_csv(path, results, catalogue_rigidity_N_per_um: float | None = None) -> Path:
    """``stiffness_breakdown.csv``: per case and load step the tangent compliance at nut 1's load
    point split into :data:`beam.compliance.PARTS` [um/kN], their total, the rigidities of the
    table (1 / total), of the ball contacts and of the nut assembly [N/um], and the compliance the
    displacement sensor reads (1 / the tangent of ``stiffness.csv``).  With a catalogue value,
    a last column ``catalogue_rigidity_N_per_um`` (the same on every row)."""
    columns = STIFFNESS_BREAKDOWN_COLUMNS
    if catalogue_rigidity_N_per_um is not None:
        columns = (*columns, "catalogue_rigidity_N_per_um")
    rows = []
    for row in stiffness_breakdown_rows(results):
        if catalogue_rigidity_N_per_um is not None:
            row["catalogue_rigidity_N_per_um"] = catalogue_rigidity_N_per_um
        rows.append([row["case"]] + [_num(row[c]) for c in columns[1:]])
    return _write(path, columns, rows)
