"""Exact integrals of a linear (P1) field over the triangles of the cut polygons.

Every cut polygon is stored as two triangles ``(p0, p1, p2)`` and ``(p0, p2, p3)`` (see
:mod:`reduce.cut_table`); on each the field is linear, given by its vertex values.  With the
barycentric coordinates ``l_i`` of a triangle of area ``A`` one has
``int l_i dA = A/3`` and ``int l_i l_j dA = A (1 + delta_ij) / 12``, both from the integral of area
coordinates ``int l1^a l2^b l3^c dA = a! b! c! 2A / (a + b + c + 2)!`` (Zienkiewicz, Taylor & Zhu,
The Finite Element Method: Its Basis and Fundamentals, section on area coordinates), hence

- ``int T dA = A (T0 + T1 + T2) / 3``,
- ``int T^2 dA = A (T0^2 + T1^2 + T2^2 + T0 T1 + T1 T2 + T0 T2) / 6``.

The spread is integrated about the polygon's mean (``T - mean`` at the vertices), not as
``int T^2 - A mean^2``, so it stays exact and non-negative when the variation is tiny against the
level (a few mK on 20 degC).
"""

from __future__ import annotations

import numpy as np

_TRIANGLES = ((0, 1, 2), (0, 2, 3))


def integral_linear(values: np.ndarray, tri_area: np.ndarray) -> np.ndarray:
    """``int T dA`` over each polygon.

    Parameters
    ----------
    values : ndarray, shape (P, 4)
        field at the polygon's four points.
    tri_area : ndarray, shape (P, 2)
        areas of the triangles (p0, p1, p2) and (p0, p2, p3) [m^2].

    Returns
    -------
    ndarray, shape (P,)
        integral of the field [unit of field x m^2].
    """
    v0, v1, v2, v3 = values.T
    return (tri_area[:, 0] * (v0 + v1 + v2) + tri_area[:, 1] * (v0 + v2 + v3)) / 3.0


def integral_square(values: np.ndarray, tri_area: np.ndarray) -> np.ndarray:
    """``int T^2 dA`` over each polygon, exact for the linear field.

    Parameters
    ----------
    values : ndarray, shape (P, 4)
        field at the polygon's four points (pass ``T - mean`` for the central moment).
    tri_area : ndarray, shape (P, 2)
        triangle areas [m^2].

    Returns
    -------
    ndarray, shape (P,)
        integral of the squared field [unit^2 x m^2], >= 0.
    """
    out = np.zeros(values.shape[0])
    for k, (i, j, l) in enumerate(_TRIANGLES):
        a, b, c = values[:, i], values[:, j], values[:, l]
        out += tri_area[:, k] * (a * a + b * b + c * c + a * b + b * c + a * c) / 6.0
    return out
