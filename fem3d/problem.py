"""The steady thermal problem as frozen data: conductivities, faces, contacts, named sources.

A :class:`ThermalProblem` says everything the solver needs besides the mesh.  The effects the gap
diagnosis fits (DESIGN 5) are plain fields, each one ``dataclasses.replace`` away:

=========================  ===========================================================
``heat_partition_nut``      nut share Q_n / Q_ns of the friction heat (eq. 3.4)
``nut_screw_conductance_factor``  factor on every nut-screw contact conductance
``convection_factor``       factor on every convection coefficient (not on radiation)
``table_heat_W``            extra heat into nut 1 through the table (on ``table_heat_role``)
``bearing_heat_W``          extra bearing heat, shared equally by the support bearings
``ambient_offset_K``        true air temperature minus ``ambient_C``
=========================  ===========================================================
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from ballscrew.errors import InputError
from ballscrew.physics import friction as _src

from .tetmesh import TetMesh

#: correlation groups of :func:`ballscrew.physics.convection.h_for_role`
GROUPS = ("screw", "nuts", "other", "resting")


class ThermalProblemError(InputError):
    """A thermal-problem field outside what the solver allows."""


def _check_finite(name: str, value: float, *, ge: float | None = None, le: float | None = None) -> None:
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    ok = ok and (ge is None or value >= ge) and (le is None or value <= le)
    if not ok:
        lo = "-inf" if ge is None else ge
        hi = "inf" if le is None else le
        raise ThermalProblemError(f"{name}: {value!r}; allowed: a finite number in [{lo}, {hi}]")


@dataclass(frozen=True)
class Face:
    """A face role that loses heat to the air by convection and (linearised) radiation.

    Either ``h_W_per_m2K`` is fixed, or ``group`` and ``diameter_m`` select the correlation of
    :func:`ballscrew.physics.convection.h_for_role` (needs ``ThermalProblem.spec``), evaluated at the face's
    area-mean temperature (the correlations give mean Nusselt numbers of the whole body).
    Radiation (emissivity > 0) is local: h_r per triangle at its own temperature.
    """

    role: str
    h_W_per_m2K: float | None = None
    group: str | None = None
    diameter_m: float | None = None
    emissivity: float = 0.0

    def __post_init__(self):
        if self.h_W_per_m2K is None:
            if self.group not in GROUPS:
                raise ThermalProblemError(
                    f"face {self.role!r}: group {self.group!r}; allowed: {list(GROUPS)} when no fixed h is given"
                )
            _check_finite(f"face {self.role!r}: diameter_m", self.diameter_m if self.diameter_m else -1.0, ge=1e-9)
        else:
            _check_finite(f"face {self.role!r}: h_W_per_m2K", self.h_W_per_m2K, ge=0.0)
        _check_finite(f"face {self.role!r}: emissivity", self.emissivity, ge=0.0, le=1.0)


@dataclass(frozen=True)
class Source:
    """A named heat source of total power ``power_W``: uniform flux on ``role`` or uniform
    generation in ``part`` (exactly one of them)."""

    name: str
    power_W: float
    role: str | None = None
    part: str | None = None

    def __post_init__(self):
        if (self.role is None) == (self.part is None):
            raise ThermalProblemError(
                f"source {self.name!r}: role={self.role!r}, part={self.part!r}; allowed: exactly one of them"
            )
        _check_finite(f"source {self.name!r}: power_W", self.power_W, ge=0.0)


@dataclass(frozen=True)
class ContactPair:
    """A contact conductance [W/(m2 K), per unit area of the outer face] between the two roles of a
    node-matching :class:`~fem3d.tetmesh.Interface`.  ``kind`` ``"nut_screw"`` is scaled by
    ``ThermalProblem.nut_screw_conductance_factor``."""

    outer_role: str
    inner_role: str
    conductance_W_per_m2K: float
    kind: str = "other"

    def __post_init__(self):
        _check_finite(f"contact {self.outer_role!r}: conductance_W_per_m2K", self.conductance_W_per_m2K, ge=0.0)


@dataclass(frozen=True)
class FrictionHeat:
    """Friction heat Q_ns of the nut-screw coupling and where it goes (reference eq. 3.4).

    ``nut_raceways`` holds (source name, role, share of Q_n); the shares sum to 1 (proportional
    to the nuts' ball normal loads).  Q_s = (1 - partition) Q_ns goes to ``screw_role``.
    """

    total_W: float
    nut_raceways: tuple[tuple[str, str, float], ...] = (
        ("nut1_raceway", "nut1_bore", 0.5),
        ("nut2_raceway", "nut2_bore", 0.5),
    )
    screw_name: str = "screw_band"
    screw_role: str = "screw_band"

    def __post_init__(self):
        _check_finite("friction.total_W", self.total_W, ge=0.0)
        shares = [s for _, _, s in self.nut_raceways]
        if self.nut_raceways and (min(shares) < 0 or abs(sum(shares) - 1.0) > 1e-12):
            raise ThermalProblemError(f"friction.nut_raceways shares: {shares}; allowed: >= 0, summing to 1")


@dataclass(frozen=True)
class ThermalProblem:
    """Everything of the steady heat problem except the mesh.

    Attributes
    ----------
    conductivity_W_per_mK : mapping part -> k [W/(m K)], one entry per mesh part.
    faces : convective / radiating faces.
    ambient_C : logged air temperature [C].
    sources : fixed named sources (heat pad, spec bearing heat, test sources).
    contacts : contact conductances, each matched to a mesh interface by its roles.
    friction : the nut-screw friction heat, or None.
    spec : the spec, needed only when a face uses a correlation.
    density_kg_per_m3, specific_heat_J_per_kgK : mapping part -> rho, c; only the capacity matrix
        of the transient form needs them (:func:`fem3d.thermal.capacity_matrix`).
    max_iterations, tolerance_K : the fixed point of h(T_s) stops when the largest nodal change is
        below ``tolerance_K``.
    linear_rtol : relative residual of each preconditioned CG solve.
    """

    conductivity_W_per_mK: Mapping[str, float]
    faces: tuple[Face, ...]
    ambient_C: float
    sources: tuple[Source, ...] = ()
    contacts: tuple[ContactPair, ...] = ()
    friction: FrictionHeat | None = None
    heat_partition_nut: float = 0.5
    nut_screw_conductance_factor: float = 1.0
    convection_factor: float = 1.0
    table_heat_W: float = 0.0
    table_heat_role: str | None = None
    bearing_heat_W: float = 0.0
    bearing_roles: tuple[str, str] | None = None
    ambient_offset_K: float = 0.0
    spec: object | None = field(default=None, repr=False, compare=False)
    density_kg_per_m3: Mapping[str, float] = field(default_factory=dict)
    specific_heat_J_per_kgK: Mapping[str, float] = field(default_factory=dict)
    max_iterations: int = 30
    tolerance_K: float = 1e-6
    linear_rtol: float = 1e-9

    def __post_init__(self):
        for part, k in self.conductivity_W_per_mK.items():
            _check_finite(f"conductivity_W_per_mK[{part!r}]", k, ge=1e-12)
        for name in ("density_kg_per_m3", "specific_heat_J_per_kgK"):
            for part, v in getattr(self, name).items():
                _check_finite(f"{name}[{part!r}]", v, ge=1e-12)
        _check_finite("ambient_C", self.ambient_C, ge=-273.15)
        _check_finite("heat_partition_nut", self.heat_partition_nut, ge=0.0, le=1.0)
        _check_finite("nut_screw_conductance_factor", self.nut_screw_conductance_factor, ge=0.0)
        _check_finite("convection_factor", self.convection_factor, ge=0.0)
        _check_finite("table_heat_W", self.table_heat_W, ge=0.0)
        _check_finite("bearing_heat_W", self.bearing_heat_W, ge=0.0)
        _check_finite("ambient_offset_K", self.ambient_offset_K, ge=-100.0, le=100.0)
        _check_finite("tolerance_K", self.tolerance_K, ge=1e-14)
        _check_finite("linear_rtol", self.linear_rtol, ge=1e-16, le=1e-3)
        if not isinstance(self.max_iterations, int) or self.max_iterations < 1:
            raise ThermalProblemError(f"max_iterations: {self.max_iterations!r}; allowed: an integer >= 1")
        if self.table_heat_W > 0 and self.table_heat_role is None:
            raise ThermalProblemError("table_heat_W > 0 needs table_heat_role; allowed: a face role of nut 1")
        if self.bearing_heat_W > 0 and self.bearing_roles is None:
            raise ThermalProblemError("bearing_heat_W > 0 needs bearing_roles; allowed: two face roles")
        if any(f.h_W_per_m2K is None for f in self.faces) and self.spec is None:
            raise ThermalProblemError("faces use correlations but spec is None; allowed: a spec, or fixed h")

    @property
    def air_C(self) -> float:
        """True air temperature: ambient_C + ambient_offset_K."""
        return self.ambient_C + self.ambient_offset_K

    @property
    def h_fixed(self) -> bool:
        """True when no coefficient depends on temperature (fixed h, no radiation)."""
        return all(f.h_W_per_m2K is not None and f.emissivity == 0.0 for f in self.faces)

    def named_sources(self) -> tuple[Source, ...]:
        """All sources with their powers, merged by name (zero-power ones kept for unit responses)."""
        out: dict[str, Source] = {}

        def add(s: Source) -> None:
            if s.name in out:
                old = out[s.name]
                if (old.role, old.part) != (s.role, s.part):
                    raise ThermalProblemError(
                        f"source {s.name!r}: on {s.role or s.part!r} and on {old.role or old.part!r}; "
                        "allowed: one place per name"
                    )
                s = dataclasses.replace(old, power_W=old.power_W + s.power_W)
            out[s.name] = s

        for s in self.sources:
            add(s)
        if self.friction is not None:
            Qn = self.heat_partition_nut * self.friction.total_W
            for name, role, share in self.friction.nut_raceways:
                add(Source(name, Qn * share, role=role))
            add(Source(self.friction.screw_name, self.friction.total_W - Qn, role=self.friction.screw_role))
        if self.table_heat_role is not None:
            add(Source("table_heat", self.table_heat_W, role=self.table_heat_role))
        if self.bearing_roles is not None:
            present = [
                (n, r) for n, r in zip(("bearing_fixed", "bearing_floating"), self.bearing_roles) if r is not None
            ]
            for name, role in present:
                add(Source(name, self.bearing_heat_W / len(present), role=role))
        return tuple(out.values())


# --------------------------------------------------------------------------------- from a spec
def _first_role(mesh: TetMesh, *roles: str) -> str | None:
    return next((r for r in roles if r in mesh.facets), None)


def _face_for_part(spec, part: str, role: str) -> Face:
    """Convection group, characteristic length and emissivity of ``{part}_air`` (DESIGN 3.3)."""
    if part == "screw":
        group, d_mm = "screw", spec.screw.outer_diameter_mm
    elif part in ("nut1", "nut2"):
        group, d_mm = "nuts", getattr(spec, part).outer_diameter_mm
    elif part == "spacer":
        group, d_mm = "other", spec.spacer.outer_diameter_mm
    elif part == "table":
        # free convection of the block, its height as the length scale (assumed)
        group, d_mm = "other", spec.table.top_z_mm - spec.table.bottom_z_mm
    elif part in ("bearing_fixed", "bearing_floating"):
        group, d_mm = "resting", getattr(spec, part).outer_diameter_mm
    else:
        raise ThermalProblemError(f"mesh role {role!r}: part {part!r} unknown to the spec; allowed: {list(spec.parts)}")
    setting = getattr(spec.thermal.convection, "other" if group == "resting" else group)
    eps = spec.material_of(part).emissivity if spec.thermal.radiation else 0.0
    if isinstance(setting, float):
        return Face(role, h_W_per_m2K=setting, emissivity=eps)
    return Face(role, group=group, diameter_m=d_mm * 1e-3, emissivity=eps)


def _contact_for(spec, outer: str, inner: str) -> ContactPair:
    th = spec.thermal
    names = outer + " " + inner
    if "bore" in names or "screw_under" in names:
        return ContactPair(outer, inner, th.nut_screw_conductance_W_per_m2K, kind="nut_screw")
    for key, value, kind in (
        ("table", th.nut_table_conductance_W_per_m2K, "nut_table"),
        ("spacer", th.spacer_nut_conductance_W_per_m2K, "spacer_nut"),
        ("bearing", th.bearing_screw_conductance_W_per_m2K, "bearing_screw"),
    ):
        if key in names:
            if value is None:
                raise ThermalProblemError(
                    f"mesh interface {outer!r}/{inner!r}: thermal.{kind}_conductance_W_per_m2K is unset; "
                    "allowed: a conductance > 0 (or a bonded mesh)"
                )
            return ContactPair(outer, inner, value, kind=kind)
    raise ThermalProblemError(f"mesh interface {outer!r}/{inner!r}: no conductance in the spec for this pair")


def problem_from_spec(spec, mesh: TetMesh, ball_normal_load_N: Mapping[str, object] | None = None) -> ThermalProblem:
    """The thermal problem of ``spec`` on ``mesh`` (roles as in :mod:`fem3d.tetmesh`).

    Parameters
    ----------
    spec : spec.Spec
    mesh : TetMesh
        mesh of the spec's assembly (``fem3d.mesh.mesh_spec``).
    ball_normal_load_N : mapping nut -> ball normal loads [N], optional
        from the beam model; None uses the preload state (F_pre / (sin alpha cos phi) per nut).

    Returns
    -------
    ThermalProblem
    """
    conductivity = {p: spec.material_of(p).thermal_conductivity_W_per_mK for p in mesh.part_names}
    density = {p: spec.material_of(p).density_kg_per_m3 for p in mesh.part_names}
    specific_heat = {p: spec.material_of(p).specific_heat_J_per_kgK for p in mesh.part_names}
    faces = tuple(
        _face_for_part(spec, role[: -len("_air")], role) for role in sorted(mesh.facets) if role.endswith("_air")
    )
    if not faces:
        raise ThermalProblemError("mesh: no '{part}_air' face role; allowed: a mesh with convective faces")
    contacts = tuple(_contact_for(spec, i.outer_role, i.inner_role) for i in mesh.interfaces)

    Q_ns, share = _src.friction_heat_W(spec, ball_normal_load_N)
    for role in ("nut1_bore", "nut2_bore", "screw_band"):
        if role not in mesh.facets:
            raise ThermalProblemError(f"mesh: face role {role!r} missing; allowed: a mesh of the spec's assembly")
    friction = FrictionHeat(
        Q_ns,
        nut_raceways=(("nut1_raceway", "nut1_bore", share["nut1"]), ("nut2_raceway", "nut2_bore", share["nut2"])),
    )

    op = spec.operation
    fixed: list[Source] = []
    if "table_top" in mesh.facets:
        fixed.append(Source("heat_pad", op.heat_pad_W, role="table_top"))
    elif op.heat_pad_W > 0:
        raise ThermalProblemError(f"operation.heat_pad_W: {op.heat_pad_W}; allowed: 0 without a table_top face")
    bearing_roles = []
    for name, power in (("bearing_fixed", op.bearing_heat_fixed_W), ("bearing_floating", op.bearing_heat_floating_W)):
        # heat of the bearing enters at its seat: the housing side of the pair if it exists
        role = _first_role(mesh, f"{name}__screw", f"screw__{name}")
        if role is None and power > 0:
            raise ThermalProblemError(
                f"operation.{name.replace('bearing', 'bearing_heat')}_W: {power}; allowed: 0 without a {name} part"
            )
        if role is not None:
            fixed.append(Source(name, power, role=role))
        bearing_roles.append(role)

    return ThermalProblem(
        conductivity_W_per_mK=conductivity,
        faces=faces,
        ambient_C=op.ambient_C,
        sources=tuple(fixed),
        contacts=contacts,
        friction=friction,
        heat_partition_nut=op.heat_partition_nut,
        table_heat_role=_first_role(mesh, "nut1__table", "table__nut1", "nut1_air"),
        bearing_roles=tuple(bearing_roles) if any(bearing_roles) else None,
        spec=spec,
        density_kg_per_m3=density,
        specific_heat_J_per_kgK=specific_heat,
        max_iterations=spec.thermal.max_iterations,
        tolerance_K=spec.thermal.tolerance_K,
    )
