"""A small blind check: hidden effects through synth and diagnose, a perturbed spec, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ballscrew import spec as spec_mod
from ballscrew.gap.blindtest import judge
from ballscrew.gap.diagnose import diagnose
from ballscrew.gap.measurements import load_campaign
from ballscrew.gap.synth import synthesize, write_synth

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "reference_bench.toml"


@pytest.fixture(scope="module")
def bench():
    return spec_mod.load(SPEC)


@pytest.mark.parametrize(
    "effects, seed",
    [
        ({"convection": {"factor": 1.4}}, 11),
        ({"table_heat": {"power_W": 5.0}}, 12),
        ({"sensor_offset": {"offset_um": 0.8}}, 13),
        ({"radial_expansion": {"factor": 1.2}}, 14),
        (None, 15),
    ],
)
def test_hidden_effect_is_found(bench, tmp_path, effects, seed):
    write_synth(tmp_path / "m", synthesize(bench, effects, seed=seed))
    d = diagnose(bench, load_campaign(tmp_path / "m", bench), heldout=False)
    truth = next(iter(effects)) if effects else "none"
    assert judge(truth, d.verdict, d.best), (d.verdict, d.best, [(r.effect, r.delta_bic) for r in d.ranking[:3]])
    if effects:
        ((eid, params),) = effects.items()
        row = next(r for r in d.ranking if r.effect == eid)
        for name, value in params.items():
            # recovered within 4 std or 5 % (nuisance scatter and the coarser diagnosis model)
            assert abs(row.params[name] - value) < max(4 * row.param_std[name], 0.05 * abs(value))
        assert row.rms_after < 0.5 * row.rms_before
    else:
        assert d.ranking[0].delta_bic < 6


def test_perturbed_spec_is_not_explained(bench, tmp_path):
    """A nut 2 that is 10 mm longer than the spec says: no catalogued effect explains the data.

    Measured: chi2 364 (seed 21) and 406 (seed 22) against a noise limit of 98.7.  A 10 mm longer
    nut 1 is no such case: a 3-4 % convection change absorbs most of it (chi2 93-123)."""
    write_synth(tmp_path / "m", synthesize(bench, None, seed=21, perturb={"nut2.length_mm": 78.0}))
    d = diagnose(bench, load_campaign(tmp_path / "m", bench), heldout=False)
    assert d.verdict == "unexplained" and d.best == []
    assert d.chi2_after > d.noise_level["chi2_noise_limit"]


def test_cli_synth_then_diagnose(tmp_path, capsys):
    from ballscrew.cli import main

    meas, truth, out = tmp_path / "meas", tmp_path / "truth.json", tmp_path / "report"
    # the reduced model on both sides keeps this CLI round trip fast; the 3D default is in test_gap_backend
    assert (
        main(
            [
                "synth",
                str(SPEC),
                "--effect",
                "ambient_offset=1.5",
                "--seed",
                "3",
                "--out",
                str(meas),
                "--truth",
                str(truth),
                "--backend",
                "reduced",
            ]
        )
        == 0
    )
    assert json.loads(truth.read_text())["effects"] == {"ambient_offset": {"offset_K": 1.5}}
    for f in meas.iterdir():  # the folder carries no trace of the effect
        assert "ambient_offset" not in f.read_text()
    assert main(["diagnose", str(SPEC), "--measured", str(meas), "--out", str(out), "--backend", "reduced"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["verdict"] == "effect" and rep["best"] == ["ambient_offset"]
    row = rep["ranking"][0]
    assert set(row) >= {
        "effect",
        "params",
        "param_std",
        "delta_bic",
        "rms_before",
        "rms_after",
        "heldout_rms_before",
        "heldout_rms_after",
    }
    assert row["params"]["offset_K"] == pytest.approx(1.5, abs=0.1)
    assert row["heldout_rms_after"] < 0.4 * row["heldout_rms_before"]
    w = rep["where"]
    assert set(w["stage_share"]) >= {"thermal", "structural"}
    assert w["stage_share"]["thermal"] + w["stage_share"]["structural"] == pytest.approx(1.0)
    assert set(w["sensors"][0]) >= {"test_id", "sensor", "residual_K", "z"}
    assert set(w["load_steps"][0]) >= {"test_id", "force_N", "residual_um", "z"}
    assert set(w["decomposition"][0]) >= {"test_id", "offset_um", "slope_um_per_kN", "curvature"}
    text = (out / "report.md").read_text()
    assert text.index("**Where.**") < text.index("**Which.**") < text.index("**How far.**") < text.index("| effect |")
    for png in ("residuals_along_axis.png", "load_displacement.png", "effect_ranking.png"):
        assert (out / png).stat().st_size > 1000
    assert main(["synth", str(SPEC), "--effect", "convection=99", "--out", str(tmp_path / "x")]) == 2
    assert main(["synth", str(SPEC), "--perturb", "nut1.length_mm=-3", "--out", str(tmp_path / "y")]) == 2
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_pipeline_1d_backend_recovers_a_hidden_effect(bench):
    """Truth and diagnosis both on beam.thermal1d + beam.solve (the truth on half the beam element
    size, nuisances jittered): the hidden convection factor is found within its uncertainty."""
    from ballscrew.gap.synth import default_tests

    r = synthesize(bench, {"convection": {"factor": 1.3}}, seed=2, backend="1d", tests=default_tests(bench)[:2])
    d = diagnose(bench, r.campaign, backend="1d", effect_ids=("sensor_offset", "convection"), heldout=False, scan=7)
    assert d.verdict == "effect" and d.best == ["convection"]
    row = d.ranking[0]
    assert abs(row.params["factor"] - 1.3) < max(4 * row.param_std["factor"], 0.02)


def test_second_example_without_table(tmp_path):
    """The 32x5 example has no table (no heat-pad test): the campaign and diagnosis adapt."""
    s = spec_mod.load(ROOT / "examples" / "ballscrew_32x5.toml")
    r = synthesize(s, {"contact_conductance": {"factor": 0.4}}, seed=4)
    assert [t.id for t in r.campaign.tests if t.heat_pad_W > 0] == []
    write_synth(tmp_path / "m", r)
    d = diagnose(s, load_campaign(tmp_path / "m", s), heldout=False)
    assert judge("contact_conductance", d.verdict, d.best)
