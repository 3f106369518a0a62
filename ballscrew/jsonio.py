"""The one JSON writer of the project: strict JSON (RFC 8259), never a bare ``NaN`` or ``Infinity``.

Every JSON file the project writes goes through :func:`dumps` or :func:`write`: numpy scalars and
arrays become plain numbers and lists, tuples lists, paths strings, and a non-finite float (an
undefined value such as the secant stiffness at the zero-load step) becomes ``null``.  The text is
then produced with ``allow_nan=False``, so a non-finite number that slipped past the conversion is
a loud error instead of a file other tools cannot read.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path, PurePath

import numpy as np


def to_jsonable(obj):
    """``obj`` with numpy values, tuples, sets, paths and dataclasses converted; NaN/inf -> None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return [to_jsonable(v) for v in sorted(obj, key=str)]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, PurePath):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    return obj


def dumps(obj, *, indent: int | None = 2, sort_keys: bool = False) -> str:
    """Strict JSON text of ``obj`` (see :func:`to_jsonable`), ending with a newline."""
    return json.dumps(to_jsonable(obj), indent=indent, sort_keys=sort_keys, allow_nan=False) + "\n"


def write(path: str | Path, obj, *, indent: int | None = 2, sort_keys: bool = False) -> Path:
    """Write ``obj`` as strict JSON to ``path`` atomically (a temporary sibling renamed into place).

    A reader never sees half a file, and an interrupted write leaves the previous file as it was.
    """
    path = Path(path)
    text = dumps(obj, indent=indent, sort_keys=sort_keys)  # fails before anything is touched
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
