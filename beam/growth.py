"""Free thermal growth of the screw and the table's thermal position error (issue 12).

The screw is held axially at the fixed bearing (x = 0, the beam's held node; a spring when
``beam.fixed_bearing_stiffness_N_per_um`` is set) and free at the floating bearing, so a
temperature field alone lengthens it without an axial reaction: its axial displacement relative
to the fixed bearing is the integral of the thermal strain,

    u_s(x) = int_0^x alpha dT(x') dx'        (thermal strain alpha dT, reference eq. 4.18 per E A)

summed element by element with :meth:`beam.system.BeamSystem.thermal_strain` (exact for dT linear
on each element).  The table's thermal position error adds what the ball contacts and the nut do
between the screw's groove and the table: the beam model's displacement of nut 1 at its load
point (the flange face bolted to the table, :func:`beam.layout.load_point_mm`) under the
temperature field at zero external load, relative to the cold preloaded state
(:func:`table_error_um`).  Positive: towards +x, away from the fixed bearing.
"""

from __future__ import annotations

import numpy as np

from .layout import BeamLayout
from .result import BeamResult
from .system import BeamSystem


def component_growth_m(system: BeamSystem, dT_nodes_K: np.ndarray, component: str = "screw") -> np.ndarray:
    """Free thermal growth of ``component`` from its first node [m], shape (n_i,).

    u_0 = 0 and u_{i+1} = u_i + alpha dT_e L_e.  For the screw the first node is the fixed
    bearing's, so this is the screw's growth relative to the fixed bearing.  Rigid bodies
    (``beam.bodies = "rigid"``) do not grow.
    """
    x = system.layout.nodes_x_m[component]
    if system.rigid:
        return np.zeros(len(x))
    sel = system.elem_component == component
    strain = system.thermal_strain(np.asarray(dT_nodes_K, dtype=float))[sel]
    return np.concatenate([[0.0], np.cumsum(strain * np.diff(x))])


def table_error_um(result: BeamResult, lay: BeamLayout, step: int = 0) -> float:
    """Displacement of nut 1 at the table's load point at load step ``step`` [um], relative to the
    isothermal preloaded reference state (positive towards +x); the thermal position error when
    the step's external load is 0 N."""
    x = np.asarray(result.node_x_mm["nut1"]) * 1e-3
    return float(np.interp(lay.load_x_m, x, np.asarray(result.node_displacement_um["nut1"][step])))
