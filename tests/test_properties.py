"""Property-based tests (issue 14): any input either runs or is refused naming where it is wrong.

Over every spec field (walked from the spec's dataclasses, tests/fuzz_support.py) and every
measurement column, hypothesis generates valid, boundary and absurd values.  Each generated input
either runs or raises an InputError (CLI exit 2) that names the field, or the file and line, and
what is allowed; never another exception, never a hang (each example is time-boxed by the
deadline), never a NaN or an absurd number in what a run returns.  Specs that validate run
through the cheap stages (plausibility, isothermal beam, beam on the 1D thermal field); a few go
end to end on a coarse mesh.  Derandomised: CI sees the same examples every run.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fuzz_support as fz  # noqa: E402

from ballscrew import jsonio  # noqa: E402
from ballscrew import spec as spec_mod  # noqa: E402
from ballscrew.argtypes import integer, number  # noqa: E402
from ballscrew.gap import measurements as ms  # noqa: E402
from ballscrew.gap.errors import MeasurementError  # noqa: E402
from ballscrew.spec import SpecError  # noqa: E402

COMMON = dict(
    derandomize=True,
    database=None,
    deadline=10_000,  # ms per example: the time box of "never a hang"
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)
REF = fz.reference_dict()
FIELDS = fz.spec_fields(REF)
TOP = {f.name for f in __import__("dataclasses").fields(spec_mod.Spec)}
_NAMES_A_RULE = re.compile(r"got|allow|must|required|unknown key|limit|exceed|at least|at most|each")


def _numbers(f: fz.Field):
    lo, hi = fz.bounds(f.md)
    inside = st.floats(lo if lo is not None else -1e6, hi if hi is not None else 1e6, allow_nan=False)
    return st.one_of(
        inside,
        inside.map(lambda v: int(round(v))),
        st.sampled_from(fz.bound_values(f.md) or [0.0]),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(10**15), 10**15),
        st.sampled_from(["12", "", True, None, [1.0], {"a": 1}]),
    )


def values_for(f: fz.Field):
    if f.kind in (float, int):
        return _numbers(f)
    if f.kind is tuple:
        return st.one_of(
            st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
            st.lists(st.sampled_from([0.0, -500.0, -1000.0, 500.0, -3000.0, 1e6, -1e7]), max_size=8),
            st.just("0"),
        )
    if f.kind is bool:
        return st.one_of(st.booleans(), st.sampled_from(["true", 1, None]))
    return st.one_of(
        st.text(max_size=250),
        st.sampled_from(list(f.md.get("options") or ["steel"])),
        st.sampled_from([3.0, None, ["x"]]),
    )


@st.composite
def mutated_specs(draw, max_fields: int = 3):
    data, names = REF, []
    for _ in range(draw(st.integers(1, max_fields))):
        f = draw(st.sampled_from(FIELDS))
        value = fz.DELETE if draw(st.integers(0, 19)) == 0 else draw(values_for(f))
        data = fz.set_path(data, f.path, value)
        names.append(fz.dotted(f.path))
    return data, names


def _assert_names_the_field(exc):
    assert isinstance(exc, SpecError), repr(exc)
    head = re.split(r"[.\[]", exc.field)[0]
    assert head in TOP or exc.field == "spec", exc.field
    assert _NAMES_A_RULE.search(str(exc)), str(exc)


def _runs_or_is_refused_by_name(case):
    data, names = case
    kind, detail, exc = fz.run_cheap_exc(data)
    event(kind)
    assert kind in (fz.RAN, fz.CLEAN), (names, kind, detail)
    if kind == fz.CLEAN:
        _assert_names_the_field(exc)


@settings(max_examples=400, **COMMON)
@given(mutated_specs())
def test_every_spec_field_runs_or_is_refused_by_name(case):
    _runs_or_is_refused_by_name(case)


NUMERIC = [f for f in FIELDS if f.kind in (float, int) and isinstance(fz.get_path(REF, f.path), (int, float))]


@st.composite
def perturbed_specs(draw):
    """1 to 4 numbers of the reference moved within their bounds (mostly valid combinations)."""
    data, names = REF, []
    for f in draw(st.lists(st.sampled_from(NUMERIC), min_size=1, max_size=4, unique_by=lambda f: f.path)):
        lo, hi = fz.bounds(f.md)
        v = fz.get_path(REF, f.path) * math.exp(draw(st.floats(-1.5, 1.5))) or draw(st.floats(0.0, 1.0))
        v = min(max(v, lo if lo is not None else -math.inf), hi if hi is not None else math.inf)
        data = fz.set_path(data, f.path, int(round(v)) if f.kind is int else v)
        names.append(fz.dotted(f.path))
    return data, names


@settings(max_examples=200, **COMMON)
@given(perturbed_specs())
def test_valid_perturbations_run_or_are_refused_by_name(case):
    _runs_or_is_refused_by_name(case)


@settings(max_examples=150, **COMMON)
@given(st.sampled_from(FIELDS), st.data())
def test_each_field_alone_at_its_bounds_and_beyond(f, data):
    """Every field, one at a time, at and just past its bounds (the cases a random draw rarely hits)."""
    value = data.draw(
        st.sampled_from(fz.bound_values(f.md) + fz.absurd_numbers()) if f.kind in (float, int) else values_for(f)
    )
    kind, detail, exc = fz.run_cheap_exc(fz.set_path(REF, f.path, value))
    event(kind)
    assert kind in (fz.RAN, fz.CLEAN), (fz.dotted(f.path), value, kind, detail)
    if kind == fz.CLEAN:
        _assert_names_the_field(exc)


@settings(max_examples=100, **COMMON)
@given(st.binary(min_size=0, max_size=64), st.integers(0, 5000))
def test_spec_file_bytes_load_or_name_the_file(tmp_path_factory, junk, at):
    text = fz.REF.read_bytes()
    p = tmp_path_factory.mktemp("spec") / "s.toml"
    p.write_bytes(text[:at] + junk + text[at:])
    try:
        spec_mod.load(p)
    except SpecError as exc:
        assert str(p) in exc.field or exc.field.split(".")[0] in TOP | {"spec"}, exc.field


# --------------------------------------------------------------------------- end to end (few)
@pytest.fixture(scope="module")
def e2e_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("e2e-cache")


@settings(max_examples=3, **{**COMMON, "deadline": 300_000})
@given(
    st.sampled_from(
        ["operation.rpm", "preload.force_N", "thermal.nut_screw_conductance_W_per_m2K", "operation.ambient_C"]
    ),
    st.floats(0.3, 3.0),
)
def test_a_few_specs_end_to_end_on_a_coarse_mesh(tmp_path_factory, e2e_cache, field, factor):
    from ballscrew.pipeline import run as prun

    s = spec_mod.load(fz.REF).with_value("mesh.size_mm", 18.0).with_value("mesh.nut_size_mm", 8.0)
    section, name = field.split(".")
    current = getattr(getattr(s, section), name)
    try:
        s = s.with_value(field, current * factor)
    except SpecError as exc:
        _assert_names_the_field(exc)
        return
    out = tmp_path_factory.mktemp("e2e") / "out"
    try:
        res = prun.run(s, out, cache_dir=e2e_cache, render=False)
    except SpecError as exc:
        _assert_names_the_field(exc)
        return
    assert np.all(np.isfinite(res.T_C))
    for p in out.glob("*.json"):
        json.loads(p.read_text(), parse_constant=pytest.fail)
    for p in out.glob("*.csv"):
        for row in list(csv.reader(io.StringIO(p.read_text())))[1:]:
            for cell in row:
                try:
                    v = float(cell)
                except ValueError:
                    continue
                assert math.isfinite(v) and abs(v) < 1e9, (p.name, row)


# --------------------------------------------------------------------------- measurements
@pytest.fixture(scope="module")
def campaign(bench_spec, tmp_path_factory):
    from ballscrew.gap.synth import synthesize

    folder = tmp_path_factory.mktemp("m") / "campaign"
    ms.write_campaign(folder, synthesize(bench_spec, None, seed=0, backend="1d").campaign)
    return folder


COLUMNS = [(ms.DISP_FILE, c) for c in ms.DISP_COLUMNS] + [(ms.TEMP_FILE, c) for c in ms.TEMP_COLUMNS]
COLUMNS += [(ms.TORQUE_FILE, c) for c in ms.TORQUE_COLUMNS]
CELL = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-1e4, 1e4).map(lambda v: f"{v:.6g}"),
    st.integers(-(10**12), 10**12).map(str),
    st.text(max_size=30),
    st.sampled_from(["", "nan", "1e-300", "static", "screw", "nut1", "1,5", '"', "é", "\x00", "1e5"]),
)


def _load(folder, bench_spec):
    try:
        ms.load_campaign(folder, bench_spec)
    except MeasurementError as exc:
        return exc
    return None


def _check_named(exc, files=(ms.TESTS_FILE, ms.DISP_FILE, ms.TEMP_FILE, ms.TORQUE_FILE)):
    assert isinstance(exc, MeasurementError), repr(exc)
    assert exc.file in files or Path(exc.file).is_absolute(), exc.file
    assert exc.line is None or exc.line >= 1


@settings(max_examples=300, **COMMON)
@given(st.sampled_from(COLUMNS), st.integers(2, 30), CELL)
def test_every_measurement_column_loads_or_names_file_line_column(
    tmp_path_factory, campaign, bench_spec, where, row, cell
):
    file, column = where
    folder = tmp_path_factory.mktemp("mc") / "m"
    shutil.copytree(campaign, folder)
    path = folder / file
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if row > len(rows):
        return
    rows[row - 1][rows[0].index(column)] = cell
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    path.write_text(buf.getvalue(), encoding="utf-8")
    try:
        exc = _load(folder, bench_spec)
    except Exception as other:  # anything but a MeasurementError is a defect
        pytest.fail(f"{file} line {row} {column} = {cell!r}: {type(other).__name__}: {other}")
    event("refused" if exc is not None else "loaded")
    if exc is not None:
        _check_named(exc)
        if exc.file == file and exc.column == column:
            assert exc.line is not None and exc.line >= row, (exc.line, row, str(exc))


TEST_KEYS = ["id", "kind", "ambient_C", "rpm", "heat_pad_W", "nut_position_mm", "note", "other"]
TOML_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(lambda v: repr(v) if math.isfinite(v) else str(v)),
    st.integers(-(10**12), 10**12).map(str),
    st.text(max_size=20).map(json.dumps),
    st.sampled_from(["true", "[1, 2]", "{a = 1}", '"static"', '"thermal"', "1e9", "-1e6", "nan", "inf"]),
)


@settings(max_examples=150, **COMMON)
@given(st.sampled_from(TEST_KEYS), TOML_VALUES, st.integers(0, 3))
def test_tests_toml_values_load_or_name_the_line(tmp_path_factory, campaign, bench_spec, key, value, block):
    folder = tmp_path_factory.mktemp("mt") / "m"
    shutil.copytree(campaign, folder)
    p = folder / ms.TESTS_FILE
    lines = p.read_text().splitlines()
    heads = [i for i, ln in enumerate(lines) if ln == "[[test]]"]
    i = heads[block % len(heads)]
    lines = [ln for k, ln in enumerate(lines) if not (ln.startswith(f"{key} =") and heads.index(i) == _block(heads, k))]
    lines.insert(i + 1, f"{key} = {value}")
    p.write_text("\n".join(lines) + "\n")
    try:
        exc = _load(folder, bench_spec)
    except Exception as other:
        pytest.fail(f"tests.toml {key} = {value}: {type(other).__name__}: {other}")
    if exc is not None:
        _check_named(exc)


def _block(heads, k):
    return max((j for j, h in enumerate(heads) if h <= k), default=-1)


@settings(max_examples=60, **COMMON)
@given(
    st.sampled_from([ms.DISP_FILE, ms.TEMP_FILE, ms.TESTS_FILE, ms.TORQUE_FILE]),
    st.sampled_from(["bom", "bad-byte", "crlf", "empty", "header-only", "dup-column", "many-rows", "quote"]),
    st.integers(0, 400),
)
def test_whole_file_defects_load_or_name_the_file(tmp_path_factory, campaign, bench_spec, file, how, at):
    folder = tmp_path_factory.mktemp("mf") / "m"
    shutil.copytree(campaign, folder)
    p = folder / file
    raw = p.read_bytes()
    at = min(at, len(raw))
    edit = {
        "bom": lambda: b"\xef\xbb\xbf" + raw,
        "bad-byte": lambda: raw[:at] + b"\xc3\x28" + raw[at:],
        "crlf": lambda: raw.replace(b"\n", b"\r\n"),
        "empty": lambda: b"",
        "header-only": lambda: raw.split(b"\n", 1)[0] + b"\n",
        "dup-column": lambda: b"\n".join(ln + b"," + ln.split(b",")[0] for ln in raw.split(b"\n") if ln),
        "many-rows": lambda: raw + b"\n".join([raw.split(b"\n")[1]] * (ms.MAX_ROWS + 1)),
        "quote": lambda: raw[:at] + b'"' + raw[at:],
    }[how]
    p.write_bytes(edit())
    try:
        exc = _load(folder, bench_spec)
    except Exception as other:
        pytest.fail(f"{file} {how}: {type(other).__name__}: {other}")
    if exc is not None:
        _check_named(exc)
    else:  # these never make a valid folder
        assert how not in ("bad-byte", "empty", "header-only", "many-rows"), (file, how)


# --------------------------------------------------------------------------- options and JSON
@settings(max_examples=300, **COMMON)
@given(st.one_of(st.text(max_size=20), st.floats(allow_nan=True, allow_infinity=True).map(repr)))
def test_numeric_options_parse_or_refuse(text):
    import argparse

    for parse in (number(0.0, 5.0), integer(1, 1000), number()):
        try:
            v = parse(text)
        except argparse.ArgumentTypeError as exc:
            assert "allowed" in str(exc)
        else:
            assert math.isfinite(v)


JSONABLE = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True), st.text()),
    lambda children: st.one_of(
        st.lists(children, max_size=4), st.dictionaries(st.text(max_size=5), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=200, **COMMON)
@given(JSONABLE)
def test_json_is_always_strict(obj):
    text = jsonio.dumps(obj)
    back = json.loads(text, parse_constant=lambda c: pytest.fail(c))

    def same(a, b):
        if isinstance(a, float) and not math.isfinite(a):
            return b is None
        if isinstance(a, dict):
            return set(a) == set(b) and all(same(a[k], b[k]) for k in a)
        if isinstance(a, list):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
        return a == b

    assert same(obj, back)
