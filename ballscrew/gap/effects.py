"""The catalogue of candidate unmodelled effects (DESIGN 5; the ids are an interface).

Each effect is a model extension with few parameters, physical bounds, the value at which it is
off, and a one-line physical description.  :func:`effect_inputs` turns a set of active effects
into the plain modifiers the forward model applies (:class:`EffectInputs`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ballscrew.errors import InputError


class EffectError(InputError):
    """An unknown effect id, parameter, or a value outside the physical bounds."""


@dataclass(frozen=True)
class Param:
    """One effect parameter: ``name`` with its unit in the name, bounds and off value."""

    name: str
    lower: float
    upper: float
    off: float
    scale: float  # typical magnitude, for the optimiser's variable scaling

    def check(self, effect: str, value: float) -> float:
        v = float(value)
        if not self.lower <= v <= self.upper:
            raise EffectError(f"{effect}.{self.name} = {v}: outside the physical bounds [{self.lower}, {self.upper}]")
        return v


@dataclass(frozen=True)
class Effect:
    id: str
    stage: str  # "thermal" | "structural"
    params: tuple[Param, ...]
    description: str

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def off(self, spec=None) -> dict[str, float]:
        """Parameter values at which the effect is off (``heat_partition``: the spec's share)."""
        if self.id == "heat_partition" and spec is not None:
            return {"nut_share": float(spec.operation.heat_partition_nut)}
        return {p.name: p.off for p in self.params}


CATALOGUE: dict[str, Effect] = {
    e.id: e
    for e in (
        Effect(
            "heat_partition",
            "thermal",
            (Param("nut_share", 0.0, 1.0, 0.5, 0.1),),
            "the nut's share Q_n / Q_ns of the friction heat differs from the spec's (eq. 3.4)",
        ),
        Effect(
            "contact_conductance",
            "thermal",
            (Param("factor", 0.1, 10.0, 1.0, 0.3),),
            "the nut-screw thermal conductance through balls and grease is off by a factor",
        ),
        Effect(
            "convection",
            "thermal",
            (Param("factor", 0.3, 3.0, 1.0, 0.2),),
            "every convection coefficient (screw, nuts, others) is off by a common factor",
        ),
        Effect(
            "table_heat",
            "thermal",
            (Param("power_W", 0.0, 40.0, 0.0, 2.0),),
            "an unmodelled heat flow enters nut 1 through the table and the support structure",
        ),
        Effect(
            "bearing_heat",
            "thermal",
            (Param("power_W", 0.0, 40.0, 0.0, 2.0),),
            "the support bearings at both screw ends each dissipate this much heat",
        ),
        Effect(
            "ambient_offset",
            "thermal",
            (Param("offset_K", -5.0, 5.0, 0.0, 0.5),),
            "the true air temperature differs from the logged ambient by a constant offset",
        ),
        Effect(
            "preload_error",
            "structural",
            (Param("factor", 0.3, 2.0, 1.0, 0.05),),
            "the preload actually set differs from the nominal by a factor",
        ),
        Effect(
            "contact_stiffness",
            "structural",
            (Param("factor", 0.3, 3.0, 1.0, 0.05),),
            "the Hertz contact constant differs (groove conformity, ball count) by a factor",
        ),
        Effect(
            "radial_expansion",
            "structural",
            (Param("factor", 0.0, 5.0, 0.0, 0.3),),
            "radial thermal growth of screw and nuts changes the ball interference",
        ),
        Effect(
            "sensor_offset",
            "structural",
            (Param("offset_um", -50.0, 50.0, 0.0, 0.5),),
            "the displacement reading has a zero offset",
        ),
    )
}

EFFECT_IDS: tuple[str, ...] = tuple(CATALOGUE)
THERMAL_OPERATOR_EFFECTS = ("contact_conductance", "convection")  # change the thermal matrix


def get(effect_id: str) -> Effect:
    try:
        return CATALOGUE[effect_id]
    except KeyError:
        raise EffectError(f"effect {effect_id!r} unknown; allowed: {', '.join(EFFECT_IDS)}") from None


@dataclass(frozen=True)
class EffectInputs:
    """What the active effects change, as plain modifiers of the forward model (off = defaults).

    Thermal: ``nut_share`` (None: the spec's), ``conductance_factor``, ``convection_factor``,
    ``table_heat_W`` (into nut 1), ``bearing_heat_W`` (each bearing), ``ambient_offset_K``.
    Structural: ``preload_factor``, ``contact_factor`` (Hertz constant), ``radial_factor``
    (extra interference per nut), ``sensor_offset_um``.
    """

    nut_share: float | None = None
    conductance_factor: float = 1.0
    convection_factor: float = 1.0
    table_heat_W: float = 0.0
    bearing_heat_W: float = 0.0
    ambient_offset_K: float = 0.0
    preload_factor: float = 1.0
    contact_factor: float = 1.0
    radial_factor: float = 0.0
    sensor_offset_um: float = 0.0
    active: tuple[str, ...] = field(default=())


_MAP = {
    ("heat_partition", "nut_share"): "nut_share",
    ("contact_conductance", "factor"): "conductance_factor",
    ("convection", "factor"): "convection_factor",
    ("table_heat", "power_W"): "table_heat_W",
    ("bearing_heat", "power_W"): "bearing_heat_W",
    ("ambient_offset", "offset_K"): "ambient_offset_K",
    ("preload_error", "factor"): "preload_factor",
    ("contact_stiffness", "factor"): "contact_factor",
    ("radial_expansion", "factor"): "radial_factor",
    ("sensor_offset", "offset_um"): "sensor_offset_um",
}


def effect_inputs(effects: dict[str, dict[str, float]] | None) -> EffectInputs:
    """Validate ``{effect id: {param: value}}`` and map it onto :class:`EffectInputs`.

    Raises
    ------
    EffectError
        for an unknown id or parameter, a missing parameter, or a value outside the bounds.
    """
    kw: dict = {}
    for eid, values in (effects or {}).items():
        e = get(eid)
        for name in values:
            if name not in e.names:
                raise EffectError(f"{eid}: parameter {name!r} unknown; allowed {list(e.names)}")
        for p in e.params:
            if p.name not in values:
                raise EffectError(f"{eid}: parameter {p.name!r} missing")
            kw[_MAP[(eid, p.name)]] = p.check(eid, values[p.name])
    return EffectInputs(active=tuple(effects or ()), **kw)


def parse_assignment(text: str) -> tuple[str, dict[str, float]]:
    """``ID=VALUE`` (single-parameter effect) or ``ID.PARAM=VALUE`` -> (id, {param: value})."""
    if "=" not in text:
        raise EffectError(f"--effect {text!r}: expected ID=VALUE, e.g. convection=1.4")
    key, val = text.split("=", 1)
    eid, _, pname = key.strip().partition(".")
    e = get(eid)
    if not pname:
        if len(e.params) != 1:
            raise EffectError(f"--effect {text!r}: {eid} has parameters {list(e.names)}; use {eid}.NAME=VALUE")
        pname = e.params[0].name
    try:
        v = float(val)
    except ValueError:
        raise EffectError(f"--effect {text!r}: {val!r} is not a number") from None
    if pname not in e.names:
        raise EffectError(f"--effect {text!r}: parameter {pname!r} unknown; allowed {list(e.names)}")
    e.params[e.names.index(pname)].check(eid, v)
    return eid, {pname: v}
