"""The ``ballscrew`` command line: a thin layer over the Python API.

``main(argv)`` returns an exit code: 0 success, 2 bad input (spec or measurements; one line on
stderr naming the field), 1 an internal failure (the stage is named).
"""

from __future__ import annotations

import argparse
import logging
import sys

from ballscrew.errors import InputError, SolveError

log = logging.getLogger("ballscrew")


def _cmd_cad(args) -> int:
    from ballscrew import spec as spec_mod
    from ballscrew.pipeline.errors import StageError
    from ballscrew.pipeline.outdir import atomic_output_dir

    s = spec_mod.load(args.spec)  # bad input fails here, before any output exists
    from cad import build_assembly, export_step, part_volumes_mm3

    try:
        assembly = build_assembly(s)
        with atomic_output_dir(args.out) as tmp:
            export_step(assembly, tmp / "assembly.step")
    except (InputError, KeyboardInterrupt):
        raise
    except Exception as exc:
        raise StageError("cad", f"{type(exc).__name__}: {exc}") from exc
    volumes = part_volumes_mm3(assembly)
    print(f"wrote {args.out}/assembly.step")
    print(f"{'part':<18}{'volume_mm3':>16}")
    for name, vol in volumes.items():
        print(f"{name:<18}{vol:>16.1f}")
    return 0


def _version() -> str:
    from ballscrew import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ballscrew",
        description="Thermal-elastic model of a preloaded double-nut ball screw.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--verbose", "-v", action="store_true", help="show solver logs")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    c = sub.add_parser(
        "cad",
        help="build the CAD assembly and write assembly.step",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    c.add_argument("spec", help="spec file (TOML; lengths in mm)")
    c.add_argument("--out", required=True, help="output folder (replaced atomically)")
    c.set_defaults(func=_cmd_cad)

    for register in _extra_commands():
        register(sub)
    return p


def _extra_commands():
    """Subcommands of the later stages (their modules import their stages lazily)."""
    from ballscrew.gap import cli as gap_cli
    from ballscrew.pipeline import run_cmd, warmup_cmd
    from ballscrew.studies import cli as studies_cli

    return [run_cmd.add_subcommands, warmup_cmd.add_subcommands, gap_cli.add_subcommands, studies_cli.add_subcommands]


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    # scikit-fem logs every basis and assembly at INFO; -v is about the project's stages
    logging.getLogger("skfem").setLevel(logging.WARNING)
    try:
        return int(args.func(args) or 0)
    except (InputError, FileNotFoundError) as exc:
        # bad input: every input check of the project raises an InputError (ballscrew.errors)
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except SolveError as exc:
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted; no output written", file=sys.stderr)
        return 130
    except Exception as exc:  # a defect of ours, never reported as bad input
        log.debug("internal error", exc_info=True)
        print(
            f"internal error ({type(exc).__name__}): {_one_line(exc)}; please report it with the input", file=sys.stderr
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
