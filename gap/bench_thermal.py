"""The ball-screw assembly as a network of axial bars (reduced thermal model of the diagnosis).

Screw, nuts, spacer, table and bearing housings become bars (:mod:`gap.thermal_network`) with
the spec's cross-sections and exposed surfaces; the nut-screw conductance h_c is per unit
nut-bore area (DESIGN 3.3) in series with the radial conduction from each part's mean to its
surface; bonded interfaces keep only that radial conduction.  Convection follows the spec's
correlations (:mod:`fem3d.convection`, reference eqs. 3.7-3.15) evaluated at a nominal surface
rise, and radiation is linearised there, so that for fixed h the model is linear in the sources
(superposition, DESIGN 3.3).  Sources are the named ones of DESIGN 3.2: ``nut1_raceway``,
``nut2_raceway``, ``screw_band``, ``bearing_fixed``, ``bearing_floating``, ``heat_pad``,
``table_heat``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fem3d import convection as cv

from .thermal_network import Bar, EndLink, Link, Network, interval_weights, overlap_m

SOURCES = ("nut1_raceway", "nut2_raceway", "screw_band", "bearing_fixed", "bearing_floating", "heat_pad", "table_heat")
NOMINAL_RISE_K = 3.0  # surface rise at which free convection and radiation are linearised


@dataclass(frozen=True)
class BenchNetwork:
    """The network, and per source its unit distribution over the cells (shape (N,), sums to 1)."""

    net: Network
    loads: dict[str, np.ndarray]


def _edges(a: float, b: float, breaks, dx: float) -> np.ndarray:
    """Cell edges on [a, b] [m] through every break inside, cells no longer than ``dx``."""
    pts = np.unique(np.clip(np.concatenate([[a, b], np.asarray(breaks, dtype=float)]), a, b))
    pts = pts[np.concatenate([[True], np.diff(pts) > 1e-9])]
    out = [pts[:1]]
    for lo, hi in zip(pts[:-1], pts[1:]):
        n = max(1, math.ceil((hi - lo) / dx - 1e-9))
        out.append(np.linspace(lo, hi, n + 1)[1:])
    return np.concatenate(out)


def _covered(edges: np.ndarray, ranges) -> np.ndarray:
    """Length of each cell covered by the union of disjoint ``ranges`` [m]."""
    cov = np.zeros(len(edges) - 1)
    for lo, hi in ranges:
        if hi > lo:
            cov += overlap_m(edges, np.array([lo, hi]))[:, 0]
    return np.minimum(cov, np.diff(edges))


def build_network(spec, dx_m: float, conductance_factor: float = 1.0) -> BenchNetwork:
    """The reduced thermal model of ``spec`` at its operating point, cells of at most ``dx_m``.

    Parameters
    ----------
    spec : spec.Spec
        geometry, materials, thermal settings and operating point (rpm, ambient).
    dx_m : float
        largest cell length [m].
    conductance_factor : float
        multiplies the nut-screw contact conductance h_c (the ``contact_conductance`` effect).
    """
    mm = 1e-3
    T_air = spec.operation.ambient_C
    T_nom = T_air + NOMINAL_RISE_K
    parts = spec.parts
    rng = {p: tuple(v * mm for v in spec.part_range_mm(p)) for p in parts}
    L = spec.screw.length_mm * mm
    k_of = {p: spec.material_of(p).thermal_conductivity_W_per_mK for p in parts}
    eps_of = {p: spec.material_of(p).emissivity for p in parts}
    h_rad = {p: float(cv.h_radiation_W_per_m2K(eps_of[p], T_nom, T_air)) for p in parts}
    breaks = sorted({v for p in parts for v in rng[p]}
                    | {v * mm for n in ("nut1", "nut2") for v in spec.thread_range_mm(n)}
                    | {v * mm for v in spec.working_band_mm}
                    | {spec.seat_fixed_end_mm * mm, spec.seat_floating_start_mm * mm}
                    | {v * mm for n in ("nut1", "nut2") for v in getattr(spec, n).body_range_mm})
    if spec.table is not None:
        breaks += list(rng["table"])
    bars, links, end_links = [], [], []

    # ---- screw: solid cylinder, the bearing seats at the ends
    d_out = spec.screw.outer_diameter_mm * mm
    d_seat = (spec.screw.bearing_seat_diameter_mm or spec.screw.outer_diameter_mm) * mm
    e = _edges(0.0, L, breaks, dx_m)
    c = 0.5 * (e[1:] + e[:-1])
    in_seat = (c < spec.seat_fixed_end_mm * mm) | (c > spec.seat_floating_start_mm * mm)
    d = np.where(in_seat, d_seat, d_out)
    covers = [rng[p] for p in ("nut1", "nut2", "spacer", "bearing_fixed", "bearing_floating") if p in parts]
    exposed = np.diff(e) - _covered(e, covers)
    conv_area = math.pi * d * exposed
    conv_area[0] += math.pi * d[0] ** 2 / 4.0
    conv_area[-1] += math.pi * d[-1] ** 2 / 4.0
    h_screw = float(cv.h_screw_W_per_m2K(spec, T_nom))
    bars.append(Bar("screw", e, math.pi * d**2 / 4.0, k_of["screw"], conv_area,
                    np.full(len(c), h_screw), np.full(len(c), h_rad["screw"])))
    # mean-to-surface resistance per length of a solid cylinder: Q'/(8 pi k) (DESIGN 6, q R^2 / 8k)
    r_screw = 1.0 / (8.0 * math.pi * k_of["screw"])

    def wall(p, d_in, d_o):
        # half-wall radial resistance per length of a cylindrical wall, ln(ro/ri) / (2 pi k) / 2
        return math.log(d_o / d_in) / (4.0 * math.pi * k_of[p])

    # ---- nuts: annuli, nut 1 with its flange, nut 1's body housed by the table
    table_rng = rng.get("table")
    for name in ("nut1", "nut2"):
        n = getattr(spec, name)
        a, b = rng[name]
        e = _edges(a, b, breaks, dx_m)
        c = 0.5 * (e[1:] + e[:-1])
        D = np.full(len(c), n.outer_diameter_mm * mm)
        if n.has_flange:
            f0, f1 = (a, n.body_range_mm[0] * mm) if n.flange_at == "start" else (n.body_range_mm[1] * mm, b)
            D = np.where((c > f0) & (c < f1), n.flange_diameter_mm * mm, D)
        dbore = n.bore_diameter_mm * mm
        housed = _covered(e, [table_rng]) if (table_rng is not None and name == "nut1") else np.zeros(len(c))
        conv_area = math.pi * D * (np.diff(e) - housed)
        annulus = math.pi / 4.0 * (D**2 - dbore**2)
        touching_spacer = "spacer" in parts and spec.spacer_range_mm[1] > spec.spacer_range_mm[0]
        if not (touching_spacer and name == "nut2"):
            conv_area[0] += annulus[0]
        if not (touching_spacer and name == "nut1"):
            conv_area[-1] += annulus[-1]
        step = np.nonzero(np.diff(D) != 0)[0]
        for i in step:  # flange shoulder face
            conv_area[i] += math.pi / 4.0 * abs(D[i] ** 2 - D[i + 1] ** 2)
        h = np.array([float(cv.h_nut_W_per_m2K(spec, Di, T_nom)) for Di in np.unique(D)])
        h_cell = h[np.searchsorted(np.unique(D), D)]
        bars.append(Bar(name, e, annulus, k_of[name], conv_area, h_cell, np.full(len(c), h_rad[name])))
        hc = spec.thermal.nut_screw_conductance_W_per_m2K * conductance_factor
        g = 1.0 / (1.0 / (hc * math.pi * dbore) + wall(name, dbore, n.outer_diameter_mm * mm) + r_screw)
        links.append(Link(name, "screw", g, a, b))

    # ---- spacer between the nuts, bonded or through a conductance at its end faces
    if "spacer" in parts and rng["spacer"][1] > rng["spacer"][0]:
        sp_ = spec.spacer
        a, b = rng["spacer"]
        e = _edges(a, b, breaks, dx_m)
        A = math.pi / 4.0 * ((sp_.outer_diameter_mm * mm) ** 2 - (sp_.bore_diameter_mm * mm) ** 2)
        conv = math.pi * sp_.outer_diameter_mm * mm * np.diff(e)
        h = float(cv.h_nut_W_per_m2K(spec, sp_.outer_diameter_mm * mm, T_nom))
        bars.append(Bar("spacer", e, np.full(len(e) - 1, A), k_of["spacer"], conv,
                        np.full(len(e) - 1, h), np.full(len(e) - 1, h_rad["spacer"])))
        hcs = spec.thermal.spacer_nut_conductance_W_per_m2K
        for nut, x in (("nut1", a), ("nut2", b)):
            nb = next(bb for bb in bars if bb.name == nut)
            i = int(np.argmin(np.abs(nb.centres_m - x)))
            An = float(nb.area_m2[i])
            Ac = min(A, An)
            j = 0 if x == a else len(e) - 2
            R = nb.lengths_m[i] / (2 * k_of[nut] * An) + (e[j + 1] - e[j]) / (2 * k_of["spacer"] * A)
            if hcs is not None:
                R += 1.0 / (hcs * Ac)
            end_links.append(EndLink(nut, "spacer", 1.0 / R, x))

    # ---- table block around nut 1's body
    if table_rng is not None:
        t = spec.table
        a, b = table_rng
        e = _edges(a, b, breaks, dx_m)
        H = (t.top_z_mm - t.bottom_z_mm) * mm
        W = t.width_mm * mm
        D1 = spec.nut1.outer_diameter_mm * mm
        hole = math.pi * D1**2 / 4.0 * _covered(e, [rng["nut1"]]) / np.diff(e)
        A = W * H - hole
        conv = 2.0 * (W + H) * np.diff(e)
        conv[0] += A[0]
        conv[-1] += A[-1]
        h = float(cv.h_free_W_per_m2K(spec, H, T_nom))
        bars.append(Bar("table", e, A, k_of["table"], conv, np.full(len(e) - 1, h), np.full(len(e) - 1, h_rad["table"])))
        r_eq = math.sqrt(W * H / math.pi)
        hnt = spec.thermal.nut_table_conductance_W_per_m2K
        R = wall("nut1", spec.nut1.bore_diameter_mm * mm, D1) + wall("table", D1, max(2 * r_eq, 1.01 * D1))
        if hnt is not None:
            R += 1.0 / (hnt * math.pi * D1)
        lo, hi = max(a, rng["nut1"][0]), min(b, rng["nut1"][1])
        if hi > lo:
            links.append(Link("nut1", "table", 1.0 / R, lo, hi))

    # ---- bearing housings around the seats
    hbs = spec.thermal.bearing_screw_conductance_W_per_m2K
    for name in ("bearing_fixed", "bearing_floating"):
        if name not in parts:
            continue
        bh = getattr(spec, name)
        a, b = rng[name]
        e = _edges(a, b, breaks, dx_m)
        Do = bh.outer_diameter_mm * mm
        A = math.pi / 4.0 * (Do**2 - d_seat**2)
        conv = math.pi * Do * np.diff(e)
        conv[0] += A
        conv[-1] += A
        h = float(cv.h_free_W_per_m2K(spec, Do, T_nom))
        bars.append(Bar(name, e, np.full(len(e) - 1, A), k_of[name], conv, np.full(len(e) - 1, h),
                        np.full(len(e) - 1, h_rad[name])))
        R = r_screw + wall(name, d_seat, Do)
        if hbs is not None:
            R += 1.0 / (hbs * math.pi * d_seat)
        links.append(Link(name, "screw", 1.0 / R, a, b))

    net = Network(tuple(bars), tuple(links), tuple(end_links))
    loads = {}

    def on(bar, x0, x1):
        v = np.zeros(net.size)
        w = interval_weights(net.bar(bar).edges_m, x0, x1)
        v[net.slice(bar)] = w / w.sum()
        return v

    for name in ("nut1", "nut2"):
        lo, hi = spec.thread_range_mm(name)
        loads[f"{name}_raceway"] = on(name, lo * mm, hi * mm)
    lo, hi = spec.working_band_mm
    loads["screw_band"] = on("screw", lo * mm, hi * mm)
    for name, seat in (("bearing_fixed", (0.0, spec.seat_fixed_end_mm * mm)),
                       ("bearing_floating", (spec.seat_floating_start_mm * mm, L))):
        if name in parts:
            loads[name] = on(name, *rng[name])
        elif seat[1] > seat[0]:
            loads[name] = on("screw", *seat)
        else:
            loads[name] = on("screw", *((0.0, 0.02 * L) if name == "bearing_fixed" else (0.98 * L, L)))
    if table_rng is not None:
        loads["heat_pad"] = on("table", *table_rng)
        lo, hi = max(table_rng[0], rng["nut1"][0]), min(table_rng[1], rng["nut1"][1])
        loads["table_heat"] = on("nut1", lo, hi)
    else:
        loads["table_heat"] = on("nut1", *[v * mm for v in spec.nut1.body_range_mm])
    return BenchNetwork(net, loads)
