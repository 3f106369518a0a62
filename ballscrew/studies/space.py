"""The points of a parameter study: numeric spec fields by dotted path, grids and Latin hypercubes.

An axis is one spec field (``preload.force_N``, ``materials.steel.youngs_modulus_GPa``) with its
values: ``start:stop:count`` (evenly spaced, both ends included), a comma list, or ``lo:hi``
for sampling.  Every value is checked up front against the field alone, with the spec loader's
own rules (type, integer, finite, bounds), so a bad path or value stops the study before any
work, naming the field, the value and what is allowed.  Whether a whole point is a valid spec
(a nut on the screw, parts that do not overlap) is checked when the point runs: an invalid point
becomes a row with its error and the study goes on.

A grid is the Cartesian product of the axes, the first axis outermost; a Latin hypercube of n
samples puts one sample in each of n equal slices of every range, drawn with
``numpy.random.default_rng(seed)`` (the same points whatever runs them).
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import typing
from dataclasses import dataclass

import numpy as np

from ballscrew.errors import InputError
from ballscrew.spec._fields import _check_number, _strip_optional, to_dict  # the loader's own field checks
from ballscrew.spec.load import spec_from_dict

METHODS = ("grid", "lhs")


class StudyInputError(InputError):
    """A study option outside what is allowed: a path, a range, a value, a sample count."""


@dataclass(frozen=True)
class Axis:
    """One varied field: its ``kind`` (float or int), grid ``values`` or sampling ``bounds``."""

    path: str
    kind: type
    values: tuple = ()
    bounds: tuple | None = None


@dataclass(frozen=True)
class Plan:
    """The points of a study: ``points[i]`` maps each axis path to its value."""

    axes: tuple
    points: tuple
    method: str
    seed: int | None = None

    @property
    def paths(self) -> list[str]:
        return [a.path for a in self.axes]

    def as_dict(self) -> dict:
        return {"method": self.method, "seed": self.seed, "paths": self.paths,
                "points": [dict(p) for p in self.points]}  # fmt: skip


def numeric_field(spec, path: str) -> tuple[type, dict]:
    """(float or int, the field's bounds) of the number field at dotted ``path`` of ``spec``."""
    if not isinstance(path, str) or not path or any(not k for k in path.split(".")):
        raise StudyInputError(f"{path!r}: allowed a dotted spec field such as preload.force_N")
    obj, keys = spec, path.split(".")
    for i, key in enumerate(keys):
        where = ".".join(keys[: i + 1])
        if isinstance(obj, dict):  # materials.NAME
            if key not in obj:
                raise StudyInputError(f"{where}: not in the spec; allowed: {', '.join(sorted(obj))}")
            obj = obj[key]
            continue
        if not dataclasses.is_dataclass(obj):
            raise StudyInputError(f"{where}: {'.'.join(keys[:i])} is a value, not a section")
        fields = {f.name: f for f in dataclasses.fields(obj) if f.init}
        if key not in fields:
            near = difflib.get_close_matches(key, list(fields), n=1, cutoff=0.5)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise StudyInputError(f"{where}: unknown field{hint} (valid: {', '.join(sorted(fields))})")
        tp, _ = _strip_optional(typing.get_type_hints(type(obj))[key])
        if i == len(keys) - 1:
            if tp not in (float, int):
                raise StudyInputError(f"{path}: a {getattr(tp, '__name__', tp)} field; allowed: a number field")
            return tp, dict(fields[key].metadata)
        obj = getattr(obj, key)
        if obj is None:
            raise StudyInputError(f"{where}: the spec has no [{where}] section; give it in the spec to vary its fields")
    raise StudyInputError(f"{path}: not a number field")  # unreachable: the loop returns or raises


def check_value(path: str, value, kind: type, metadata: dict):
    """``value`` as the field's type, checked as the spec loader checks it (names the field)."""
    return _check_number(path, value, metadata, kind)


def _number(path: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise StudyInputError(f"{path}: {text!r} is not a number") from None
    return int(v) if v.is_integer() and "." not in text and "e" not in text.lower() else v


def parse_values(path: str, text: str, sampling: bool) -> tuple[tuple, tuple | None]:
    """(grid values, sampling bounds) of a value text: ``start:stop:count``, ``a,b,c`` or ``lo:hi``."""
    text = str(text).strip()
    parts = text.split(":")
    if sampling:
        if len(parts) != 2:
            raise StudyInputError(f"{path}={text}: with samples, allowed a range lo:hi")
        lo, hi = (_number(path, p) for p in parts)
        if not lo < hi:
            raise StudyInputError(f"{path}={text}: allowed lo < hi")
        return (), (lo, hi)
    if len(parts) == 3:
        start, stop = (_number(path, p) for p in parts[:2])
        count = _number(path, parts[2])
        if not isinstance(count, int) or count < 1:
            raise StudyInputError(f"{path}={text}: count {parts[2]!r}; allowed an integer >= 1")
        values = [start] if count == 1 else np.linspace(start, stop, count).tolist()
        return tuple(values), None
    if len(parts) == 1 and text:
        return tuple(_number(path, p.strip()) for p in text.split(",")), None
    raise StudyInputError(f"{path}={text}: allowed start:stop:count, a comma list a,b,c, or lo:hi with samples")


def make_axes(spec, vary: dict, sampling: bool) -> tuple:
    """Checked axes of ``vary`` (path -> value text, list of values, or (lo, hi) when sampling)."""
    if not vary:
        raise StudyInputError(
            "vary: no field given; allowed one or more FIELD=VALUES, e.g. preload.force_N=2000:6000:5"
        )
    axes = []
    for path, spec_values in vary.items():
        kind, md = numeric_field(spec, path)
        if isinstance(spec_values, str):
            values, bounds = parse_values(path, spec_values, sampling)
        elif sampling:
            values, bounds = (), tuple(spec_values)
            if len(bounds) != 2 or not bounds[0] < bounds[1]:
                raise StudyInputError(f"{path}: {spec_values!r}; with samples, allowed a range (lo, hi), lo < hi")
        else:
            values, bounds = tuple(spec_values), None
            if not values:
                raise StudyInputError(f"{path}: no values; allowed one or more numbers")
        values = tuple(check_value(path, v, kind, md) for v in values)
        if bounds is not None:
            lo, hi = (check_value(path, v, kind, md) for v in bounds)
            bounds = (lo, hi)
        axes.append(Axis(path, kind, values, bounds))
    return tuple(axes)


def latin_hypercube(n: int, d: int, seed: int) -> np.ndarray:
    """n points in [0, 1)^d, one in each of n equal slices of every dimension, shape (n, d)."""
    rng = np.random.default_rng(seed)
    u = np.empty((n, d))
    for j in range(d):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def make_plan(spec, vary: dict, samples: int | None = None, seed: int = 0) -> Plan:
    """The checked points of a grid over ``vary`` or, with ``samples``, a Latin hypercube."""
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        raise StudyInputError(f"samples = {samples!r}: allowed an integer >= 1")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise StudyInputError(f"seed = {seed!r}: allowed an integer >= 0")
    axes = make_axes(spec, vary, samples is not None)
    if samples is None:
        paths = [a.path for a in axes]
        points = tuple(dict(zip(paths, combo)) for combo in itertools.product(*(a.values for a in axes)))
        return Plan(axes, points, "grid")
    u = latin_hypercube(samples, len(axes), seed)
    points = []
    for row in u:
        p = {}
        for a, x in zip(axes, row):
            v = a.bounds[0] + float(x) * (a.bounds[1] - a.bounds[0])
            p[a.path] = int(round(v)) if a.kind is int else v
        points.append(p)
    return Plan(axes, tuple(points), "lhs", seed)


def point_spec(spec, point: dict):
    """``spec`` with all the point's values set at once, validated as a whole (a SpecError names
    the field), as :meth:`Spec.with_value` does for one."""
    data = to_dict(spec)
    for path, value in point.items():
        node = data
        *sections, key = path.split(".")
        for k in sections:
            node = node.setdefault(k, {})
        node[key] = value
    return spec_from_dict(data)
