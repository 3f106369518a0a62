"""Friction heat of the nut-screw coupling (reference section 3.2.4).

Q_ns = M omega                      (reference eq. 3.5)
M    = F_n mu r_c                   (reference eq. 3.6), or M from the measured torque curve
Q_ns = Q_n + Q_s                    (reference eq. 3.4), Q_n = share * Q_ns

F_n is the sum of the ball normal loads of both nuts.  Until the beam model supplies them, each
nut carries its preload, whose balls sum to F_pre / (sin alpha cos phi) in the normal direction
(reference eq. 3.17: F_ax = F_n sin(alpha) cos(phi)).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ballscrew.errors import InputError

NUTS = ("nut1", "nut2")


class SourceError(InputError):
    """A heat-source input outside what the model allows."""


def angular_speed_rad_per_s(rpm: float) -> float:
    """omega = 2 pi n / 60 [rad/s]."""
    return 2.0 * math.pi * rpm / 60.0


def preload_normal_load_N(spec) -> dict[str, float]:
    """Summed ball normal load per nut in the preload state, F_pre / (sin alpha cos phi) (eq. 3.17)."""
    alpha = math.radians(spec.contact.contact_angle_deg)
    fn = spec.preload.force_N / (math.sin(alpha) * math.cos(spec.lead_angle_rad))
    return {nut: fn for nut in NUTS}


def nut_normal_loads_N(spec, ball_normal_load_N: Mapping[str, object] | None) -> dict[str, float]:
    """Summed normal load per nut [N]: from the beam's ball loads, or the preload state when None.

    Parameters
    ----------
    ball_normal_load_N : mapping nut -> array_like of ball normal loads [N] (or their sum), or None
    """
    if ball_normal_load_N is None:
        return preload_normal_load_N(spec)
    out = {}
    for nut in NUTS:
        if nut not in ball_normal_load_N:
            raise SourceError(f"ball_normal_load_N: missing {nut!r}; allowed keys: {list(NUTS)}")
        loads = np.asarray(ball_normal_load_N[nut], dtype=float)
        if not np.all(np.isfinite(loads)) or np.any(loads < 0):
            raise SourceError(f"ball_normal_load_N[{nut!r}]: {loads!r}; allowed: finite values >= 0 N")
        out[nut] = float(loads.sum())
    return out


def friction_torque_Nm(spec, normal_loads_N: Mapping[str, float]) -> float:
    """Friction torque M [N m]: the measured curve at the spec's rpm, else F_n mu r_c (eq. 3.6)."""
    op = spec.operation
    if op.friction_torque is not None:
        return float(np.interp(op.rpm, op.friction_torque.rpm, op.friction_torque.torque_Nm))
    if op.friction_coefficient is None:
        raise SourceError("operation: neither friction_torque nor friction_coefficient is given; allowed: one of them")
    r_c_m = (op.action_radius_mm if op.action_radius_mm is not None else 0.5 * spec.screw.pitch_diameter_mm) * 1e-3
    return float(sum(normal_loads_N.values()) * op.friction_coefficient * r_c_m)


def friction_heat_W(spec, ball_normal_load_N: Mapping[str, object] | None = None) -> tuple[float, dict[str, float]]:
    """Q_ns = M omega [W] (eq. 3.5) and the nuts' shares of Q_n (proportional to their normal loads).

    Returns
    -------
    Q_ns_W : float
    nut_share : dict nut -> fraction, summing to 1
    """
    loads = nut_normal_loads_N(spec, ball_normal_load_N)
    total = sum(loads.values())
    share = {n: (loads[n] / total if total > 0 else 0.5) for n in NUTS}
    Q = friction_torque_Nm(spec, loads) * angular_speed_rad_per_s(spec.operation.rpm)
    return Q, share
