"""Preloaded double nut on a screw with rigid-body Hertz contacts (reduced structural model).

Nut i carries F_i = C_i max(delta_i, 0)^1.5 (:func:`beam.hertz.nut_axial_constant`, the exact
elliptic-integral contact, reference eq. 3.17).  A spacer
preload sets delta_1 + delta_2 = I (the interference); the external axial force F on nut 1 is
in equilibrium when F_1(s) - F_2(I - s) = F, s = delta_1.  At F = 0 with the nominal
interference each nut carries the preload (the reference's "reference position with no load").
Temperature enters as a change of I (axial growth of the nut pair against the screw) and as a
radial interference per nut.  :mod:`gap.forward` calls it with the beam model's sign convention
(a tensile, negative load on nut 1 is ``-F`` here, pressing nut 1 onto its balls), so the sensor
reads -(s - s_ref) (more approach moves nut 1 toward -x against the screw) plus the elastic and
thermal stretch between the sensor and nut 1's ball centroid.

Why this is not :func:`beam.solve`: the beam model resolves every ball on elastic screw and nut
beams (Newton on the full system); it is the project's structural stage and the diagnosis uses it
through the ``1d``/``3d`` backends (:mod:`gap.pipeline_backend`).  The diagnosis's fits call the
structural stage thousands of times per campaign, and the rigid double nut, two scalar Hertz laws
with the nut axial constants of :func:`beam.hertz.nut_axial_constant` (the same contact), solves a
seven-step load sweep of the reference bench in about 0.4 ms against about 12 ms for
:func:`beam.solve` (measured on the project machine), with the same thermal inputs (axial
interference, radial interference per nut).  The price is stiffness: the rigid nut bodies make
it 4-7 % stiffer than the beam model (tests/test_gap_physics.py).  It keeps the nominal contact
angle whatever ``contact.contact_angle_model`` says (the 1d/3d backends follow it through
:func:`beam.solve`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DoubleNutResult:
    """delta_1 per load step, shape (n,) [m], the nut forces [N], and the solver outcome."""

    delta1_m: np.ndarray
    force1_N: np.ndarray
    force2_N: np.ndarray
    converged: bool
    iterations: int
    residual_N: float


def preload_approach_m(C_N_per_m15: float, preload_N: float) -> float:
    """delta_0 = (F_p / C)^(2/3): the approach at which a nut carries the preload."""
    return (preload_N / C_N_per_m15) ** (2.0 / 3.0)


def solve_double_nut(
    force_N,
    C1: float,
    C2: float,
    interference_m: float,
    radial1_m: float = 0.0,
    radial2_m: float = 0.0,
    tol_N: float = 1e-7,
    max_iter: int = 200,
) -> DoubleNutResult:
    """Equilibrium delta_1 for every external force on nut 1 (vectorised bisection).

    Parameters
    ----------
    force_N : array_like, shape (n,)
        external axial force on nut 1 (positive presses nut 1 harder onto its balls) [N].
    C1, C2 : float
        nut axial constants [N m^-1.5].
    interference_m : float
        delta_1 + delta_2 before the radial terms [m].
    radial1_m, radial2_m : float
        extra axial approach per nut from radial interference [m].
    """
    F = np.atleast_1d(np.asarray(force_N, dtype=float))

    def g(s):
        d1 = np.maximum(s + radial1_m, 0.0)
        d2 = np.maximum(interference_m - s + radial2_m, 0.0)
        return C1 * d1**1.5 - C2 * d2**1.5 - F

    span = abs(interference_m) + abs(radial1_m) + abs(radial2_m) + (np.abs(F).max() / min(C1, C2)) ** (2 / 3) + 1e-9
    lo = np.full_like(F, -span - abs(radial1_m))
    hi = np.full_like(F, span + abs(interference_m) + abs(radial2_m))
    it = 0
    for it in range(1, max_iter + 1):
        mid = 0.5 * (lo + hi)
        gm = g(mid)
        lo = np.where(gm < 0, mid, lo)
        hi = np.where(gm < 0, hi, mid)
        if np.all(hi - lo < 1e-15):
            break
    s = 0.5 * (lo + hi)
    res = float(np.abs(g(s)).max())
    d1 = np.maximum(s + radial1_m, 0.0)
    d2 = np.maximum(interference_m - s + radial2_m, 0.0)
    scale = max(1.0, float(np.abs(F).max()), C1 * max(d1.max(), 0) ** 1.5)
    return DoubleNutResult(s, C1 * d1**1.5, C2 * d2**1.5, bool(res <= max(tol_N, 1e-9 * scale)), it, res)
