"""The files of a sweep: ``sweep.csv``, ``sweep.json`` and the plots of every output against every
varied field, written atomically into the output folder."""

from __future__ import annotations

import io
import math
import re

import numpy as np

from ballscrew import jsonio

# output groups of the plots: (file stem, title, column pattern)
GROUPS = (
    ("heat", "heat input", r"^(heat_input_W|friction_heat_W)$"),
    ("temperature", "peak and mean temperature per part", r"_T_(max|mean)_C$"),
    ("preload", "preload per nut after the thermal load", r"_preload_thermal_N$"),
    ("stiffness", "stiffness at the first and last load step", r"_(secant|tangent)_N_per_um_at_"),
    ("positioning", "thermal positioning error of the table", r"^table_error_"),
)


def _slug(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", path)


def plot_against(path: str, columns: list[str], title: str, df, paths: list[str], method: str) -> bytes:
    """PNG of one subplot per output column of ``df`` against the varied field ``path``; the points
    sharing the other varied fields' values are joined by a line (a grid), else shown as dots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    others = [c for c in paths if c != path]
    ok = df[df["error"] == ""]
    n, ncol = len(columns), min(4, len(columns))
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.7 * nrow), squeeze=False)
    grid = method == "grid" and bool(others)
    groups = list(ok.groupby(others, sort=True)) if grid else [((), ok)]
    for ax, col in zip(axes.ravel(), columns):
        for key, g in groups:
            g = g.sort_values(path)
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{o}={v:g}" for o, v in zip(others, key)) if grid else None
            ax.plot(g[path].to_numpy(float), g[col].to_numpy(float), "o-" if grid else "o", ms=3, lw=1, label=label)
        ax.set_title(col, fontsize=8)
        ax.set_xlabel(path, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    if grid and len(groups) <= 12:
        axes[0, 0].legend(fontsize=6)
    height = 2.7 * nrow
    fig.suptitle(title, fontsize=10, y=1 - 0.12 / height)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.5 / height, top=1 - 0.6 / height, wspace=0.3, hspace=0.6)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def plot_jobs(df, paths: list[str], spec_name: str) -> list[tuple[str, str, list, str]]:
    """(file name, varied field, columns, title) of ``sweep_<group>_vs_<field>.png`` for every
    output group and varied field (none without a successful point)."""
    if not (df["error"] == "").any():
        return []
    steps = list(dict.fromkeys(c.rsplit("_at_", 1)[1] for c in df.columns if "_tangent_N_per_um_at_" in c))
    steps = [f"_at_{s}" for s in steps] or ["-"]
    numeric = [c for c in df.columns if c not in ("point", "friction_model", "error", *paths)]
    jobs = []
    for path in paths:
        for stem, title, pattern in GROUPS:
            cols = [c for c in numeric if re.search(pattern, c) and np.isfinite(df[c].to_numpy(float)).any()]
            if stem == "stiffness":  # sweep.csv has every load step; the plots the ends of the curve
                cols = [c for c in cols if c.endswith((steps[0], steps[-1]))]
            if cols:
                jobs.append((f"sweep_{stem}_vs_{_slug(path)}.png", path, cols, f"{spec_name}: {title} against {path}"))
    return jobs


def render_plots(df, paths: list[str], method: str, spec_name: str, engine=None) -> dict:
    """File name -> PNG bytes of every plot, drawn on ``engine``'s workers when one is given."""
    jobs = plot_jobs(df, paths, spec_name)
    if engine is None:
        return {name: plot_against(path, cols, title, df, paths, method) for name, path, cols, title in jobs}
    items = [(path, cols, title) for _, path, cols, title in jobs]
    pngs = engine.map(plot_against, items, shared={"df": df, "paths": paths, "method": method}, label="plots")
    return {name: png for (name, *_), png in zip(jobs, pngs)}


def write_outputs(out, df, meta: dict, pngs: dict, inputs=()) -> None:
    """sweep.csv, the plots and sweep.json (last) into ``out``, replaced atomically."""
    from ballscrew.pipeline.outdir import atomic_output_dir

    with atomic_output_dir(out, inputs) as tmp:
        df.to_csv(tmp / "sweep.csv", index=False)
        for name, png in pngs.items():
            (tmp / name).write_bytes(png)
        meta["plots"] = sorted(pngs)
        jsonio.write(tmp / "sweep.json", meta)
