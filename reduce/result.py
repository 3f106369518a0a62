"""The reduced temperatures: per component and beam node, the statistics of its plane section."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ReductionError

#: columns of the per-row statistics, in CSV order after component and node (SI names)
STAT_FIELDS = ("x_m", "T_mean_C", "area_m2", "T_min_C", "T_max_C", "T_std_K")


def _frozen(a, dtype) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ComponentSections:
    """The sections of one component at its beam nodes (arrays of shape (n,), read-only).

    Attributes
    ----------
    name : str
        component name.
    node : ndarray of int
        node index along the component, 0..n-1.
    x_m : ndarray
        node positions [m].
    T_mean_C : ndarray
        area-weighted mean temperature of the section [degC].
    area_m2 : ndarray
        section area [m^2].
    T_min_C, T_max_C : ndarray
        extremes of the temperature on the section [degC].
    T_std_K : ndarray
        area-weighted standard deviation of the temperature on the section [K]: zero only for a
        field uniform over the section (it counts radial as well as circumferential variation, the
        spread a beam node's single temperature cannot carry).
    """

    name: str
    node: np.ndarray
    x_m: np.ndarray
    T_mean_C: np.ndarray
    area_m2: np.ndarray
    T_min_C: np.ndarray
    T_max_C: np.ndarray
    T_std_K: np.ndarray

    def __len__(self) -> int:
        return int(self.x_m.size)


@dataclass(frozen=True, eq=False)
class ReducedTemperatures:
    """Section statistics for all components, one row per (component, beam node).

    Rows are grouped by component in the order of ``components`` and sorted by x inside each.

    Attributes
    ----------
    components : tuple of str
        component names.
    component_index : ndarray of int, shape (R,)
        index into ``components`` of each row.
    node : ndarray of int, shape (R,)
        node index within its component.
    x_m, T_mean_C, area_m2, T_min_C, T_max_C, T_std_K : ndarray, shape (R,)
        see :class:`ComponentSections`.
    """

    components: tuple[str, ...]
    component_index: np.ndarray
    node: np.ndarray
    x_m: np.ndarray
    T_mean_C: np.ndarray
    area_m2: np.ndarray
    T_min_C: np.ndarray
    T_max_C: np.ndarray
    T_std_K: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "components", tuple(self.components))
        n = np.asarray(self.x_m).shape
        for name in ("component_index", "node"):
            object.__setattr__(self, name, _frozen(getattr(self, name), np.intp))
        for name in STAT_FIELDS:
            object.__setattr__(self, name, _frozen(getattr(self, name), np.float64))
        for name in ("component_index", "node") + STAT_FIELDS:
            if getattr(self, name).shape != n or len(n) != 1:
                got = getattr(self, name).shape
                raise ReductionError(f"ReducedTemperatures.{name} must have shape {n} like x_m; got {got}")

    def __len__(self) -> int:
        return int(self.x_m.size)

    def component(self, name: str) -> ComponentSections:
        """The rows of component ``name``.

        Raises
        ------
        ReductionError
            ``name`` is not one of ``components``.
        """
        if name not in self.components:
            raise ReductionError(f"component {name!r} is not among the reduced components {list(self.components)}")
        rows = self.component_index == self.components.index(name)
        return ComponentSections(name, self.node[rows], *(getattr(self, f)[rows] for f in STAT_FIELDS))

    def to_csv(self, path) -> None:
        """Write ``reduced_temperatures.csv`` (component, node, x_mm, T_mean_C, area_mm2, T_min_C,
        T_max_C, T_std_K), floats with round-trip precision."""
        from .io import write_csv

        write_csv(self, path)

    def write_vtu(self, path) -> None:
        """Write the beam as a VTK unstructured grid (see :func:`reduce.io.write_vtu`)."""
        from .io import write_vtu

        write_vtu(self, path)
