"""Make OCC's STEP text reproducible and its names exact (ISO 10303-21).

OCC's writer stamps the file with the time of writing, and writes the colour styles of the parts
in an order that follows memory addresses, so two exports of one assembly differ.  It also writes
a non-ASCII name as mangled bytes.  :func:`canonical` fixes the three:

- the ``FILE_NAME`` time stamp becomes the constant :data:`TIMESTAMP`, and the part occurrences
  are numbered from 1 (OCC counts on from earlier exports of the same process);
- the style entities after the geometry (each ``MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_
  REPRESENTATION`` and what it references) are ordered by their content and renumbered;
- a name given to OCC as an ASCII placeholder (:func:`placeholder`) is written with the
  ``\\X2\\...\\X0\\`` / ``\\X4\\...\\X0\\`` escapes of ISO 10303-21, which OCC and gmsh read back.

Anything the canonical form does not recognise is left as OCC wrote it (logged).
"""

from __future__ import annotations

import hashlib
import logging
import re

log = logging.getLogger(__name__)

TIMESTAMP = "1970-01-01T00:00:00"
_TOKEN = re.compile(r"'(?:[^']|'')*'|#(\d+)")
_ENTITY = re.compile(r"#(\d+)\s*=\s*")
_ROOT = "MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION"
_NAUO = "NEXT_ASSEMBLY_USAGE_OCCURRENCE"


def placeholder(name: str) -> str:
    """An ASCII stand-in for ``name`` that OCC writes unchanged (a name of printable ASCII is kept)."""
    if all(32 <= ord(ch) < 127 for ch in name):
        return name
    return "BALLSCREW_NAME_" + hashlib.sha1(name.encode()).hexdigest()[:16]


def step_string(name: str) -> str:
    """``name`` as the body of a STEP string: quotes doubled, backslashes and non-ASCII escaped."""
    out = []
    for ch in name:
        c = ord(ch)
        if ch == "'":
            out.append("''")
        elif ch == "\\":
            out.append("\\\\")
        elif 32 <= c < 127:
            out.append(ch)
        elif c <= 0xFFFF:
            out.append(f"\\X2\\{c:04X}\\X0\\")
        else:
            out.append(f"\\X4\\{c:08X}\\X0\\")
    return "".join(out)


def _statements(data: str) -> list[tuple[int, int, str]]:
    """(start, end, text) of each ``;``-terminated statement of the DATA section, strings respected."""
    out, start, i, n = [], 0, 0, len(data)
    while i < n:
        if data[i] == "'":  # skip the string; '' inside it is a quote
            i += 1
            while i < n and not (data[i] == "'" and data[i + 1 : i + 2] != "'"):
                i += 2 if data[i] == "'" else 1
        elif data[i] == ";":
            out.append((start, i + 1, data[start : i + 1]))
            start = i + 1
        i += 1
    return out


def _refs(body: str) -> list[int]:
    return [int(m.group(1)) for m in _TOKEN.finditer(body) if m.group(1)]


def _renamed(body: str, new: dict[int, str]) -> str:
    return _TOKEN.sub(lambda m: new.get(int(m.group(1)), m.group(0)) if m.group(1) else m.group(0), body)


def _compact(body: str) -> str:
    """Whitespace outside strings removed (OCC's line wrapping depends on the entity numbers)."""
    parts = re.split(r"('(?:[^']|'')*')", body)
    return "".join(p if k % 2 else re.sub(r"\s+", "", p) for k, p in enumerate(parts))


def _order(bodies: dict[int, str], cut: int) -> list[int] | None:
    """The style entities (ids >= cut) in a content order: roots sorted, depth first."""
    referenced = {r for i, b in bodies.items() if i >= cut for r in _refs(b)}
    roots = [i for i in bodies if i >= cut and i not in referenced]
    if not roots or any(not bodies[i].startswith(_ROOT) for i in roots):
        return None

    def walk(root: int, seen: dict) -> list[int]:
        stack, order = [root], []
        while stack:
            i = stack.pop()
            if i < cut or i in seen:
                continue
            seen[i] = len(seen)
            order.append(i)
            stack.extend(reversed(_refs(bodies[i])))
        return order

    def key(root: int) -> str:
        local: dict = {}
        order = walk(root, local)
        return "|".join(_renamed(bodies[i], {k: f"@{v}" for k, v in local.items()}) for i in order)

    seen: dict = {}
    order = [i for root in sorted(roots, key=key) for i in walk(root, seen)]
    return order if len(order) == sum(1 for i in bodies if i >= cut) else None


def canonical(text: str, names: dict[str, str] | None = None) -> str:
    """The reproducible form of OCC's STEP ``text``; ``names`` maps placeholders to real names."""
    text = re.sub(r"(FILE_NAME\('(?:[^']|'')*',\s*)'[^']*'", lambda m: f"{m.group(1)}'{TIMESTAMP}'", text, count=1)
    count = iter(range(1, 1 << 30))  # OCC numbers the part occurrences on from earlier exports
    text = re.sub(
        _NAUO + r"\('\d+'((?:'(?:[^']|'')*'|[^;'])*;)", lambda m: _compact(f"{_NAUO}('{next(count)}'{m.group(1)}"), text
    )
    for token, name in (names or {}).items():
        if token != name:
            text = text.replace(f"'{token}'", f"'{step_string(name)}'")
    head, sep, rest = text.partition("DATA;")
    data, sep2, tail = rest.partition("ENDSEC;")
    if not sep or not sep2:
        return text
    stmts = _statements(data)
    bodies, spans = {}, {}
    for start, end, st in stmts:
        m = _ENTITY.match(st.strip())
        if m is None:
            return text
        bodies[int(m.group(1))] = st.strip()[m.end() : -1]
        spans[int(m.group(1))] = (start, end)
    roots = [i for i, b in bodies.items() if b.startswith(_ROOT)]
    if not roots:
        return text
    cut = min(roots)
    ids = list(bodies)
    if ids != sorted(ids) or any(r >= cut for i in ids if i < cut for r in _refs(bodies[i])):
        log.info("STEP styles not in the expected layout; written as OCC made them")
        return text
    order = _order(bodies, cut)
    if order is None:
        log.info("STEP styles not in the expected layout; written as OCC made them")
        return text
    new = {old: f"#{cut + k}" for k, old in enumerate(order)}
    styles = "".join(f"#{cut + k} = {_compact(_renamed(bodies[old], new))};\n" for k, old in enumerate(order))
    return head + sep + data[: spans[cut][0]].rstrip(" ") + "\n" + styles + sep2 + tail


_PRODUCT = re.compile(r"(#\d+\s*=\s*PRODUCT\()'(?:[^']|'')*'\s*,\s*'(?:[^']|'')*'")


def with_root_name(text: str, name: str) -> str:
    """STEP ``text`` of an assembly (as :func:`canonical` gives it) with the assembly, its root
    product, named ``name`` (id and name, :func:`step_string`).

    The stage cache keys a mesh and its STEP file by the geometry alone, so the cached file may
    carry the name of another spec of the same geometry; a run writes its own name with this.
    OCC writes the root product first, before the parts'.  The entity is written on one line
    (OCC continues a long one on the next), so the file is the same whichever name the cache held.
    """
    s = step_string(name)
    new, n = _PRODUCT.subn(lambda m: f"{m.group(1)}'{s}','{s}'", text, count=1)
    if n != 1:
        raise ValueError("STEP text without a PRODUCT entity: not an assembly written by cad.export_step")
    return new
