"""How a plane x = x0 cuts one tetrahedron, as a lookup table over the vertices' sides.

Each vertex lies below (``x < x0``), on (``x = x0``) or above (``x > x0``) the plane, which gives
3**4 = 81 sign patterns.  For every pattern the table lists the cut polygon as four points, each the
interpolation ``(1 - t) v_a + t v_b`` along a tetrahedron edge ``(a, b)`` (``a == b`` for a vertex on
the plane).  The polygon is always written as the two triangles ``(p0, p1, p2)`` and
``(p0, p2, p3)``: a quadrilateral uses both, a triangle repeats its last point (``p3 = p2``, so the
second triangle has zero area).

Kinds:

- ``NONE``: the plane misses the tetrahedron or touches it in a vertex or an edge (no area);
- ``CUT``: the plane passes through the interior (a triangle or a quadrilateral);
- ``FACE``: three vertices lie on the plane; the cut is that face, which a neighbouring
  tetrahedron of the same component may share (the caller counts each face once).

The table is built once, at import, by a loop over the 81 patterns (not over tetrahedra).
"""

from __future__ import annotations

import itertools

import numpy as np

NONE, CUT, FACE = 0, 1, 2

#: powers of three that turn the per-vertex side (0 below, 1 on, 2 above) into a pattern code
PATTERN_WEIGHTS = np.array([1, 3, 9, 27], dtype=np.int64)


def _polygon(below: list[int], on: list[int], above: list[int]) -> tuple[int, list[tuple[int, int]]]:
    """Kind and the four (a, b) edge points of the cut for one sign pattern."""
    nb, no, na = len(below), len(on), len(above)
    if no == 0 and nb == 2 and na == 2:
        (b1, b2), (a1, a2) = below, above
        # consecutive points share a face of the tetrahedron, so the order is the polygon's
        return CUT, [(b1, a1), (b1, a2), (b2, a2), (b2, a1)]
    if no == 0 and min(nb, na) == 1:
        lone, others = (below[0], above) if nb == 1 else (above[0], below)
        pts = [(lone, o) for o in others]
        return CUT, pts + [pts[-1]]
    if no == 1 and nb >= 1 and na >= 1:
        lone, others = (below[0], above) if nb == 1 else (above[0], below)
        pts = [(on[0], on[0])] + [(lone, o) for o in others]
        return CUT, pts + [pts[-1]]
    if no == 2 and nb == 1 and na == 1:
        pts = [(on[0], on[0]), (on[1], on[1]), (below[0], above[0])]
        return CUT, pts + [pts[-1]]
    if no == 3:
        pts = [(v, v) for v in on]
        return FACE, pts + [pts[-1]]
    return NONE, [(0, 0)] * 4


def _build() -> tuple[np.ndarray, np.ndarray]:
    kind = np.zeros(81, dtype=np.int8)
    edges = np.zeros((81, 4, 2), dtype=np.int8)
    for sides in itertools.product(range(3), repeat=4):
        code = int(np.dot(sides, PATTERN_WEIGHTS))
        below = [v for v in range(4) if sides[v] == 0]
        on = [v for v in range(4) if sides[v] == 1]
        above = [v for v in range(4) if sides[v] == 2]
        kind[code], pts = _polygon(below, on, above)
        edges[code] = pts
    kind.setflags(write=False)
    edges.setflags(write=False)
    return kind, edges


#: KIND[code] -> NONE | CUT | FACE;  EDGES[code] -> (4, 2) local vertex pairs of the cut points
KIND, EDGES = _build()
