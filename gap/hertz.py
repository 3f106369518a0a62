"""Hertz point contact of a ball in the screw and nut grooves (reduced structural model).

Normal approach delta = c Q^(2/3) per contact with the Hamrock-Brewe approximations of the
elliptic-integral solution (Hamrock & Brewe 1983, J. Lubr. Tech. 105; Harris, Rolling Bearing
Analysis, ch. 6): k = 1.0339 (Ry/Rx)^0.636, E = 1.0003 + 0.5968 Rx/Ry,
F = 1.5277 + 0.6023 ln(Ry/Rx), delta = F [9/(2 E R) (Q/(pi k E'))^2]^(1/3).
Ball-screw and ball-nut contacts act in series, so Q = K delta^1.5 with K = (c_s + c_n)^(-3/2).
"""

from __future__ import annotations

import math


def curvature_radii_m(ball_d_m: float, pitch_d_m: float, conformity: float, contact_angle_rad: float, concave: bool):
    """Effective radii (Rx rolling direction, Ry across the groove) [m] (Harris eq. 2.27 ff).

    ``concave`` is True for the nut (the raceway wraps round the ball in the rolling direction).
    """
    D = ball_d_m
    ca = math.cos(contact_angle_rad)
    if concave:
        inv_rx = 2.0 / D - 2.0 * ca / (pitch_d_m + D * ca)
    else:
        inv_rx = 2.0 / D + 2.0 * ca / (pitch_d_m - D * ca)
    inv_ry = 2.0 / D - 1.0 / (conformity * D)
    return 1.0 / inv_rx, 1.0 / inv_ry


def approach_coefficient(Rx_m: float, Ry_m: float, E_eff_Pa: float) -> float:
    """c in delta = c Q^(2/3) [m N^(-2/3)] (Hamrock-Brewe fits); E_eff = E / (1 - nu^2)."""
    if Ry_m < Rx_m:
        Rx_m, Ry_m = Ry_m, Rx_m
    ratio = Ry_m / Rx_m
    k = 1.0339 * ratio**0.636
    Ee = 1.0003 + 0.5968 / ratio
    F = 1.5277 + 0.6023 * math.log(ratio)
    R = 1.0 / (1.0 / Rx_m + 1.0 / Ry_m)
    return F * (9.0 / (2.0 * Ee * R) / (math.pi * k * E_eff_Pa) ** 2) ** (1.0 / 3.0)


def ball_constant(spec) -> float:
    """K in Q = K delta^1.5 for one ball between screw and nut [N m^-1.5]."""
    D = spec.balls.diameter_mm * 1e-3
    d0 = spec.screw.pitch_diameter_mm * 1e-3
    a = math.radians(spec.contact.contact_angle_deg)
    m = spec.material_of("screw")
    E = m.youngs_modulus_GPa * 1e9 / (1.0 - m.poisson_ratio**2)
    cs = approach_coefficient(*curvature_radii_m(D, d0, spec.contact.screw_conformity, a, False), E)
    cn = approach_coefficient(*curvature_radii_m(D, d0, spec.contact.nut_conformity, a, True), E)
    return (cs + cn) ** -1.5


def nut_axial_constant(spec, nut: str) -> float:
    """C in F_ax = C delta_ax^1.5 for a rigid nut [N m^-1.5].

    F_ax = N Q sin(alpha) cos(phi) (eq. 3.17) with the normal approach
    delta_n = delta_ax sin(alpha) cos(phi), so C = N K (sin(alpha) cos(phi))^2.5.
    """
    s = math.sin(math.radians(spec.contact.contact_angle_deg)) * math.cos(spec.lead_angle_rad)
    return spec.balls_per_nut(nut) * ball_constant(spec) * s**2.5
