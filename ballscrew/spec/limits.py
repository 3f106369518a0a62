"""Size limits checked before any stage runs: the 3D element count and the beam's node count.

A spec whose mesh would not fit the machine (``mesh.nut_size_mm = 1e-12``) is refused at
validation, naming the size fields, instead of meshing for hours.  The tetrahedron count is
estimated per region as ``C * volume / size^3``: the nut pair's box at ``mesh.nut_size_mm``,
everything else at ``mesh.size_mm``, with part volumes from the spec's dimensions and ``C``
calibrated on the examples (gmsh's HXT meshes hold 5 to 7 tetrahedra per ``size^3``; the
estimate is within 40 % of the examples' meshes at 0.5 to 1.5 times their sizes).
"""

from __future__ import annotations

import math

#: largest estimated tetrahedron count of a 3D mesh: the reference bench (0.12 million) runs in
#: about 10 s; at half its sizes (0.84 million) in 32 s with 1.4 GB, so the limit is about
#: 2 minutes and 4 GB on a 2-core machine
MAX_TETRAHEDRA = 2_500_000
#: tetrahedra per size^3 of volume (calibrated on examples/*.toml)
TETS_PER_CUBE = 6.0
#: largest beam node count (bar nodes along the screw and the nuts, plus the balls)
MAX_BEAM_NODES = 50_000


def _ring_mm3(d_out: float, d_in: float, length: float) -> float:
    return 0.25 * math.pi * max(d_out**2 - d_in**2, 0.0) * max(length, 0.0)


def _overlap(a: float, b: float, lo: float, hi: float) -> float:
    """Share of [a, b] inside [lo, hi]."""
    return max(0.0, min(b, hi) - max(a, lo)) / (b - a) if b > a else 0.0


def part_volumes_mm3(spec) -> dict[str, tuple[float, float, float, float]]:
    """(volume, x_start, x_end, largest radius) of each part, from the spec's dimensions [mm]."""
    sc = spec.screw
    out = {"screw": (_ring_mm3(sc.outer_diameter_mm, 0.0, sc.length_mm), 0.0, sc.length_mm, sc.outer_diameter_mm / 2)}
    for nut in ("nut1", "nut2"):
        n = getattr(spec, nut)
        v = _ring_mm3(n.outer_diameter_mm, n.bore_diameter_mm, n.length_mm)
        r = n.outer_diameter_mm / 2
        if n.has_flange:
            v += _ring_mm3(n.flange_diameter_mm, n.outer_diameter_mm, n.flange_length_mm)
            r = max(r, n.flange_diameter_mm / 2)
        out[nut] = (v, n.x_start_mm, n.x_end_mm, r)
    if spec.spacer is not None:
        a, b = spec.spacer_range_mm
        out["spacer"] = (_ring_mm3(spec.spacer.outer_diameter_mm, spec.spacer.bore_diameter_mm, b - a), a, b, 0.0)
    if spec.table is not None:
        t = spec.table
        box = t.width_mm * (t.top_z_mm - t.bottom_z_mm) * t.length_mm
        v = box - _ring_mm3(spec.nut1.outer_diameter_mm, 0.0, t.length_mm)
        out["table"] = (v, t.x_start_mm, t.x_start_mm + t.length_mm, math.hypot(t.width_mm / 2, t.top_z_mm))
    seat = sc.bearing_seat_diameter_mm or sc.outer_diameter_mm
    for side in ("bearing_fixed", "bearing_floating"):
        h = getattr(spec, side)
        if h is not None:
            a, b = spec.part_range_mm(side)
            out[side] = (_ring_mm3(h.outer_diameter_mm, seat, h.length_mm), a, b, h.outer_diameter_mm / 2)
    return out


def tetrahedra_by_region(spec, size_mm: float | None = None, nut_size_mm: float | None = None):
    """Estimated tetrahedra (in the nut pair's box, elsewhere) at the given (or the spec's) sizes."""
    size = spec.mesh.size_mm if size_mm is None else size_mm
    fine = spec.mesh.nut_size_mm if nut_size_mm is None else nut_size_mm
    x0, x1 = spec.nut1.x_start_mm - fine, spec.nut2.x_end_mm + fine
    r_box = max(0.5 * (n.flange_diameter_mm or n.outer_diameter_mm) for n in (spec.nut1, spec.nut2)) + fine
    v_in = v_out = 0.0
    for v, a, b, r in part_volumes_mm3(spec).values():
        inside = v * _overlap(a, b, x0, x1) * min(1.0, (r_box / r) ** 2 if r > 0 else 1.0)
        v_in += inside
        v_out += v - inside
    return TETS_PER_CUBE * v_in / fine**3, TETS_PER_CUBE * v_out / size**3


def estimated_tetrahedra(spec, size_mm: float | None = None, nut_size_mm: float | None = None) -> float:
    """Estimated tetrahedron count of the spec's 3D mesh at the given (or the spec's) sizes."""
    return sum(tetrahedra_by_region(spec, size_mm, nut_size_mm))


def estimated_beam_nodes(spec) -> float:
    """Bar nodes (screw and nuts at ``beam.element_size_mm``) plus the balls of both nuts."""
    length = spec.screw.length_mm + spec.nut1.length_mm + spec.nut2.length_mm
    return length / spec.beam.element_size_mm + spec.balls_per_nut("nut1") + spec.balls_per_nut("nut2")
