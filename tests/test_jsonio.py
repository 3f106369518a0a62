"""Issue 14.5: every JSON the project writes is strict JSON (no bare NaN or Infinity)."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from ballscrew import jsonio

ROOT = Path(__file__).resolve().parents[1]


def _strict_load(text):
    def bad(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=bad)


def test_non_finite_numbers_become_null_and_numpy_values_plain(tmp_path):
    obj = {"a": float("nan"), "b": np.float64("inf"), "c": np.arange(3), "d": (np.int64(2), np.bool_(True))}
    obj[1] = Path("x")
    p = jsonio.write(tmp_path / "x.json", obj)
    assert _strict_load(p.read_text()) == {"a": None, "b": None, "c": [0, 1, 2], "d": [2, True], "1": "x"}
    assert [q.name for q in tmp_path.iterdir()] == ["x.json"]  # no temporary left beside it


def test_unconvertible_values_fail_before_the_file_is_touched(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"old": 1}')
    with pytest.raises(TypeError):
        jsonio.write(p, {"f": object()})
    assert p.read_text() == '{"old": 1}'


def test_every_json_write_of_the_project_goes_through_jsonio():
    """grep: no json.dump / json.dumps writing a file anywhere but in jsonio (the cache key hash is text)."""
    offenders = []
    for path in list((ROOT / "ballscrew").rglob("*.py")) + [
        p for d in ("cad", "fem3d", "reduce", "beam") for p in (ROOT / d).rglob("*.py")
    ]:
        if path.name == "jsonio.py":
            continue
        for i, line in enumerate(path.read_text().splitlines(), start=1):
            if re.search(r"json\.dumps?\(", line) and "sort_keys=True, default=str" not in line:
                offenders.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not offenders, offenders
