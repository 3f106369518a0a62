"""The blind check: hidden effects and magnitudes (and null cases) through synth and diagnose.

Each trial draws an effect and a magnitude from :data:`BLIND_RANGES` (or none), writes a campaign
with :func:`gap.synth.synthesize` into a folder, reads it back with the validating loader and
diagnoses it.  A trial with an effect counts as right when the verdict names it, or names an
indistinguishable set of at most two that contains it; a null trial is a false alarm unless the
verdict is ``none``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ballscrew import scratch
from ballscrew.errors import InputError

from . import effects as fx
from .diagnose import diagnose
from .measurements import load_campaign
from .pipeline_backend import BACKENDS
from .synth import synthesize, write_synth

log = logging.getLogger(__name__)

# magnitudes drawn for hidden effects: intervals away from the off value, inside the bounds
BLIND_RANGES = {
    "heat_partition": ((0.15, 0.35), (0.65, 0.85)),
    "contact_conductance": ((0.25, 0.5), (2.0, 4.0)),
    "convection": ((0.6, 0.8), (1.25, 1.6)),
    "table_heat": ((2.0, 8.0),),
    "bearing_heat": ((2.0, 8.0),),
    "ambient_offset": ((-2.0, -0.5), (0.5, 2.0)),
    "preload_error": ((0.7, 0.85), (1.15, 1.3)),
    "contact_stiffness": ((0.7, 0.85), (1.15, 1.3)),
    "radial_expansion": ((0.5, 2.0),),
    "sensor_offset": ((-2.0, -0.3), (0.3, 2.0)),
}
NONE = "none"


@dataclass(frozen=True)
class Trial:
    truth: str  # effect id or "none"
    value: float | None
    verdict: str
    best: tuple
    right: bool
    shrink: float | None
    seconds: float
    seed: int = 0  # the synth seed of the trial, to reproduce it


@dataclass
class BlindResult:
    trials: list = field(default_factory=list)

    @property
    def effect_trials(self):
        return [t for t in self.trials if t.truth != NONE]

    @property
    def null_trials(self):
        return [t for t in self.trials if t.truth == NONE]

    @property
    def top1_accuracy(self) -> float:
        e = self.effect_trials
        return float(np.mean([t.right for t in e])) if e else float("nan")

    @property
    def false_alarms(self) -> int:
        return sum(not t.right for t in self.null_trials)

    @property
    def median_shrink(self) -> float:
        s = [t.shrink for t in self.effect_trials if t.shrink is not None]
        return float(np.median(s)) if s else float("nan")

    def confusion(self) -> tuple[list[str], list[str], np.ndarray]:
        rows = [e for e in fx.EFFECT_IDS if any(t.truth == e for t in self.trials)] + (
            [NONE] if self.null_trials else []
        )
        cols = list(fx.EFFECT_IDS) + [NONE, "unexplained"]
        M = np.zeros((len(rows), len(cols)), dtype=int)
        for t in self.trials:
            if t.verdict in ("effect", "indistinguishable"):
                pred = t.truth if (t.verdict == "indistinguishable" and t.truth in t.best) else t.best[0]
            else:
                pred = t.verdict
            M[rows.index(t.truth), cols.index(pred)] += 1
        return rows, cols, M

    def table(self) -> str:
        rows, cols, M = self.confusion()
        short = {c: c[:6] for c in cols}
        w = max(len(r) for r in rows) + 2
        out = [" " * w + " ".join(f"{short[c]:>6}" for c in cols)]
        for r, line in zip(rows, M):
            out.append(f"{r:<{w}}" + " ".join(f"{v:>6d}" for v in line))
        n_ind = sum(t.verdict == "indistinguishable" for t in self.trials)
        out.append(
            f"(true effect in rows, diagnosis in columns; {n_ind} answers were indistinguishable sets, "
            "counted under the true member when it is in the set)"
        )
        return "\n".join(out)


def judge(truth: str, verdict: str, best) -> bool:
    if truth == NONE:
        return verdict == "none"
    if verdict == "effect":
        return bool(best) and best[0] == truth
    if verdict == "indistinguishable":
        return len(best) <= 2 and truth in best
    return False


def draw(rng: np.random.Generator, effect: str) -> float:
    ranges = BLIND_RANGES[effect]
    lo, hi = ranges[int(rng.integers(len(ranges)))]
    return float(rng.uniform(lo, hi))


def run_blindtest(
    spec,
    trials_per_effect: int = 3,
    null_trials: int = 6,
    seed: int = 0,
    effect_ids=None,
    diagnose_kw: dict | None = None,
    progress=None,
    backend: str = "reduced",
) -> BlindResult:
    """Run the blind check; ``progress(trial)`` is called after every trial (the CLI prints).

    ``backend`` ("reduced", "1d", "3d") is the kind of model of both the synthetic truth (on its
    finer discretisation, :func:`gap.synth.synthesize`) and the diagnosis.  The 3D diagnosis
    meshes the spec once for all trials (the truth meshes at half the sizes)."""
    import time

    if backend not in BACKENDS:
        raise InputError(f"backend {backend!r}; allowed {BACKENDS}")
    kw = dict(diagnose_kw or {})
    kw["backend"] = backend
    if backend == "3d" and kw.get("mesh") is None:
        from fem3d.mesh import mesh_spec

        kw["mesh"] = mesh_spec(spec, size_mm=14.0, nut_size_mm=6.0)
    rng = np.random.default_rng(seed)
    ids = list(effect_ids or fx.EFFECT_IDS)
    plan = [e for e in ids for _ in range(trials_per_effect)] + [NONE] * null_trials
    order = rng.permutation(len(plan))
    result = BlindResult()
    with scratch.temporary_directory("blindtest-") as tmp:
        for k, i in enumerate(order):
            truth = plan[i]
            t0 = time.perf_counter()
            value = None
            effects = None
            if truth != NONE:
                value = draw(rng, truth)
                effects = {truth: {fx.get(truth).params[0].name: value}}
            trial_seed = int(rng.integers(2**31))
            folder = Path(tmp) / f"trial_{k:03d}"
            write_synth(folder, synthesize(spec, effects, seed=trial_seed, backend=backend))
            camp = load_campaign(folder, spec)
            d = diagnose(spec, camp, **kw)
            top = d.ranking[0]
            shrink = None
            if truth != NONE and top.heldout_rms_before > 0:
                row = top
                if d.best and truth in d.best:
                    row = next(r for r in d.ranking if r.effect == truth) if d.verdict == "indistinguishable" else top
                shrink = 1.0 - row.heldout_rms_after / row.heldout_rms_before
            trial = Trial(
                truth,
                value,
                d.verdict,
                tuple(d.best),
                judge(truth, d.verdict, d.best),
                shrink,
                time.perf_counter() - t0,
                trial_seed,
            )
            result.trials.append(trial)
            if progress is not None:
                progress(trial)
    return result
