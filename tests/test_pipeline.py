"""`ballscrew run` end to end on the reference bench: every output, caching, atomic failure."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ballscrew import spec as spec_mod
from ballscrew.cli import main
from ballscrew.pipeline import run as prun
from ballscrew.pipeline.errors import StageError
from ballscrew.pipeline.outdir import write_marker

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "examples" / "reference_bench.toml"
OUTPUTS = (
    "assembly.step",
    "mesh.msh",
    "temperature.vtu",
    "reduced_temperatures.csv",
    "beam.vtu",
    "load_displacement.csv",
    "stiffness.csv",
    "ball_loads.csv",
    "heat_balance.json",
    "summary.json",
    "temperature_along_axis.png",
    "load_displacement.png",
    "ball_loads.png",
    "temperature_3d.png",
)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("pipe")
    t0 = time.perf_counter()
    res = prun.run(REF, root / "out", cache_dir=root / "cache")
    return root, res, time.perf_counter() - t0


def test_every_output_is_written(first_run):
    root, res, _ = first_run
    names = {p.name for p in (root / "out").iterdir()}
    assert set(OUTPUTS) <= names
    assert not [p for p in root.iterdir() if p.name.startswith(".out")]  # no temporary leftovers


def test_vtk_files_load_with_named_arrays(first_run):
    import pyvista as pv

    root, res, _ = first_run
    grid = pv.read(str(root / "out" / "temperature.vtu"))
    assert grid.n_points == res.mesh.n_nodes
    assert np.allclose(grid.point_data["T_C"], res.T_C)
    assert set(np.unique(grid.cell_data["component"])) == set(range(len(res.mesh.part_names)))
    beam_grid = pv.read(str(root / "out" / "beam.vtu"))
    assert "T_mean_C" in beam_grid.point_data and beam_grid.n_cells > 0


def test_pngs_are_real_plots(first_run):
    from PIL import Image

    root, _, _ = first_run
    for name in [n for n in OUTPUTS if n.endswith(".png")]:
        img = np.asarray(Image.open(root / "out" / name).convert("L"), dtype=float)
        assert img.shape[0] >= 400 and img.shape[1] >= 600, name
        # non-blank: many distinct grey levels and a real spread
        assert img.std() > 10 and len(np.unique(img)) > 30, name


def test_summary_keys_and_conservation(first_run):
    root, res, _ = first_run
    s = json.loads((root / "out" / "summary.json").read_text())
    for key in (
        "heat_input_W",
        "T_max_C",
        "T_mean_C",
        "preload_N",
        "stiffness",
        "timings_s",
        "versions",
        "temperature_differences_K",
        "beam_model",
    ):
        assert key in s
    assert s["beam_model"] == {"bodies": "elastic", "radial_thermal_growth": False, "contact_angle_model": "fixed"}
    assert set(s["T_max_C"]) == set(res.mesh.part_names)
    assert s["preload_N"]["nut1"]["isothermal"] == pytest.approx(4200.0, rel=1e-6)
    hb = json.loads((root / "out" / "heat_balance.json").read_text())
    assert abs(hb["relative_mismatch"]) < 1e-6
    assert sum(hb["sources_W"].values()) == pytest.approx(sum(hb["losses_W"].values()), rel=1e-6)
    assert all(s["T_max_C"][p] > s["ambient_C"] for p in res.mesh.part_names)  # every part warmer than the air
    assert {"cad", "mesh", "thermal", "reduce", "beam"} <= set(s["timings_s"])
    assert s["versions"]["scikit-fem"]


def test_rerun_reuses_mesh_and_field(first_run):
    root, res, t_cold = first_run
    t0 = time.perf_counter()
    again = prun.run(REF, root / "out2", cache_dir=root / "cache")
    t_warm = time.perf_counter() - t0
    assert again.cache_hits == {"cad": True, "mesh": True, "thermal": True}
    assert np.array_equal(again.T_C, res.T_C)
    assert t_warm < t_cold / 3, (t_cold, t_warm)


def test_changed_load_steps_skip_mesh_and_thermal(first_run):
    root, res, _ = first_run
    s = spec_mod.load(REF)
    s2 = s.replace(loads=dataclasses.replace(s.loads, force_N=(0.0, -1000.0, -2000.0)))
    again = prun.run(s2, None, cache_dir=root / "cache")
    assert again.cache_hits == {"cad": True, "mesh": True, "thermal": True}
    assert list(again.beam["thermal"].force_N) == [0.0, -1000.0, -2000.0]
    i = list(res.beam["thermal"].force_N).index(-1000.0)
    assert again.beam["thermal"].displacement_um[1] == pytest.approx(res.beam["thermal"].displacement_um[i], rel=1e-9)


def test_changed_rpm_resolves_thermal_but_not_mesh(first_run):
    root, res, _ = first_run
    s = spec_mod.load(REF)
    s2 = s.replace(operation=dataclasses.replace(s.operation, rpm=300.0))
    again = prun.run(s2, None, cache_dir=root / "cache")
    assert again.cache_hits == {"cad": True, "mesh": True, "thermal": False}
    assert again.summary["heat_input_W"] > res.summary["heat_input_W"]


def _existing(tmp_path):
    """A previous output folder (with the marker that lets a run replace it)."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"previous": true}')
    write_marker(out)
    return out


def _assert_intact(tmp_path, out):
    assert (out / "summary.json").read_text() == '{"previous": true}'
    assert sorted(p.name for p in tmp_path.iterdir() if p.name not in ("cache", "tmp")) == ["out"]


def test_stage_failure_exits_1_and_keeps_previous_output(first_run, tmp_path, monkeypatch, capsys):
    root, _, _ = first_run
    out = _existing(tmp_path)

    def broken(*a, **k):
        raise RuntimeError("forced failure")

    monkeypatch.setattr("reduce.reduce_field", broken)
    code = main(["run", str(REF), "--out", str(out), "--cache", str(root / "cache")])
    err = capsys.readouterr().err
    assert code == 1
    assert "stage 'reduce' failed" in err and "forced failure" in err
    _assert_intact(tmp_path, out)


def test_failure_while_writing_outputs_keeps_previous(first_run, tmp_path, monkeypatch):
    root, _, _ = first_run
    out = _existing(tmp_path)

    def broken(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr("beam.write_ball_loads_csv", broken)
    with pytest.raises(StageError, match="outputs"):
        prun.run(REF, out, cache_dir=root / "cache")
    _assert_intact(tmp_path, out)


def test_interrupt_during_solve_keeps_previous(first_run, tmp_path, monkeypatch):
    out = _existing(tmp_path)

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("fem3d.thermal.solve", interrupted)
    with pytest.raises(KeyboardInterrupt):
        prun.run(REF, out, cache_dir=None)
    _assert_intact(tmp_path, out)


def test_sigint_to_the_command_keeps_previous(tmp_path):
    """A real Ctrl-C: SIGINT to a `ballscrew run` process right after meshing, during the solve."""
    out = _existing(tmp_path)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = dict(os.environ, CI="1", TMPDIR=str(scratch))
    proc = subprocess.Popen(
        [sys.executable, "-m", "ballscrew.cli", "run", str(REF), "--out", str(out), "--no-cache"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not list(scratch.glob("ballscrew-run-*/mesh.npz")):  # the mesh is written before the thermal solve
        assert proc.poll() is None, "the run ended before the interrupt"
        assert time.monotonic() < deadline
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    _assert_intact(tmp_path, out)
    assert list(scratch.iterdir()) == []  # the run's scratch folder is gone too


def test_python_api_returns_tables(first_run):
    _, res, _ = first_run
    x_mm, T = res.profile("nut1")
    assert x_mm.shape == T.shape and np.all(np.diff(x_mm) > 0)
    assert res.beam["thermal"].converged and res.beam["isothermal"].converged


@pytest.mark.parametrize("clip", ["x", "none"])
def test_render_command_with_options(first_run, tmp_path, clip):
    from PIL import Image

    root, res, _ = first_run
    png = tmp_path / f"view_{clip}.png"
    lo, hi = float(res.T_C.min()), float(res.T_C.max())
    code = main(
        [
            "render",
            str(root / "out"),
            "--clip",
            clip,
            "--clim",
            f"{lo:.3f}",
            f"{(lo + hi) / 2:.3f}",
            "--size",
            "800",
            "500",
            "--output",
            str(png),
        ]
    )
    assert code == 0
    img = np.asarray(Image.open(png).convert("L"), dtype=float)
    assert img.shape == (500, 800) and img.std() > 10


def test_render_without_a_run_exits_2(tmp_path, capsys):
    assert main(["render", str(tmp_path)]) == 2
    assert "temperature.vtu" in capsys.readouterr().err
