"""Strict JSON for every file the project writes (RFC 8259: no NaN, no Infinity).

A value that does not exist (the secant stiffness at 0 N, a residual of a test without
readings) is written as ``null``; numpy scalars and arrays become plain numbers and lists.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np


def to_jsonable(obj):
    """``obj`` with numpy types converted and non-finite floats replaced by None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(obj, **kw) -> str:
    """Strict JSON text of ``obj`` (indent 2 unless given); raises on anything not serialisable."""
    kw.setdefault("indent", 2)
    return json.dumps(to_jsonable(obj), allow_nan=False, **kw)


def write_json(path: str | Path, obj, **kw) -> None:
    """Write ``obj`` as strict JSON (UTF-8, trailing newline) to ``path``."""
    Path(path).write_text(dumps(obj, **kw) + "\n", encoding="utf-8")
