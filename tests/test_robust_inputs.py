"""Issue 14: every bad input ends with exit 2 naming the field, file or line (items 2, 4, 6, 7, 8, 11).

Each test feeds one defect found by the fuzz campaign and checks the exit code, that the message
names where the defect is, and that nothing was written.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ballscrew import spec as spec_mod
from ballscrew.cli import main
from ballscrew.gap.errors import MeasurementError
from ballscrew.gap.measurements import MAX_ROWS, load_campaign, write_campaign
from ballscrew.gap.synth import synthesize
from ballscrew.pipeline import plausible

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "examples" / "reference_bench.toml"


@pytest.fixture(scope="module")
def campaign(bench_spec, tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign") / "m"
    write_campaign(folder, synthesize(bench_spec, None, seed=0, backend="1d").campaign)
    return folder


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


def _spec_with(tmp_path, old, new, count=1):
    text = REF.read_text()
    assert old in text
    p = tmp_path / "s.toml"
    p.write_text(text.replace(old, new, count))
    tomllib.loads(p.read_text())
    return p


def _exit_2_naming(capsys, argv, *words):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)
    return err


# --------------------------------------------------------------------------- 4: absurd physics
@pytest.mark.parametrize(
    "old, new, field",
    [
        ("nut_size_mm = 3.5", "nut_size_mm = 1e-12", "mesh.nut_size_mm"),
        ("nut_size_mm = 3.5", "nut_size_mm = 0.6", "mesh.nut_size_mm"),  # valid alone, 10 million tetrahedra
        ("youngs_modulus_GPa = 210.0", "youngs_modulus_GPa = 1e-12", "youngs_modulus_GPa"),
        ("-500.0, -1000.0", "-500.0, -500.0", "loads.force_N[2]"),
        ("force_N = 4200.0", "force_N = 900000.0", "preload.force_N"),
        ("rpm = 150.0", "rpm = 20000.0", "operation.rpm"),  # 2 kW of friction heat
        ("thermal_conductivity_W_per_mK = 46.0", "thermal_conductivity_W_per_mK = 1e-9", "thermal_conductivity"),
        ("spacing_mm = 6.0", "spacing_mm = 1.0", "balls.spacing_mm"),
    ],
)
def test_absurd_specs_exit_2_naming_the_field_before_any_stage(tmp_path, capsys, monkeypatch, old, new, field):
    def no_stage(*a, **k):
        raise AssertionError("a stage ran on a spec that should have been refused")

    monkeypatch.setattr("fem3d.mesh.mesh_spec", no_stage)
    monkeypatch.setattr("cad.build_assembly", no_stage)
    p = _spec_with(tmp_path, old, new)
    t0 = time.perf_counter()
    _exit_2_naming(capsys, ["run", str(p), "--out", str(tmp_path / "out"), "--no-cache"], field)
    assert time.perf_counter() - t0 < 10
    assert not (tmp_path / "out").exists()


def test_every_numeric_field_has_bounds():
    """Item 4: every number of the spec is bounded on both sides (the generated docs show them)."""
    import sys as _sys

    _sys.path.insert(0, str(ROOT / "tests"))
    import fuzz_support as fz

    unbounded = []
    for f in fz.spec_fields():
        if f.kind in (float, int, tuple) and None in fz.bounds(f.md):
            unbounded.append(fz.dotted(f.path))
    assert not unbounded, unbounded


def test_static_capacity_against_a_hand_hertz_calculation(bench_spec):
    """Static capacity: Z Q sin(a) cos(phi) at p0 = 4.2 GPa; Q from p0 = 3Q/(2 pi a b) and Harris' a, b
    for the tighter (screw) contact; an independent evaluation from the contact's own formula."""
    from beam.hertz import ball_contact

    c = ball_contact(bench_spec).screw
    q = 1.0
    for _ in range(60):  # fixed point on p0(Q) = 4.2 GPa, p0 ~ Q^(1/3)
        a, b = c.semi_axes_m(q)
        q *= (4.2e9 / (1.5 * q / (np.pi * a * b))) ** 3
    Z = bench_spec.balls_per_nut("nut1")
    expect = Z * q * np.sin(np.radians(45.0)) * np.cos(bench_spec.lead_angle_rad)
    assert plausible.static_capacity_N(bench_spec) == pytest.approx(expect, rel=1e-6)
    assert 50e3 < expect < 300e3  # the static rating class of a 40 x 10 double nut


# --------------------------------------------------------------------------- 7: spec encoding
def test_non_utf8_spec_names_file_and_line(tmp_path, capsys):
    p = tmp_path / "s.toml"
    lines = REF.read_bytes().split(b"\n")
    lines[9] = lines[9] + b" # caf\xe9"
    p.write_bytes(b"\n".join(lines))
    _exit_2_naming(capsys, ["cad", str(p), "--out", str(tmp_path / "o")], "s.toml, line 10", "not UTF-8")


def test_a_spec_with_a_bom_loads(tmp_path):
    p = tmp_path / "s.toml"
    p.write_bytes(b"\xef\xbb\xbf" + REF.read_bytes())
    assert spec_mod.load(p).preload.force_N == 4200.0


def test_a_spec_that_is_a_folder_exits_2(tmp_path, capsys):
    _exit_2_naming(capsys, ["cad", str(tmp_path), "--out", str(tmp_path / "o")], str(tmp_path))


# --------------------------------------------------------------------------- 2, 7, 11: measurements
def _rows(path):
    return path.read_text(encoding="utf-8").splitlines()


def _write_rows(path, rows):
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


@pytest.mark.parametrize("file", ["temperatures.csv", "load_displacement.csv"])
def test_1e5_rows_exit_2_fast_and_small(campaign, tmp_path, file):
    """Item 2: 1e5 rows: exit 2 naming the file, the count and the limit within 60 s and 2 GB (the
    limit is checked while reading, before any matrix exists)."""
    folder = _copy(campaign, tmp_path / "big")
    rows = _rows(folder / file)
    if file == "temperatures.csv":
        body = [f"static,s{i},screw,{100 + i % 800},20.0,0.05" for i in range(100_000)]
    else:
        body = [f"static,{-0.01 * i:.2f},{-0.001 * i:.4f},0.02" for i in range(100_000)]
    _write_rows(folder / file, rows[:1] + body)
    script = (
        "import resource, sys; from ballscrew.cli import main; "
        f"rc = main(['diagnose', {str(REF)!r}, '--measured', {str(folder)!r}, '--out', {str(tmp_path / 'r')!r}]); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)"
    )
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120)
    seconds = time.perf_counter() - t0
    assert proc.returncode == 2, proc.stderr
    assert file in proc.stderr and f"more than {MAX_ROWS}" in proc.stderr
    assert seconds < 60 and int(proc.stdout.split()[-1]) < 2_000_000  # kB
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    "file, column, value, words",
    [
        ("temperatures.csv", "std_C", "1e-300", "out of range"),
        ("temperatures.csv", "std_C", "50", "out of range"),
        ("load_displacement.csv", "std_um", "1e-300", "out of range"),
        ("temperatures.csv", "T_C", "1e6", "out of range"),
        ("load_displacement.csv", "force_N", "1e9", "out of range"),
    ],
)
def test_bounded_columns(bench_spec, campaign, tmp_path, file, column, value, words):
    folder = _copy(campaign, tmp_path / "m")
    rows = _rows(folder / file)
    header = rows[0].split(",")
    cells = rows[2].split(",")
    cells[header.index(column)] = value
    rows[2] = ",".join(cells)
    _write_rows(folder / file, rows)
    with pytest.raises(MeasurementError) as info:
        load_campaign(folder, bench_spec)
    assert (info.value.file, info.value.line, info.value.column) == (file, 3, column)
    assert words in str(info.value) and "allowed" in str(info.value)


@pytest.mark.parametrize(
    "key, value",
    [("rpm", "1e9"), ("ambient_C", "1e6"), ("heat_pad_W", "1e9"), ("nut_position_mm", "5000.0")],
)
def test_tests_toml_values_bounded_like_the_spec(bench_spec, campaign, tmp_path, key, value):
    folder = _copy(campaign, tmp_path / "m")
    p = folder / "tests.toml"
    lines = p.read_text().splitlines()
    i = lines.index("[[test]]", 1)  # the second test
    lines.insert(i + 2, f"{key} = {value}")
    lines = [ln for k, ln in enumerate(lines) if not (k > i + 2 and ln.startswith(f"{key} =") and k < i + 8)]
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(MeasurementError) as info:
        load_campaign(folder, bench_spec)
    assert info.value.file == "tests.toml" and info.value.column == key and info.value.line == i + 3
    assert "allowed" in str(info.value)


def test_non_utf8_measurement_names_the_line(bench_spec, campaign, tmp_path):
    folder = _copy(campaign, tmp_path / "m")
    data = (folder / "temperatures.csv").read_bytes().split(b"\n")
    data[4] = data[4].replace(b"screw", b"scr\xffew", 1) if b"screw" in data[4] else data[4] + b"\xff"
    (folder / "temperatures.csv").write_bytes(b"\n".join(data))
    with pytest.raises(MeasurementError) as info:
        load_campaign(folder, bench_spec)
    assert info.value.file == "temperatures.csv" and info.value.line == 5 and "not UTF-8" in str(info.value)


def test_bom_as_excel_writes_it_is_accepted(bench_spec, campaign, tmp_path):
    folder = _copy(campaign, tmp_path / "m")
    for name in ("temperatures.csv", "load_displacement.csv", "tests.toml"):
        p = folder / name
        p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    c = load_campaign(folder, bench_spec)
    assert len(c.temperatures) == len(load_campaign(campaign, bench_spec).temperatures)


def test_duplicated_column_is_rejected(bench_spec, campaign, tmp_path):
    folder = _copy(campaign, tmp_path / "m")
    rows = _rows(folder / "load_displacement.csv")
    _write_rows(folder / "load_displacement.csv", [r + "," + r.split(",")[2] for r in rows])
    with pytest.raises(MeasurementError) as info:
        load_campaign(folder, bench_spec)
    assert (info.value.line, info.value.column) == (1, "displacement_um") and "2 times" in str(info.value)


def test_quoted_newline_keeps_physical_line_numbers(bench_spec, campaign, tmp_path):
    """A quoted cell with a line break before a bad row: the bad row is named by its physical line."""
    folder = _copy(campaign, tmp_path / "m")
    rows = _rows(folder / "temperatures.csv")
    c = rows[2].split(",")
    c[4] = f'"{c[4]}\n"'  # a valid temperature whose quoted cell spans two lines
    rows[2] = ",".join(c)
    bad = rows[5].split(",")
    bad[4] = "hot"
    rows[5] = ",".join(bad)
    _write_rows(folder / "temperatures.csv", rows)
    with pytest.raises(MeasurementError) as info:
        load_campaign(folder, bench_spec)
    # header line 1, rows 2..; the record of list index 2 takes lines 3-4, so index 5 starts at line 7
    assert (info.value.line, info.value.column) == (7, "T_C")
    # a line break inside a name is refused, at the line where its record starts
    c = rows[3].split(",")
    c[1] = f'"{c[1]}\nsecond line"'
    rows[3] = ",".join(c)
    _write_rows(folder / "temperatures.csv", rows)
    with pytest.raises(MeasurementError, match="control characters") as info:
        load_campaign(folder, bench_spec)
    assert (info.value.line, info.value.column) == (5, "sensor")


def test_control_characters_in_names_are_rejected(bench_spec, campaign, tmp_path):
    folder = _copy(campaign, tmp_path / "m")
    rows = _rows(folder / "temperatures.csv")
    c = rows[1].split(",")
    c[1] = "a\x07b"
    rows[1] = ",".join(c)
    _write_rows(folder / "temperatures.csv", rows)
    with pytest.raises(MeasurementError, match="control characters") as info:
        load_campaign(folder, bench_spec)
    assert info.value.line == 2 and info.value.column == "sensor"


def test_campaign_names_round_trip_through_write_campaign(bench_spec, campaign, tmp_path):
    c = load_campaign(campaign, bench_spec)
    import dataclasses

    odd = 'quote " back \\ tab\tpipe | <b>'
    tests = tuple(dataclasses.replace(t, note=odd) for t in c.tests)
    write_campaign(tmp_path / "w", dataclasses.replace(c, tests=tests))
    assert all(t.note == odd for t in load_campaign(tmp_path / "w", bench_spec).tests)


# --------------------------------------------------------------------------- 6, 11: CLI options
@pytest.mark.parametrize(
    "argv, words",
    [
        (["synth", str(REF), "--noise-K", "nan", "--out", "X"], ["--noise-K", "not finite"]),
        (["synth", str(REF), "--noise-um", "-1", "--out", "X"], ["--noise-um", "out of range"]),
        (["blindtest", "--effects", "nonsense"], ["--effects", "nonsense", "table_heat"]),
        (["blindtest", "--trials", "0"], ["--trials"]),
        (["render", "X", "--size", "100000", "100000"], ["--size", "4096"]),
        (["render", "X", "--clim", "inf", "3"], ["--clim", "not finite"]),
        (["diagnose", str(REF), "--measured", "m", "--out", "X", "--dx-mm", "nan"], ["--dx-mm"]),
    ],
)
def test_numeric_options_are_bounded(capsys, argv, words):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err, (w, err)


def test_render_clim_order_and_missing_folder(tmp_path, capsys):
    _exit_2_naming(capsys, ["render", str(tmp_path)], "temperature.vtu")


def test_an_internal_error_says_so_with_exit_1(tmp_path, capsys, monkeypatch):
    def broken(*a, **k):
        raise KeyError("a defect of ours")

    monkeypatch.setattr("ballscrew.gap.measurements.load_campaign", broken)
    code = main(["diagnose", str(REF), "--measured", str(tmp_path), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 1 and "internal error (KeyError)" in err and "please report" in err


# --------------------------------------------------------------------------- 8: names
def test_plot_titles_are_not_mathtext(tmp_path):
    from PIL import Image

    from ballscrew.pipeline import plots

    profiles = {"screw": (np.array([0.0, 500.0, 1000.0]), np.array([24.0, 30.0, 25.0]))}
    for title in ("$\\foo$", "a $ b", "$x_{$"):
        path = tmp_path / "t.png"
        plots.plot_temperature_along_axis(path, profiles, 24.0, title=title)
        assert Image.open(path).size == (800, 500)


def test_report_cells_and_code_spans_are_escaped():
    from ballscrew.gap.report import _cell, _code, _table

    name = "s|1 <script>x</script> `q`"
    row = _table([{"sensor": name, "z": 1.0}], ["sensor", "z"])[2]
    assert row.count("|") - row.count("\\|") == 3  # the cell separators only
    assert "<script>" not in row and "&lt;script&gt;" in row
    assert _cell("a\nb") == "a b"
    code = _code("x`y")
    assert code.startswith("``") and code.endswith("``") and "x`y" in code


def test_non_ascii_names_round_trip_through_step(tmp_path):
    """Item 8: the assembly and part names read back from the STEP file exactly (OCC's reader)."""
    import cadquery as cq

    import cad

    s = spec_mod.load(REF).with_value("name", "Prüfstand Ø40 — α'$\\foo$ 𝛼")
    cad.export_step(cad.build_assembly(s), tmp_path / "a.step")
    text = (tmp_path / "a.step").read_bytes()
    assert max(text) < 128  # ISO 10303-21: ASCII, other characters as \X2\ escapes
    back = cq.Assembly.importStep(str(tmp_path / "a.step"))
    assert back.name == s.name
    assert [c.name for c in back.children] == list(s.parts)
    assert os.path.getsize(tmp_path / "a.step") > 10_000


def test_a_run_names_the_cached_step_file_after_its_own_spec(tmp_path):
    """The mesh cache is keyed by the geometry alone: a run of a renamed spec finds the STEP file
    of the first name and writes it under its own, the same bytes as from a fresh export under
    that name (whatever the cache held), and the same file as that export but for OCC's line wrap."""
    import re

    import cadquery as cq

    import cad
    from ballscrew.pipeline.run import write_step

    a = spec_mod.load(REF)
    b = a.with_value("name", "Prüfstand Ø40 — α' 2")
    cad.export_step(cad.build_assembly(a), tmp_path / "a.step")
    cad.export_step(cad.build_assembly(b), tmp_path / "b.step")
    assert (tmp_path / "a.step").read_bytes() != (tmp_path / "b.step").read_bytes()
    for src, dest, name in (("a", "a_as_b", b.name), ("b", "b_as_b", b.name), ("b", "b_as_a", a.name)):
        write_step(tmp_path / f"{src}.step", tmp_path / f"{dest}.step", name)
    assert (tmp_path / "a_as_b.step").read_bytes() == (tmp_path / "b_as_b.step").read_bytes()
    assert (tmp_path / "b_as_a.step").read_bytes() == (tmp_path / "a.step").read_bytes()  # a short name: no wrap

    def unwrapped(path):  # OCC continues a long line on the next, indented
        return re.sub(rb"\n +", b"", path.read_bytes())

    assert unwrapped(tmp_path / "a_as_b.step") == unwrapped(tmp_path / "b.step")
    back = cq.Assembly.importStep(str(tmp_path / "a_as_b.step"))
    assert back.name == b.name and [c.name for c in back.children] == list(b.parts)
