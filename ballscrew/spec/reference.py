"""The spec reference (docs/spec.md), generated from the spec's own field definitions.

Every key of every table with its type, unit (the suffix of its name), default, bounds or
allowed values, whether it is required, and its description: the same metadata the loader
validates with, so the document cannot drift from the code.  Regenerate with
``python -m ballscrew.spec.reference > docs/spec.md`` (a test checks that the file is current).
"""

from __future__ import annotations

import dataclasses
import typing

from ._fields import MISSING, _describe_bounds, _strip_optional
from .model import Spec

UNITS = {
    "_mm": "mm", "_m": "m", "_N": "N", "_um": "um", "_W": "W", "_C": "C", "_K": "K", "_deg": "deg",
    "_GPa": "GPa", "_W_per_mK": "W/(m K)", "_W_per_m2K": "W/(m2 K)", "_per_K": "1/K", "_kg_per_m3": "kg/m3",
    "_J_per_kgK": "J/(kg K)", "_m2_per_s": "m2/s", "_N_per_um": "N/um", "_Nm": "N m", "_s": "s",
}  # fmt: skip
NAMED_UNITS = {"rpm": "1/min"}
TITLES = {"materials": "materials.NAME", "temperature": "sensors.temperature"}


def _unit(name: str) -> str:
    if name in NAMED_UNITS:
        return NAMED_UNITS[name]
    hits = [u for suffix, u in UNITS.items() if name.endswith(suffix)]
    return max(hits, key=len) if hits else "-"


def _type_name(tp) -> str:
    tp, optional = _strip_optional(tp)
    origin = typing.get_origin(tp)
    if origin is tuple:
        return "list of " + _type_name(typing.get_args(tp)[0])
    if origin in (typing.Union, __import__("types").UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    return getattr(tp, "__name__", str(tp))


def _default(f) -> str:
    if f.default is not MISSING:
        return "absent" if f.default is None else f"`{f.default!r}`"
    if f.default_factory is not MISSING:
        v = f.default_factory()
        return "empty" if v in ((), {}) else "the table's defaults"
    return "required"


def _allowed(f) -> str:
    md = dict(f.metadata)
    if md.get("options"):
        return ", ".join(f"`{o}`" for o in md["options"])
    if any(md.get(k) is not None for k in ("gt", "ge", "lt", "le")):
        return _describe_bounds(md)
    return ""


def _nested(tp):
    """The dataclass a field holds (directly, optionally, in a list or as dict values), or None."""
    tp, _ = _strip_optional(tp)
    origin = typing.get_origin(tp)
    if origin in (tuple, dict):
        tp = typing.get_args(tp)[-1 if origin is dict else 0]
    return tp if dataclasses.is_dataclass(tp) else None


def _tables(cls, path: str, out: list) -> None:
    hints = typing.get_type_hints(cls)
    rows, subs = [], []
    for f in dataclasses.fields(cls):
        sub = _nested(hints[f.name])
        if sub is not None:
            subs.append((f.name, sub))
            continue
        doc = f.metadata.get("doc", "")
        rows.append(f"| `{f.name}` | {_type_name(hints[f.name])} | {_unit(f.name)} | {_default(f)} | "
                    f"{_allowed(f)} | {doc} |")  # fmt: skip
    if rows:
        title = path or "top level"
        out += [f"## `[{title}]`" if path else f"## {title}", ""]
        doc = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        if doc and not doc.startswith(cls.__name__ + "("):
            out += [doc, ""]
        out += ["| key | type | unit | default | allowed | meaning |", "|---|---|---|---|---|---|"] + rows + [""]
    for name, sub in subs:
        key = f"{path}.{name}" if path else name
        _tables(sub, TITLES.get(name, key) if name in TITLES else key, out)


def reference_markdown() -> str:
    out = [
        "# Spec reference",
        "",
        "Generated from the spec's field definitions (`python -m ballscrew.spec.reference > docs/spec.md`).",
        "Every length is in mm, forces in N, temperatures in degrees C; the unit is part of each key's name.",
        "An unknown key is an error that suggests the nearest valid one; a missing required key, a wrong type,",
        "a non-finite or out-of-range value, or inconsistent geometry stops with the field, the value and what",
        "is allowed.  `[[sensors.temperature]]` is an array of tables; `[materials.NAME]` one table per material.",
        "",
    ]
    _tables(Spec, "", out)
    return "\n".join(out)


if __name__ == "__main__":
    print(reference_markdown())
