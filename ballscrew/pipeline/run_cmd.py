"""``ballscrew run`` and ``ballscrew render``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _progress_printer(stream=None):
    """One line per finished stage on stderr (the stage, its time); on a terminal the line shows
    the running stage first and is completed in place."""
    stream = sys.stderr if stream is None else stream
    tty = bool(getattr(stream, "isatty", lambda: False)())

    def show(stage, status, seconds):
        if status == "start":
            if tty:
                stream.write(f"  {stage:<12} ...")
                stream.flush()
            return
        stream.write(f"{chr(13) if tty else ''}  {stage:<12} {seconds:7.2f} s\n")
        stream.flush()

    return show


def _cmd_run(args) -> int:
    from .run import run

    cache = None if args.no_cache else (args.cache if args.cache else "default")
    result = run(
        args.spec, args.out, cache_dir=cache, force=args.force, progress=_progress_printer(), render=not args.no_render
    )
    s = result.summary
    print(
        f"wrote {args.out}: heat input {s['heat_input_W']:.2f} W, "
        f"T_max nut1 {s['T_max_C']['nut1']:.2f} C, screw {s['T_max_C']['screw']:.2f} C; "
        f"preload nut1 {s['preload_N'].get('nut1', {}).get('thermal', float('nan')):.0f} N after the thermal load; "
        f"table thermal error {s['positioning']['error_at_spec_position_um']:.1f} um at the nut position "
        f"({s['positioning']['error_range_um'][0]:.1f}..{s['positioning']['error_range_um'][1]:.1f} over the stroke); "
        f"{sum(result.timings_s.values()):.1f} s"
    )
    return 0


def _cmd_render(args) -> int:
    from . import plots

    folder = Path(args.dir)
    vtu = folder / "temperature.vtu"
    if not vtu.exists():
        raise FileNotFoundError(f"{vtu} not found: run `ballscrew run SPEC --out {folder}` first")
    clip = None if args.clip == "none" else args.clip
    out = Path(args.output) if args.output else folder / "temperature_3d.png"
    plots.render_temperature(
        out, vtu, clip_normal=clip, clim=tuple(args.clim) if args.clim else None, window_size=tuple(args.size)
    )
    print(f"wrote {out}")
    return 0


def add_subcommands(sub) -> None:
    fmt = argparse.ArgumentDefaultsHelpFormatter
    r = sub.add_parser(
        "run", help="run CAD, mesh, thermal, reduction and beam; write every output", formatter_class=fmt
    )
    r.add_argument("spec", help="spec file (TOML; lengths in mm, forces in N, temperatures in C)")
    r.add_argument("--out", required=True, help="output folder; replaced atomically at the end")
    r.add_argument("--force", action="store_true", help="recompute every stage, ignore the cache")
    r.add_argument("--cache", default=None, help="stage cache folder (none: $BALLSCREW_CACHE or ~/.cache/ballscrew)")
    r.add_argument("--no-cache", action="store_true", help="neither read nor write the stage cache")
    r.add_argument("--no-render", action="store_true", help="skip the off-screen 3D view (temperature_3d.png)")
    r.set_defaults(func=_cmd_run)

    v = sub.add_parser("render", help="re-render the 3D temperature view of an output folder", formatter_class=fmt)
    v.add_argument("dir", help="output folder of `ballscrew run` (reads temperature.vtu)")
    v.add_argument(
        "--clip", choices=("x", "y", "z", "none"), default="y", help="normal of the clip plane through the centre"
    )
    v.add_argument(
        "--clim",
        nargs=2,
        type=float,
        metavar=("T_MIN_C", "T_MAX_C"),
        default=None,
        help="colour range in C (none: the data range)",
    )
    v.add_argument(
        "--size", nargs=2, type=int, metavar=("WIDTH_PX", "HEIGHT_PX"), default=(1200, 700), help="image size in pixels"
    )
    v.add_argument("--output", default=None, help="PNG path (none: DIR/temperature_3d.png)")
    v.set_defaults(func=_cmd_render)
