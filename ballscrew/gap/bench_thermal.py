"""The ball-screw assembly as the 1D bar network of :mod:`beam.thermal1d`, linearised for the diagnosis.

The parts, their cross-sections, exposed surfaces and thermal connections and the places of the
named sources of DESIGN 3.2 (``nut1_raceway``, ``nut2_raceway``, ``screw_band``,
``bearing_fixed``, ``bearing_floating``, ``heat_pad`` with a table, ``table_heat``) are those of
:func:`beam.thermal1d.part_network`, on a station grid of at most ``dx`` through every part
boundary.  Convection follows the spec's correlations (:mod:`ballscrew.physics.convection`, reference eqs.
3.7-3.15) evaluated at a nominal surface rise, and radiation is linearised there, so that for
fixed h the model is linear in the sources and the ambient (superposition, DESIGN 3.3):
T = T_air + sum_s Q_s u_s with the unit responses u_s of :func:`beam.network1d.unit_responses`.
"""

from __future__ import annotations

import math

import numpy as np

from ballscrew.errors import InputError
from ballscrew.physics import convection as cv
from beam.network1d import LineSource, UnitResponses, linear_operator, unit_responses
from beam.thermal1d import part_network

NOMINAL_RISE_K = 3.0  # surface rise at which free convection and radiation are linearised


def station_grid_m(spec, dx_m: float) -> np.ndarray:
    """Stations along x [m] through every part end, thread range, the working band, the seat
    ends and the nut bodies (flange faces), with no cell longer than ``dx_m``, shape (n,)."""
    if not (isinstance(dx_m, (int, float)) and math.isfinite(dx_m) and dx_m > 0):
        raise InputError(f"dx_m: got {dx_m!r}; allowed: a finite length > 0 [m]")
    mm = 1e-3
    L = spec.screw.length_mm * mm
    breaks = {v * mm for p in spec.parts for v in spec.part_range_mm(p)}
    breaks |= {v * mm for n in ("nut1", "nut2") for v in (*spec.thread_range_mm(n), *getattr(spec, n).body_range_mm)}
    breaks |= {v * mm for v in spec.working_band_mm} | {spec.seat_fixed_end_mm * mm, spec.seat_floating_start_mm * mm}
    lo = min(0.0, min(breaks))
    hi = max(L, max(breaks))
    pts = np.unique(np.round(np.array(sorted(breaks | {lo, hi})) / 1e-9) * 1e-9)
    pts = pts[np.concatenate([[True], np.diff(pts) > 1e-9])]
    n = np.maximum(1, np.ceil(np.diff(pts) / dx_m - 1e-9).astype(int))
    seg = [np.linspace(a, b, k + 1)[:-1] for a, b, k in zip(pts[:-1], pts[1:], n)]
    return np.concatenate(seg + [pts[-1:]])


def build_responses(
    spec, dx_m: float, conductance_factor: float = 1.0, convection_factor: float = 1.0
) -> UnitResponses:
    """Unit responses of the reduced thermal model of ``spec`` at its operating point.

    Parameters
    ----------
    spec : spec.Spec
        geometry, materials, thermal settings and operating point (ambient).
    dx_m : float
        largest cell length [m].
    conductance_factor : float
        multiplies the nut-screw contact conductance h_c (the ``contact_conductance`` effect).
    convection_factor : float
        multiplies every convection coefficient (the ``convection`` effect; radiation stays).

    Returns
    -------
    beam.network1d.UnitResponses
        rise per watt of each named source at every unknown; ``field(powers, T_air)`` gives the
        nodal temperatures per part.
    """
    net = part_network(
        spec,
        station_grid_m(spec, dx_m),
        nut_screw_conductance_factor=conductance_factor,
        convection_factor=convection_factor,
    )
    T_air = spec.operation.ambient_C
    lin = linear_operator(
        list(net.bars.values()),
        net.faces,
        net.links,
        state_C=T_air + NOMINAL_RISE_K,
        h_rad=lambda T: cv.h_radiation_W_per_m2K(1.0, T, T_air),
    )
    return unit_responses(lin, [LineSource(name, *place, 1.0) for name, place in net.places.items()])
