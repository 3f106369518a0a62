"""``ballscrew diagnose | synth | blindtest``: registered on the main CLI by ``add_subcommands``.

Each command function returns an exit code; bad input (SpecError, MeasurementError, EffectError:
all ValueError) propagates to ``pipeline.cli.main``, which prints one line and exits with 2.
:func:`main` runs the same commands standalone (``python -m gap.cli``).
"""

from __future__ import annotations

import argparse
import logging
import sys
import tomllib
from pathlib import Path

from ballscrew import jsonio
from ballscrew.argtypes import choices_list, integer, number
from ballscrew.errors import InputError

from .effects import EFFECT_IDS

log = logging.getLogger(__name__)

effect_ids = choices_list(EFFECT_IDS, "effect id")
DEFAULT_SPEC = Path(__file__).resolve().parents[2] / "examples" / "reference_bench.toml"


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _perturbations(items) -> dict:
    out = {}
    for item in items or ():
        if "=" not in item:
            raise InputError(f"--perturb {item!r}: expected FIELD=VALUE, e.g. nut2.length_mm=78")
        k, v = item.split("=", 1)
        out[k.strip()] = _parse_value(v.strip())
    return out


def cmd_diagnose(args) -> int:
    from ballscrew import spec as spec_mod
    from ballscrew.pipeline.outdir import atomic_output_dir, check_target

    from .diagnose import diagnose
    from .measurements import load_campaign
    from .report import write_report

    s = spec_mod.load(args.spec)
    camp = load_campaign(args.measured, s)
    inputs = (args.spec, args.measured)
    check_target(args.out, inputs)  # before the diagnosis, not after it
    effects = args.effects
    kw = {"dx_mm": args.dx_mm, "heldout": not args.no_heldout, "backend": args.backend, "verify": args.verify}
    if effects:
        kw["effect_ids"] = effects
    d = diagnose(s, camp, **kw)
    with atomic_output_dir(args.out, inputs) as tmp:
        write_report(tmp, d, camp, s.name, plots=not args.no_plots)
    top = d.ranking[0]
    print(f"verdict: {d.verdict}" + (f" ({', '.join(d.best)})" if d.best else ""))
    print(
        f"best effect {top.effect}: delta BIC {top.delta_bic:.1f}, rms {top.rms_before:.2f} -> {top.rms_after:.2f}, "
        f"held-out {top.heldout_rms_before:.2f} -> {top.heldout_rms_after:.2f}"
    )
    if d.verification:
        v = d.verification
        print(f"on the {v['backend']} pipeline: rms {v['rms_before']:.2f} -> {v['rms_after']:.2f} with {v['params']}")
    print(f"wrote {args.out}/report.md, report.json ({d.timings_s['total']:.1f} s)")
    return 0


def cmd_synth(args) -> int:
    from ballscrew import spec as spec_mod
    from ballscrew.pipeline.outdir import OutputError, atomic_output_dir, check_file_target, check_target

    from .effects import parse_assignment
    from .synth import synthesize, write_synth

    s = spec_mod.load(args.spec)
    effects: dict = {}
    for item in args.effect or ():
        eid, vals = parse_assignment(item)
        effects.setdefault(eid, {}).update(vals)
    perturb = _perturbations(args.perturb)
    for path, value in perturb.items():
        s.with_value(path, value)  # validate early: SpecError names the field
    out = check_target(args.out, (args.spec,))
    if args.truth:
        truth = check_file_target(args.truth, (args.spec,), option="--truth")
        if out in truth.parents:
            raise OutputError(f"--truth {args.truth}: lies inside --out {args.out}; the truth is kept beside it")
    r = synthesize(
        s,
        effects or None,
        seed=args.seed,
        perturb=perturb,
        noise_K=args.noise_K,
        noise_um=args.noise_um,
        jitter=not args.no_jitter,
        backend=args.backend,
    )
    with atomic_output_dir(args.out, (args.spec,)) as tmp:
        write_synth(tmp, r)
    if args.truth:
        jsonio.write(truth, r.truth)
    print(
        f"wrote {args.out}: {len(r.campaign.tests)} tests, {len(r.campaign.temperatures)} temperatures, "
        f"{len(r.campaign.displacement)} load steps"
    )
    return 0


def cmd_blindtest(args) -> int:
    from ballscrew import spec as spec_mod
    from ballscrew.pipeline.outdir import check_file_target

    from .blindtest import run_blindtest

    s = spec_mod.load(args.spec)
    ids = args.effects
    if args.json:
        check_file_target(args.json, (args.spec,), option="--json")

    def progress(t):
        print(
            f"  {t.truth:<20} value {'' if t.value is None else f'{t.value:8.3f}':>8}  -> {t.verdict:<17} "
            f"{','.join(t.best):<40} {'right' if t.right else 'WRONG':<6} shrink "
            f"{'' if t.shrink is None else f'{100 * t.shrink:5.0f} %'} ({t.seconds:.1f} s)",
            flush=True,
        )

    res = run_blindtest(
        s, args.trials, args.null, args.seed, ids, {"dx_mm": args.dx_mm}, progress, backend=args.backend
    )
    print(res.table())
    print(f"top-1 accuracy: {100 * res.top1_accuracy:.0f} % of {len(res.effect_trials)} trials with an effect")
    print(f"false alarms on null trials: {res.false_alarms} of {len(res.null_trials)}")
    print(f"median held-out shrink of the residual RMS: {100 * res.median_shrink:.0f} %")
    print(f"seed {args.seed}, {args.trials} trials per effect, {args.null} null trials, {args.backend} backend")
    if args.json:
        jsonio.write(
            args.json,
            {
                "seed": args.seed,
                "backend": args.backend,
                "top1_accuracy": res.top1_accuracy,
                "false_alarms": res.false_alarms,
                "null_trials": len(res.null_trials),
                "median_heldout_shrink": res.median_shrink,
                "trials": [t.__dict__ for t in res.trials],
            },
        )
    return 0


def add_subcommands(sub) -> None:
    """Register ``diagnose``, ``synth`` and ``blindtest`` on an argparse subparsers object.

    Every option has a help text with its unit (or "no unit"); the formatter appends the default.
    """
    fmt = argparse.ArgumentDefaultsHelpFormatter
    backends = ("reduced", "1d", "3d")
    d = sub.add_parser(
        "diagnose", help="diagnose the sim-to-real gap against a measurement folder", formatter_class=fmt
    )
    d.add_argument("spec", help="spec file (TOML)")
    d.add_argument("--measured", required=True, help="measurement folder (DESIGN 4.1); a path, required")
    d.add_argument("--out", required=True, help="report folder, replaced atomically; a path, required")
    d.add_argument(
        "--dx-mm",
        type=number(0.5, 200.0),
        default=10.0,
        help="largest thermal cell of the reduced diagnosis model [mm]",
    )
    d.add_argument(
        "--effects",
        type=effect_ids,
        help="comma-separated subset of the catalogue's effect ids (no unit; None: all ten)",
    )
    d.add_argument("--no-heldout", action="store_true", help="skip the leave-one-test-out check (flag, no unit)")
    d.add_argument(
        "--backend",
        choices=backends,
        default="3d",
        help="forward model (no unit): the project's 3D thermal + reduce + beam stages (coarse mesh "
        "14/6 mm, operator grid; about 2 min for 4 tests and 10 effects), its 1D thermal fast "
        "path + beam, or the reduced thermal-elastic network (seconds)",
    )
    d.add_argument(
        "--verify",
        choices=("1d", "3d"),
        help="refit the diagnosed effect on the project's 1D or 3D thermal + beam stages (no unit; None: no refit)",
    )
    d.add_argument(
        "--no-plots",
        action="store_true",
        help="write report.md and report.json without the residual plots (flag, no unit)",
    )
    d.set_defaults(func=cmd_diagnose)

    s = sub.add_parser("synth", help="write a synthetic measurement campaign with hidden effects", formatter_class=fmt)
    s.add_argument("spec", help="spec file (TOML)")
    s.add_argument(
        "--effect",
        action="append",
        metavar="ID=VALUE",
        help="an effect switched on, VALUE in its parameter's unit: W, K, um, or a factor or share "
        "with no unit (e.g. table_heat=5 is 5 W; repeatable; None: no effect)",
    )
    s.add_argument(
        "--perturb",
        action="append",
        metavar="FIELD=VALUE",
        help="change a spec field of the truth, VALUE in the unit its name ends with, e.g. [mm] for "
        "nut1.length_mm (repeatable; None: no change)",
    )
    s.add_argument(
        "--seed", type=integer(0, 2**32 - 1), default=0, help="seed of the noise and nuisance draws (integer, no unit)"
    )
    s.add_argument("--out", required=True, help="measurement folder to write; a path, required")
    s.add_argument("--truth", help="file recording the hidden truth (JSON path; None: not written)")
    s.add_argument(
        "--noise-K",
        type=number(0.0, 5.0),
        default=0.05,
        dest="noise_K",
        help="std of the temperature noise [K], 0 to 5",
    )
    s.add_argument(
        "--noise-um",
        type=number(0.0, 10.0),
        default=0.02,
        dest="noise_um",
        help="std of the displacement noise [um], 0 to 10",
    )
    s.add_argument(
        "--no-jitter", action="store_true", help="keep the nuisance parameters at their nominal values (flag, no unit)"
    )
    s.add_argument(
        "--backend",
        choices=backends,
        default="3d",
        help="truth model (no unit): the project's 3D or 1D stages at half the diagnosis's mesh and "
        "element sizes, or the reduced network on 2 mm cells",
    )
    s.set_defaults(func=cmd_synth)

    b = sub.add_parser(
        "blindtest", help="hidden effects through synth and diagnose: confusion matrix", formatter_class=fmt
    )
    b.add_argument("--spec", default=str(DEFAULT_SPEC), help="spec the trials run on (TOML path)")
    b.add_argument("--trials", type=integer(1, 1000), default=3, help="trials per effect (count)")
    b.add_argument("--null", type=integer(0, 1000), default=6, help="null trials, no effect hidden (count)")
    b.add_argument(
        "--seed",
        type=integer(0, 2**32 - 1),
        default=0,
        help="seed of the draws of effects, magnitudes and noise (integer, no unit)",
    )
    b.add_argument(
        "--effects",
        type=effect_ids,
        help="comma-separated subset of the catalogue's effect ids (no unit; None: all ten)",
    )
    b.add_argument(
        "--dx-mm",
        type=number(0.5, 200.0),
        default=10.0,
        help="largest thermal cell of the reduced diagnosis model [mm]",
    )
    b.add_argument(
        "--backend",
        choices=backends,
        default="reduced",
        help="model of the truth (finer) and of the diagnosis (no unit): reduced network, or the "
        "project's 1D or 3D thermal + beam stages",
    )
    b.add_argument("--json", help="write the trials and figures to this file (JSON path; None: not written)")
    b.set_defaults(func=cmd_blindtest)


def main(argv: list[str] | None = None) -> int:
    """Standalone entry: the three gap commands, with the exit codes of ``ballscrew`` (2 bad input,
    1 a failed solve or a defect of ours, 130/143 on SIGINT/SIGTERM)."""
    from ballscrew import signals
    from ballscrew.cli import _report

    with signals.handling():
        p = argparse.ArgumentParser(prog="ballscrew-gap")
        p.add_argument("--verbose", "-v", action="store_true")
        sub = p.add_subparsers(dest="command", required=True)
        add_subcommands(sub)
        args = p.parse_args(argv)
        logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING)
        try:
            return int(args.func(args) or 0)
        except KeyboardInterrupt as exc:
            print("interrupted; no output written", file=sys.stderr)
            return signals.exit_code(exc)
        except Exception as exc:
            return _report(exc)


if __name__ == "__main__":
    sys.exit(main())
