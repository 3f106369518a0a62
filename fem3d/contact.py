"""Thermal contact conductance between two faces whose meshes match node for node.

A conductance h_c [W/(m2 K)] acts per unit area of the outer face of the pair (docs/physics.md, heat loss): the
flux leaving the outer face is q = h_c (T_outer - T_inner), and the same heat enters the inner face
(Incropera, *Fundamentals of Heat and Mass Transfer*, sec. 3.1.4, contact resistance
R''_tc = 1 / h_c).  With M the outer face's P1 mass matrix (scikit-fem, :class:`~fem3d.assembly.FaceFE`)
and J = I - P the jump operator, (P theta)_o = theta of the inner partner of outer node o (zero on
every other node), the weak form of int_outer h_c (T_o - T_i)(v_o - v_i) dA is

    C = h_c J^T M J  =  h_c [ M  -M P ; -P^T M  P^T M P ]   (blocks over outer and inner nodes).

``C @ 1 = 0`` and ``1^T C = 0`` (J 1 = 0 on the face), so the heat that leaves one face enters the
other exactly: the coupling conserves energy to the precision of the linear solve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ballscrew.errors import InputError

from .assembly import MeshFE, mesh_fe
from .tetmesh import Interface, TetMesh


class InterfaceError(InputError):
    """An interface whose node correspondence does not cover its outer face."""


@dataclass(frozen=True)
class InterfaceFE:
    """Assembled pieces of one interface: ``unit`` = J^T M J at h_c = 1 [m2], ``jump`` = J (N, N)."""

    unit: sp.csr_matrix
    jump: sp.csr_matrix
    outer_integrals: sp.csr_matrix


def jump_operator(fe: MeshFE, interface: Interface) -> sp.csr_matrix:
    """J = I - P, P[o, partner(o)] = 1 for the interface's node pairs; shape (N, N).

    Raises
    ------
    InterfaceError
        if a node of an outer-face triangle has no partner in the interface's node correspondence.
    """
    outer = np.asarray(interface.outer_nodes)
    inner = np.asarray(interface.inner_nodes)
    paired = np.zeros(fe.n_nodes, dtype=bool)
    paired[outer] = True
    face_nodes = np.unique(fe.role_triangles[interface.outer_role])
    if not np.all(paired[face_nodes]):
        raise InterfaceError(
            f"interface {interface.outer_role!r} -> {interface.inner_role!r}: "
            f"{int(np.sum(~paired[face_nodes]))} facet nodes have no partner; allowed: a complete node correspondence"
        )
    n = fe.n_nodes
    P = sp.csr_matrix((np.ones(outer.shape[0]), (outer, inner)), shape=(n, n))
    return (sp.identity(n, format="csr") - P).tocsr()


def interface_fe(mesh: TetMesh, interface: Interface) -> InterfaceFE:
    """The :class:`InterfaceFE` of ``interface`` on ``mesh`` (assembled once per mesh)."""
    fe = mesh_fe(mesh)

    def build() -> InterfaceFE:
        face = fe.faces([interface.outer_role])[interface.outer_role]
        J = jump_operator(fe, interface)
        return InterfaceFE(unit=(J.T @ face.mass @ J).tocsr(), jump=J, outer_integrals=face.integrals)

    return fe.memo(("interface", interface.outer_role, interface.inner_role), build)


def contact_matrix(mesh: TetMesh, interface: Interface, h_c_W_per_m2K: float) -> sp.csr_matrix:
    """Conductance matrix of one interface; shape (N, N) [W/K], symmetric, columns sum to zero."""
    return h_c_W_per_m2K * interface_fe(mesh, interface).unit


def contact_heat_W(mesh: TetMesh, interface: Interface, h_c_W_per_m2K: float, T_C: np.ndarray) -> float:
    """Heat [W] through the interface from the outer to the inner face: int h_c (T_o - T_i) dA_outer."""
    pair = interface_fe(mesh, interface)
    return float(h_c_W_per_m2K * np.sum(pair.outer_integrals @ (pair.jump @ T_C)))
