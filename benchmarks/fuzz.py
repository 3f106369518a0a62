"""Fuzz figures: tried / clean error / crash / hang (and solve failed, bad output) over mutated inputs.

Four groups, each with a fixed seed:

- ``spec``: mutated specs (1 to 4 fields of the reference bench set to valid, boundary or absurd
  values) through validation and the cheap stages (plausibility estimate, isothermal beam, beam on
  the 1D thermal field), in-process, each time-boxed;
- ``spec-cli``: mutated specs through ``ballscrew run`` (every stage, coarse mesh) as a
  subprocess; the outputs of a clean exit are checked (strict JSON, finite CSV numbers);
- ``measured``: mutated measurement folders (cells, headers, encodings, row counts) through
  ``load_campaign``, in-process, each time-boxed;
- ``measured-cli``: mutated measurement folders through ``ballscrew diagnose`` as a subprocess.

A *clean error* is exit 2 (an InputError) whose message names a field, file or line; a *crash*
is anything else that is not a run: a traceback, an internal error, an abort; a *hang* overruns
its time box.  Usage: ``python benchmarks/fuzz.py [--spec N] [--spec-cli N] [--measured N]
[--measured-cli N] [--seed S]``.
"""

from __future__ import annotations

import argparse
import collections
import csv
import io
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the benchmark scripts beside this one are named after the stages (beam.py): keep them off the path
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(ROOT / "tests"))

import fuzz_support as fz  # noqa: E402

HANG = "hang"
KINDS = ("ran", fz.CLEAN, fz.CRASH, HANG, fz.SOLVE_FAILED, fz.BAD_OUTPUT)


class _Timeout(BaseException):
    pass


def _alarm(signum, frame):
    raise _Timeout


def timeboxed(fn, seconds: float):
    """``fn()`` or HANG after ``seconds`` (SIGALRM; enough for the Python-level stages fuzzed here)."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        return fn()
    except _Timeout:
        return HANG, f"over {seconds:g} s"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


# --------------------------------------------------------------------------- spec mutations
def spec_value(rng: random.Random, f: fz.Field, current, valid: bool = False):
    """A value for field ``f``: near the current one, a bound, a valid draw, or an absurd value
    (``valid``: within the field's bounds, near the current value)."""
    if valid and f.kind in (float, int) and isinstance(current, (int, float)) and not isinstance(current, bool):
        lo, hi = fz.bounds(f.md)
        v = current * math.exp(rng.uniform(-1.0, 1.0)) if current else rng.uniform(0.0, 1.0)
        v = min(max(v, lo if lo is not None else -math.inf), hi if hi is not None else math.inf)
        return int(round(v)) if f.kind is int else v
    pick = rng.random()
    if f.kind in (float, int):
        if pick < 0.15:
            return rng.choice(fz.absurd_numbers() + ["text", True, None, [1.0]])
        if pick < 0.35 and fz.bound_values(f.md):
            v = rng.choice(fz.bound_values(f.md))
        elif isinstance(current, (int, float)) and not isinstance(current, bool) and current:
            v = current * math.exp(rng.uniform(-2.0, 2.0)) * (rng.choice((1, 1, 1, -1)))
        else:
            lo, hi = fz.bounds(f.md)
            v = rng.uniform(lo if lo is not None else -1e3, hi if hi is not None else 1e3)
        return int(round(v)) if f.kind is int and math.isfinite(v) else v
    if f.kind is tuple:
        n = rng.randint(0, 6)
        return [rng.choice([0.0, -500.0, 1e3, 3e3, -1e5, 1e7, float("nan")]) for _ in range(n)]
    if f.kind is bool:
        return rng.choice([True, False, "true", 1])
    names = ["", "x", "$\\foo$ | <b>", "Prüfstand Ø", "a\nb", "x" * 300, 3.0]
    return rng.choice(names + list(f.md.get("options") or []))


def mutate_spec(rng: random.Random, ref: dict, fields: list, valid: bool = False) -> tuple[dict, list[str]]:
    data, names = ref, []
    for f in rng.sample(fields, rng.randint(1, 4)):
        node = ref
        try:
            for k in f.path:
                node = node[k]
        except (KeyError, IndexError, TypeError):
            node = None
        value = fz.DELETE if rng.random() < 0.05 and not valid else spec_value(rng, f, node, valid)
        data = fz.set_path(data, f.path, value)
        names.append(fz.dotted(f.path))
    return data, names


def toml_text(data) -> str | None:
    """``data`` as TOML (None if it holds a value TOML cannot write, e.g. nan in a way tomllib rejects)."""
    lines: list[str] = []

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
        if isinstance(v, int):
            return str(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(type(v))

    def table(prefix, d):
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not _is_aot(v)}
        if prefix:
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            if v is not None:
                lines.append(f"{k} = {value(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)
            elif _is_aot(v):
                for item in v:
                    lines.append(f"[[{prefix}.{k}]]" if prefix else f"[[{k}]]")
                    lines.extend(f"{a} = {value(b)}" for a, b in item.items())

    table("", data)
    text = "\n".join(lines) + "\n"
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return None
    return text


def _is_aot(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def fuzz_spec(n: int, seed: int, timeout_s: float) -> collections.Counter:
    rng = random.Random(seed)
    ref = fz.reference_dict()
    fields = fz.spec_fields(ref)
    counts: collections.Counter = collections.Counter()
    for i in range(n):
        data, names = mutate_spec(rng, ref, fields)
        kind, detail = timeboxed(lambda d=data: fz.run_cheap(d), timeout_s)
        counts[kind] += 1
        if kind in (fz.CRASH, HANG, fz.SOLVE_FAILED, fz.BAD_OUTPUT):
            print(f"  spec #{i} {names}: {kind}: {detail[:300]}")
    return counts


# --------------------------------------------------------------------------- CLI runs
def classify_cli(proc: subprocess.CompletedProcess | None, out: Path | None) -> tuple[str, str]:
    if proc is None:
        return HANG, "timeout"
    err = proc.stderr.strip()
    if "Traceback" in err:
        return fz.CRASH, err[-400:]
    if proc.returncode == 2:
        line = err.splitlines()[-1] if err else ""
        return (fz.CLEAN, line) if ":" in line else (fz.CRASH, f"exit 2 without a named field: {err[-300:]}")
    if proc.returncode == 1:
        return (fz.CRASH if "internal error" in err else fz.SOLVE_FAILED), err[-400:]
    if proc.returncode != 0:
        return fz.CRASH, f"exit {proc.returncode}: {err[-300:]}"
    return check_outputs(out)


def check_outputs(out: Path | None) -> tuple[str, str]:
    """Every JSON strict and every CSV number finite and below 1e12 in magnitude."""
    if out is None or not out.is_dir():
        return "ran", ""
    for p in out.iterdir():
        try:
            if p.suffix == ".json" or p.name.startswith(".ballscrew"):
                json.loads(p.read_text(), parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
            elif p.suffix == ".csv":
                for row in csv.reader(io.StringIO(p.read_text())):
                    for cell in row:
                        try:
                            v = float(cell)
                        except ValueError:
                            continue
                        if not math.isfinite(v) or abs(v) > 1e12:
                            return fz.BAD_OUTPUT, f"{p.name}: {cell}"
        except ValueError as exc:
            return fz.BAD_OUTPUT, f"{p.name}: {exc}"
    return "ran", ""


def run_cli(args: list[str], timeout_s: float, env: dict) -> subprocess.CompletedProcess | None:
    try:
        return subprocess.run(
            [sys.executable, "-m", "ballscrew.cli", *args],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
    except subprocess.TimeoutExpired:
        return None


def fuzz_spec_cli(n: int, seed: int, timeout_s: float, work: Path, env: dict) -> collections.Counter:
    rng = random.Random(seed)
    ref = fz.reference_dict()
    ref["mesh"] = {"size_mm": 16.0, "nut_size_mm": 7.0}  # coarse: seconds per run
    fields = [f for f in fz.spec_fields(ref) if f.path[0] != "mesh"]
    counts: collections.Counter = collections.Counter()
    for i in range(n):
        data, names = mutate_spec(rng, ref, fields, valid=rng.random() < 0.7)
        text = toml_text(data)
        if text is None:
            continue
        spec = work / f"spec_{i}.toml"
        spec.write_text(text)
        out = work / f"out_{i}"
        args = ["run", str(spec), "--out", str(out), "--no-render", "--cache", str(work / "cache")]
        proc = run_cli(args, timeout_s, env)
        kind, detail = classify_cli(proc, out)
        counts[kind] += 1
        print(f"  run #{i} {names}: {kind} {detail[:200]}", flush=True)
        shutil.rmtree(out, ignore_errors=True)
    return counts


# --------------------------------------------------------------------------- measurement mutations
def _good_campaign(work: Path) -> Path:
    from ballscrew import spec as spec_mod
    from ballscrew.gap.measurements import write_campaign
    from ballscrew.gap.synth import synthesize

    folder = work / "campaign"
    if not folder.exists():
        write_campaign(folder, synthesize(spec_mod.load(fz.REF), None, seed=0, backend="1d").campaign)
    return folder


CELLS = ["", "nan", "inf", "-1", "0", "1e-300", "1e300", "abc", "1,5", '"q"', "\x00", "é", "12 mm", "-0", "1e5"]
FILES = ("load_displacement.csv", "temperatures.csv", "friction_torque.csv", "tests.toml")


def mutate_folder(rng: random.Random, src: Path, dst: Path, valid: bool = False) -> str:
    """Copy ``src`` to ``dst`` and damage one file (``valid``: a change that keeps the folder valid)."""
    shutil.copytree(src, dst)
    name = rng.choice(FILES)
    p = dst / name
    if not p.exists():
        return f"{name}: absent"
    raw = p.read_bytes()
    if valid:
        how = rng.choice(["bom", "crlf"])
        p.write_bytes(b"\xef\xbb\xbf" + raw if how == "bom" else raw.replace(b"\n", b"\r\n"))
        return f"{name}: {how}"
    how = rng.randrange(9)
    if name == "tests.toml":
        text = raw.decode()
        keys = ["ambient_C", "rpm", "heat_pad_W", "nut_position_mm", "kind", "id"]
        key = rng.choice(keys)
        val = rng.choice(["1e9", "-1e6", "nan", "inf", '"x"', "0", "1e-300", "true", "[1]", '"static"'])
        lines = text.splitlines()
        i = rng.randrange(len(lines))
        lines.insert(i + 1 if lines[i].startswith("[[") else i, f"{key} = {val}")
        p.write_text("\n".join(lines) + "\n")
        return f"tests.toml: {key} = {val} near line {i + 1}"
    rows = raw.decode().splitlines()
    if how == 0:  # a cell
        r, c = rng.randrange(1, len(rows)), rng.randrange(len(rows[0].split(",")))
        cells = rows[r].split(",")
        cells[c % len(cells)] = rng.choice(CELLS)
        rows[r] = ",".join(cells)
    elif how == 1:  # the header
        cells = rows[0].split(",")
        cells[rng.randrange(len(cells))] = rng.choice(["", "x", cells[0], cells[-1].upper()])
        rows[0] = ",".join(cells)
    elif how == 2:  # a duplicated row
        rows.append(rows[rng.randrange(1, len(rows))])
    elif how == 3:  # many rows
        rows += rows[1:] * (rng.choice([10, 100, 3000]))
    elif how == 4:  # bytes that are not UTF-8, or a BOM
        p.write_bytes(rng.choice([b"\xef\xbb\xbf" + raw, raw[:20] + b"\xff\xfe" + raw[20:]]))
        return f"{name}: encoding"
    elif how == 5:  # a quoted newline
        r = rng.randrange(1, len(rows))
        cells = rows[r].split(",")
        cells[1] = f'"{cells[1]}\n{cells[1]}"'
        rows[r] = ",".join(cells)
    elif how == 6:
        rows = rows[:1]
    elif how == 7:
        rows[rng.randrange(1, len(rows))] += ",extra"
    else:
        p.write_bytes(b"")
        return f"{name}: empty"
    p.write_text("\n".join(rows) + "\n")
    return f"{name}: mutation {how}"


def fuzz_measured(n: int, seed: int, timeout_s: float, work: Path) -> collections.Counter:
    from ballscrew import spec as spec_mod
    from ballscrew.errors import InputError
    from ballscrew.gap.measurements import load_campaign

    s = spec_mod.load(fz.REF)
    good = _good_campaign(work)
    rng = random.Random(seed)
    counts: collections.Counter = collections.Counter()

    def load(folder):
        try:
            load_campaign(folder, s)
        except InputError as exc:
            return fz.CLEAN, str(exc)
        except Exception as exc:
            return fz.CRASH, f"{type(exc).__name__}: {exc}"
        return "ran", ""

    for i in range(n):
        folder = work / f"m_{i}"
        what = mutate_folder(rng, good, folder)
        kind, detail = timeboxed(lambda f=folder: load(f), timeout_s)
        counts[kind] += 1
        if kind not in ("ran", fz.CLEAN):
            print(f"  measured #{i} {what}: {kind}: {detail[:300]}")
        shutil.rmtree(folder, ignore_errors=True)
    return counts


def fuzz_measured_cli(n: int, seed: int, timeout_s: float, work: Path, env: dict) -> collections.Counter:
    good = _good_campaign(work)
    rng = random.Random(seed)
    counts: collections.Counter = collections.Counter()
    for i in range(n):
        folder = work / f"mc_{i}"
        what = mutate_folder(rng, good, folder, valid=i % 2 == 0)
        out = work / f"rep_{i}"
        args = ["diagnose", str(fz.REF), "--measured", str(folder), "--out", str(out), "--backend", "1d"]
        proc = run_cli([*args, "--no-heldout", "--no-plots"], timeout_s, env)
        kind, detail = classify_cli(proc, out)
        counts[kind] += 1
        print(f"  diagnose #{i} {what}: {kind} {detail[:200]}", flush=True)
        shutil.rmtree(folder, ignore_errors=True)
        shutil.rmtree(out, ignore_errors=True)
    return counts


def show(name: str, counts: collections.Counter, seconds: float) -> None:
    tried = sum(counts.values())
    others = ", ".join(f"{k} {counts[k]}" for k in (fz.SOLVE_FAILED, fz.BAD_OUTPUT) if counts[k])
    print(
        f"{name:<13} tried {tried:5d} | ran {counts['ran']:5d} | clean error {counts[fz.CLEAN]:5d} | "
        f"crash {counts[fz.CRASH]:3d} | hang {counts[HANG]:3d}"
        + (f" | {others}" if others else "")
        + f" ({seconds:.0f} s)"
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--spec", type=int, default=2000, help="mutated specs through the cheap stages")
    p.add_argument("--spec-cli", type=int, default=20, help="mutated specs through `ballscrew run`")
    p.add_argument("--measured", type=int, default=2000, help="mutated measurement folders through load_campaign")
    p.add_argument("--measured-cli", type=int, default=6, help="mutated measurement folders through `diagnose`")
    p.add_argument("--seed", type=int, default=14)
    args = p.parse_args(argv)
    import logging

    logging.disable(logging.WARNING)
    env = dict(os.environ, CI="1", OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    results = {}
    with tempfile.TemporaryDirectory(prefix="ballscrew-fuzz-") as tmp:
        work = Path(tmp)
        env["TMPDIR"] = str(work)
        for name, fn in (
            ("spec", lambda: fuzz_spec(args.spec, args.seed, 30.0)),
            ("spec-cli", lambda: fuzz_spec_cli(args.spec_cli, args.seed, 300.0, work, env)),
            ("measured", lambda: fuzz_measured(args.measured, args.seed, 30.0, work)),
            ("measured-cli", lambda: fuzz_measured_cli(args.measured_cli, args.seed, 300.0, work, env)),
        ):
            t0 = time.perf_counter()
            results[name] = (fn(), time.perf_counter() - t0)
    print()
    for name, (counts, seconds) in results.items():
        show(name, counts, seconds)
    bad = sum(c[k] for c, _ in results.values() for k in (fz.CRASH, HANG, fz.BAD_OUTPUT))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
