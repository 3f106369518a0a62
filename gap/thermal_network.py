"""Steady conduction on a network of axial bars (the reference's 1D thermal model, section 4.3).

Each bar is split into cells along x; neighbouring cells conduct through k A / dx (eq. 4.14 for
linear elements, lumped), cells lose heat to the air through h P dx (eqs. 4.15-4.16) and bars
couple to each other through a conductance per unit length over their axial overlap (the thermal
connections of section 4.3).  For fixed h the system is linear in the sources and the ambient:
with theta = T - T_air, K theta = q, so the field is T_air + sum_s Q_s u_s (DESIGN 3.3,
superposition), and the unit responses u_s are what the diagnosis re-uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


class NetworkError(ValueError):
    """An inconsistent bar or link definition."""


@dataclass(frozen=True)
class Bar:
    """An axial bar of cells.

    Attributes
    ----------
    name : str
    edges_m : ndarray, shape (n + 1,)   increasing cell edges along x [m]
    area_m2 : ndarray, shape (n,)       conducting cross-section per cell [m2]
    conductivity_W_per_mK : float
    conv_area_m2 : ndarray, shape (n,)  surface exposed to air per cell (sides and faces) [m2]
    h_conv_W_per_m2K : ndarray, shape (n,)  convection coefficient per cell
    h_rad_W_per_m2K : ndarray, shape (n,)   linearised radiation coefficient per cell
    """

    name: str
    edges_m: np.ndarray
    area_m2: np.ndarray
    conductivity_W_per_mK: float
    conv_area_m2: np.ndarray
    h_conv_W_per_m2K: np.ndarray
    h_rad_W_per_m2K: np.ndarray

    @property
    def n(self) -> int:
        return len(self.edges_m) - 1

    @property
    def centres_m(self) -> np.ndarray:
        return 0.5 * (self.edges_m[1:] + self.edges_m[:-1])

    @property
    def lengths_m(self) -> np.ndarray:
        return np.diff(self.edges_m)


@dataclass(frozen=True)
class Link:
    """Conductance per unit length ``g_W_per_mK`` between two bars over [x0, x1] [m]."""

    a: str
    b: str
    g_W_per_mK: float
    x0_m: float
    x1_m: float


@dataclass(frozen=True)
class EndLink:
    """A lumped conductance ``G_W_per_K`` between the cells of two bars nearest to ``x_m``."""

    a: str
    b: str
    G_W_per_K: float
    x_m: float


@dataclass(frozen=True)
class Network:
    bars: tuple[Bar, ...]
    links: tuple[Link, ...] = ()
    end_links: tuple[EndLink, ...] = ()
    offsets: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        off, k = {}, 0
        for b in self.bars:
            if b.n < 1 or np.any(np.diff(b.edges_m) <= 0):
                raise NetworkError(f"bar {b.name!r}: edges must increase, got {b.edges_m[:5]}...")
            off[b.name] = (k, k + b.n)
            k += b.n
        self.offsets.update(off)

    @property
    def size(self) -> int:
        return sum(b.n for b in self.bars)

    def bar(self, name: str) -> Bar:
        for b in self.bars:
            if b.name == name:
                return b
        raise KeyError(name)

    def slice(self, name: str) -> slice:
        a, b = self.offsets[name]
        return slice(a, b)


def overlap_m(edges_a: np.ndarray, edges_b: np.ndarray) -> np.ndarray:
    """Overlap lengths of every cell of a with every cell of b, shape (na, nb) [m]."""
    lo = np.maximum(edges_a[:-1, None], edges_b[None, :-1])
    hi = np.minimum(edges_a[1:, None], edges_b[None, 1:])
    return np.clip(hi - lo, 0.0, None)


def interval_weights(edges_m: np.ndarray, x0_m: float, x1_m: float) -> np.ndarray:
    """Fraction of [x0, x1] that falls in each cell, shape (n,) (sums to 1 when covered)."""
    if x1_m <= x0_m:
        raise NetworkError(f"interval [{x0_m}, {x1_m}] m is empty")
    w = overlap_m(edges_m, np.array([x0_m, x1_m]))[:, 0]
    return w / (x1_m - x0_m)


def conductance_matrix(net: Network, convection_factor: float = 1.0) -> tuple[sp.csc_matrix, np.ndarray]:
    """The system matrix K (W/K) and the conductance to air per cell, shape (N,) [W/K]."""
    rows, cols, vals = [], [], []
    to_air = np.zeros(net.size)
    for b in net.bars:
        a0, _ = net.offsets[b.name]
        # series half-cell resistances between neighbours (lumped linear elements, eq. 4.14)
        r = b.lengths_m / (2.0 * b.conductivity_W_per_mK * b.area_m2)
        g = 1.0 / (r[:-1] + r[1:])
        i = np.arange(a0, a0 + b.n - 1)
        rows.append(np.concatenate([i, i + 1, i, i + 1]))
        cols.append(np.concatenate([i, i + 1, i + 1, i]))
        vals.append(np.concatenate([g, g, -g, -g]))
        to_air[a0 : a0 + b.n] = (convection_factor * b.h_conv_W_per_m2K + b.h_rad_W_per_m2K) * b.conv_area_m2
    for lk in net.links:
        A, B = net.bar(lk.a), net.bar(lk.b)
        ov = overlap_m(np.clip(A.edges_m, lk.x0_m, lk.x1_m), np.clip(B.edges_m, lk.x0_m, lk.x1_m))
        ia, ib = np.nonzero(ov > 0)
        g = lk.g_W_per_mK * ov[ia, ib]
        ia = ia + net.offsets[lk.a][0]
        ib = ib + net.offsets[lk.b][0]
        rows.append(np.concatenate([ia, ib, ia, ib]))
        cols.append(np.concatenate([ia, ib, ib, ia]))
        vals.append(np.concatenate([g, g, -g, -g]))
    scalar_rows, scalar_cols, scalar_vals = [], [], []
    for el in net.end_links:
        A, B = net.bar(el.a), net.bar(el.b)
        ia = net.offsets[el.a][0] + int(np.argmin(np.abs(A.centres_m - el.x_m)))
        ib = net.offsets[el.b][0] + int(np.argmin(np.abs(B.centres_m - el.x_m)))
        scalar_rows += [ia, ib, ia, ib]
        scalar_cols += [ia, ib, ib, ia]
        scalar_vals += [el.G_W_per_K, el.G_W_per_K, -el.G_W_per_K, -el.G_W_per_K]
    rows.append(np.asarray(scalar_rows, dtype=int))
    cols.append(np.asarray(scalar_cols, dtype=int))
    vals.append(np.asarray(scalar_vals, dtype=float))
    n = net.size
    K = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsc()
    K = K + sp.diags(to_air)
    return K.tocsc(), to_air


@dataclass(frozen=True)
class UnitResponses:
    """theta per watt of each named source, shape (N, n_sources) [K/W], and the air conductances."""

    names: tuple[str, ...]
    theta_K_per_W: np.ndarray
    to_air_W_per_K: np.ndarray
    residual: float

    def field(self, sources_W: dict[str, float], ambient_C: float) -> np.ndarray:
        """T = T_air + sum_s Q_s u_s, shape (N,) [C] (superposition, DESIGN 3.3)."""
        q = np.array([sources_W.get(n, 0.0) for n in self.names])
        unknown = set(sources_W) - set(self.names)
        if unknown:
            raise NetworkError(f"sources {sorted(unknown)} unknown; allowed {list(self.names)}")
        return ambient_C + self.theta_K_per_W @ q


def unit_responses(net: Network, loads: dict[str, np.ndarray], convection_factor: float = 1.0) -> UnitResponses:
    """Solve K u_s = b_s for every unit source distribution ``loads[name]`` (shape (N,), sums to 1).

    Returns the responses with the largest relative residual ||K u - b|| / ||b||.
    """
    K, to_air = conductance_matrix(net, convection_factor)
    names = tuple(loads)
    B = np.column_stack([loads[n] for n in names])
    lu = spla.splu(K)
    U = lu.solve(B)
    res = np.linalg.norm(K @ U - B, axis=0) / np.maximum(np.linalg.norm(B, axis=0), 1e-300)
    return UnitResponses(names, U, to_air, float(res.max()))
