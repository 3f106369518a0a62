"""Steady 1D heat conduction on coupled bars (reference section 4.3, eqs. 4.4-4.17).

Each bar carries linear two-node elements along x.  Per element (length L, section A, conductivity
k, exposed perimeter P, heat-transfer coefficient h):

    [K] = k A / L [[1, -1], [-1, 1]]                        (eq. 4.14)
    [H] = h P L / 6 [[2, 1], [1, 2]],  {R_H} = h P L T_air / 2 [1, 1]   (eqs. 4.15, 4.16)
    {R_Q} = q' L / 2 [1, 1] for a line source q' [W/m]      (eq. 4.17)

Point faces (end faces, shoulders) add h A at one node.  A thermal connection between two bars
(nut bore to screw, reference section 4.1 "thermal connections") with conductance G' [W/(m K)] per
unit length couples coincident nodes with the consistent matrix G' L / 6 [[2, 1], [1, 2]] in the
pattern [[+, -], [-, +]], so the heat leaving one bar arrives in the other.  Bonded bar ends share
one unknown.  h may depend on temperature (free convection, radiation): a fixed point on h.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import BeamInputError

log = logging.getLogger(__name__)
TOL_X = 1e-9


@dataclass(frozen=True)
class Bar:
    """A conducting bar: nodes x_m (n,), element sections area_m2 (n-1,), conductivity [W/(m K)]."""

    name: str
    x_m: np.ndarray
    area_m2: np.ndarray
    k_W_per_mK: float


@dataclass(frozen=True)
class Face:
    """A convecting surface of a bar.

    ``kind = "lateral"``: elements where ``perimeter_m`` (n-1,) > 0 lose h P (T - T_air) per metre;
    ``kind = "point"``: node ``node`` loses h area_m2 (T - T_air).
    ``h`` is a float [W/(m2 K)] or a callable h(T_mean_C) -> float evaluated at the face's
    area-mean temperature; ``emissivity`` adds local linearised radiation (callable
    ``h_rad(T_C) -> h`` given to :func:`solve_network`).
    """

    name: str
    bar: str
    kind: str
    h: object
    perimeter_m: np.ndarray | None = None
    node: int | None = None
    area_m2: float = 0.0
    emissivity: float = 0.0


@dataclass(frozen=True)
class Link:
    """Thermal connection between bars ``a`` and ``b`` over x in [x0, x1] (G' [W/(m K)]), or a
    bonded node pair (``bonded=True``, x0 is the shared position) or a point conductance G [W/K]."""

    a: str
    b: str
    x0_m: float
    x1_m: float = float("nan")
    G_per_m: float = 0.0
    G_point: float = 0.0
    bonded: bool = False


@dataclass(frozen=True)
class LineSource:
    """``power_W`` spread uniformly per unit length over x in [x0, x1] of ``bar``."""

    name: str
    bar: str
    x0_m: float
    x1_m: float
    power_W: float


@dataclass(frozen=True)
class PointSource:
    """``power_W`` into the node of ``bar`` at ``x_m``."""

    name: str
    bar: str
    x_m: float
    power_W: float


@dataclass(frozen=True)
class NetworkResult:
    """Outcome of a 1D thermal solve.

    Attributes
    ----------
    converged : bool (fixed point on h within tolerance)
    iterations : int
    change_K : float, last fixed-point change (max nodal)
    T_C : dict bar -> ndarray (n_i,) nodal temperatures
    x_m : dict bar -> ndarray (n_i,)
    sources_W : dict name -> W
    losses_W : dict face name -> W (convection + radiation to the air)
    relative_mismatch : float, |in - out| / in
    """

    converged: bool
    iterations: int
    change_K: float
    T_C: dict
    x_m: dict
    sources_W: dict = field(default_factory=dict)
    losses_W: dict = field(default_factory=dict)
    relative_mismatch: float = float("nan")


def _lumped_pair(L, g):
    """Consistent 2x2 coupling blocks g L / 6 [[2, 1], [1, 2]] as (diag, off) per element."""
    return g * L / 3.0, g * L / 6.0


def solve_network(bars, faces=(), links=(), sources=(), T_air_C=20.0, h_rad=None, tol_K=1e-6, max_iterations=30) -> NetworkResult:
    """Assemble and solve; iterate h(T) to a fixed point.  See the module docstring."""
    bars = list(bars)
    names = [b.name for b in bars]
    if len(set(names)) != len(names):
        raise BeamInputError(f"bars: duplicate names {names}")
    off, n_nodes = {}, 0
    for b in bars:
        if len(b.area_m2) != len(b.x_m) - 1 or np.any(np.diff(b.x_m) <= 0):
            raise BeamInputError(f"bar {b.name!r}: x_m must ascend and area_m2 have one value per element")
        off[b.name] = n_nodes
        n_nodes += len(b.x_m)
    by = {b.name: b for b in bars}

    def node_at(bar, x):
        i = int(np.argmin(np.abs(by[bar].x_m - x)))
        if abs(by[bar].x_m[i] - x) > TOL_X:
            raise BeamInputError(f"bar {bar!r}: x = {x!r} m is not a node")
        return off[bar] + i

    def nodes_at(bar, xs):
        x = by[bar].x_m
        i = np.clip(np.searchsorted(x, xs - TOL_X), 0, len(x) - 1)
        if np.any(np.abs(x[i] - xs) > TOL_X):
            raise BeamInputError(f"link to bar {bar!r}: positions {xs[np.abs(x[i] - xs) > TOL_X]} m are not its nodes")
        return off[bar] + i

    owner = np.arange(n_nodes)
    for lk in links:
        if lk.bonded:
            i, j = node_at(lk.a, lk.x0_m), node_at(lk.b, lk.x0_m)
            owner[owner == owner[j]] = owner[i]
    roots, dof = np.unique(owner, return_inverse=True)
    n = len(roots)

    rows, cols, vals = [], [], []

    def add_pairs(i, j, d, o):
        """Add symmetric 2x2 blocks [[d, o], [o, d]] on node pairs (i, j) (arrays)."""
        rows.extend([dof[i], dof[j], dof[i], dof[j]])
        cols.extend([dof[i], dof[j], dof[j], dof[i]])
        vals.extend([d, d, o, o])

    def add_block(p0, p1, q0, q1, d, o):
        """Add [[d, o], [o, d]] with rows (p0, p1) and columns (q0, q1)."""
        rows.extend([dof[p0], dof[p1], dof[p0], dof[p1]])
        cols.extend([dof[q0], dof[q1], dof[q1], dof[q0]])
        vals.extend([d, d, o, o])

    for b in bars:
        i = off[b.name] + np.arange(len(b.x_m) - 1)
        g = b.k_W_per_mK * b.area_m2 / np.diff(b.x_m)
        add_pairs(i, i + 1, g, -g)
    for lk in links:
        if lk.bonded:
            continue
        if lk.G_point > 0:
            i, j = np.array([node_at(lk.a, lk.x0_m)]), np.array([node_at(lk.b, lk.x0_m)])
            add_pairs(i, j, np.array([lk.G_point]), np.array([-lk.G_point]))
            continue
        xa = by[lk.a].x_m
        sel = np.flatnonzero((xa[:-1] >= lk.x0_m - TOL_X) & (xa[1:] <= lk.x1_m + TOL_X))
        ia = off[lk.a] + sel
        ib, jb = nodes_at(lk.b, xa[sel]), nodes_at(lk.b, xa[sel + 1])
        L = np.diff(xa)[sel]
        d, o = _lumped_pair(L, lk.G_per_m)
        # energy of G' (T_a - T_b)^2 / 2 with T_a - T_b linear on the element: +M on a-a and b-b,
        # -M on a-b and b-a, M = G' L / 6 [[2, 1], [1, 2]]
        add_pairs(ia, ia + 1, d, o)
        add_pairs(ib, jb, d, o)
        add_block(ia, ia + 1, ib, jb, -d, -o)
        add_block(ib, jb, ia, ia + 1, -d, -o)
    K_cond = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))

    R_src = np.zeros(n)
    src_W = {}
    for s in sources:
        if isinstance(s, PointSource):
            R_src[dof[node_at(s.bar, s.x_m)]] += s.power_W
            src_W[s.name] = src_W.get(s.name, 0.0) + float(s.power_W)
            continue
        x = by[s.bar].x_m
        sel = np.flatnonzero((x[:-1] >= s.x0_m - TOL_X) & (x[1:] <= s.x1_m + TOL_X))
        if s.power_W != 0 and sel.size == 0:
            raise BeamInputError(f"source {s.name!r}: range {s.x0_m}..{s.x1_m} m holds no element of {s.bar!r}")
        L = np.diff(x)[sel]
        q = s.power_W / L.sum() if sel.size else 0.0
        np.add.at(R_src, dof[off[s.bar] + sel], 0.5 * q * L)
        np.add.at(R_src, dof[off[s.bar] + sel + 1], 0.5 * q * L)
        src_W[s.name] = src_W.get(s.name, 0.0) + float(s.power_W)

    # faces: element/node sets once
    fgeo = []
    for f in faces:
        if f.kind == "lateral":
            b = by[f.bar]
            sel = np.flatnonzero(f.perimeter_m > 0)
            i = off[f.bar] + sel
            L = np.diff(b.x_m)[sel]
            fgeo.append((f, i, L, f.perimeter_m[sel]))
        elif f.kind == "point":
            fgeo.append((f, np.array([off[f.bar] + f.node]), None, None))
        else:
            raise BeamInputError(f"face {f.name!r}: kind {f.kind!r}; allowed: 'lateral', 'point'")

    T = np.full(n, float(T_air_C))
    change, it, converged = np.inf, 0, False
    for it in range(1, max_iterations + 1):
        rows, cols, vals, R = [], [], [], R_src.copy()
        per_face = []
        for f, i, L, P in fgeo:
            if f.kind == "lateral":
                Te = 0.5 * (T[dof[i]] + T[dof[i + 1]])
                area = P * L
                Tm = float(np.sum(Te * area) / np.sum(area))
                h = (f.h(Tm) if callable(f.h) else float(f.h)) * np.ones_like(Te)
                if f.emissivity > 0 and h_rad is not None:
                    h = h + f.emissivity * h_rad(Te)
                d, o = _lumped_pair(L, h * P)
                add_pairs(i, i + 1, d, o)
                np.add.at(R, dof[i], 0.5 * h * P * L * T_air_C)
                np.add.at(R, dof[i + 1], 0.5 * h * P * L * T_air_C)
                per_face.append((f, i, h * P * L))
            else:
                Tn = T[dof[i]]
                h = (f.h(float(Tn[0])) if callable(f.h) else float(f.h))
                if f.emissivity > 0 and h_rad is not None:
                    h = h + f.emissivity * float(h_rad(Tn)[0])
                g = np.array([h * f.area_m2])
                rows.append(dof[i]), cols.append(dof[i]), vals.append(g)
                R[dof[i]] += g * T_air_C
                per_face.append((f, i, g))
        H = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)) if vals else sp.csr_matrix((n, n))
        A = (K_cond + H).tocsc()
        T_new = spla.spsolve(A, R)
        change = float(np.max(np.abs(T_new - T)))
        T = T_new
        if change <= tol_K:
            converged = True
            break

    losses = {}
    for f, i, w in per_face:
        if f.kind == "lateral":
            # integral of h P (T - T_air) over linear T: h P L (T_i + T_j) / 2 - h P L T_air
            loss = float(np.sum(0.5 * w * (T[dof[i]] + T[dof[i + 1]] - 2 * T_air_C)))
        else:
            loss = float(np.sum(w * (T[dof[i]] - T_air_C)))
        losses[f.name] = losses.get(f.name, 0.0) + loss
    q_in = sum(src_W.values())
    q_out = sum(losses.values())
    mismatch = abs(q_in - q_out) / q_in if q_in > 0 else abs(q_out)
    T_nodes = T[dof]
    return NetworkResult(
        converged, it, change,
        {b.name: T_nodes[off[b.name] : off[b.name] + len(b.x_m)] for b in bars},
        {b.name: b.x_m for b in bars}, src_W, losses, mismatch,
    )
