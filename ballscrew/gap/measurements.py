"""The measurement folder of DESIGN 4.1 loaded into validated tables.

```
tests.toml            [[test]] id, kind ("static" | "thermal"), ambient_C, rpm,
                      heat_pad_W (optional), nut_position_mm (optional), note (optional)
load_displacement.csv test_id, force_N, displacement_um, std_um
temperatures.csv      test_id, sensor, component, x_mm, T_C, std_C
                      y_mm, z_mm (optional: the sensor's point on the part's surface)
friction_torque.csv   rpm, torque_Nm                         (optional)
```

tests.toml may hold a ``[sensors]`` table with the keys of the spec's (``displacement``,
``temperature``): the bench's sensor layout for this campaign, replacing the spec's.

Every defect raises :class:`~gap.errors.MeasurementError` naming file, line and column.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import MeasurementError

TESTS_FILE = "tests.toml"
DISP_FILE = "load_displacement.csv"
TEMP_FILE = "temperatures.csv"
TORQUE_FILE = "friction_torque.csv"

DISP_COLUMNS = ("test_id", "force_N", "displacement_um", "std_um")
TEMP_COLUMNS = ("test_id", "sensor", "component", "x_mm", "T_C", "std_C")
TEMP_POINT_COLUMNS = ("y_mm", "z_mm")  # optional
TORQUE_COLUMNS = ("rpm", "torque_Nm")
KINDS = ("static", "thermal")


@dataclass(frozen=True)
class TestPoint:
    """One test of the campaign: its operating point."""

    id: str
    kind: str
    ambient_C: float
    rpm: float
    heat_pad_W: float = 0.0
    nut_position_mm: float | None = None
    note: str = ""


@dataclass(frozen=True)
class DisplacementTable:
    """Load steps, shape (n,) each; ``test_id`` strings, the rest floats."""

    test_id: np.ndarray
    force_N: np.ndarray
    displacement_um: np.ndarray
    std_um: np.ndarray

    def __len__(self) -> int:
        return len(self.test_id)


@dataclass(frozen=True)
class TemperatureTable:
    """Temperature readings, shape (m,) each; ``y_mm``, ``z_mm`` NaN where the row gives no point."""

    test_id: np.ndarray
    sensor: np.ndarray
    component: np.ndarray
    x_mm: np.ndarray
    T_C: np.ndarray
    std_C: np.ndarray
    y_mm: np.ndarray | None = None
    z_mm: np.ndarray | None = None

    def __post_init__(self):
        for name in TEMP_POINT_COLUMNS:
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(len(self.test_id), np.nan))

    def __len__(self) -> int:
        return len(self.test_id)

    def rows(self, mask) -> "TemperatureTable":
        return TemperatureTable(*(getattr(self, f)[mask] for f in TEMP_COLUMNS + TEMP_POINT_COLUMNS))


@dataclass(frozen=True)
class Campaign:
    """A validated measurement campaign."""

    tests: tuple[TestPoint, ...]
    displacement: DisplacementTable
    temperatures: TemperatureTable
    friction_rpm: np.ndarray | None = None
    friction_torque_Nm: np.ndarray | None = None
    sensors: object | None = None  # the bench's sensor layout (tests.toml [sensors]); None: the spec's

    @property
    def has_temperatures(self) -> tuple[str, ...]:
        """Ids of the tests with at least one temperature reading."""
        return tuple(t for t in self.test_ids if np.any(self.temperatures.test_id == t))

    @property
    def test_ids(self) -> tuple[str, ...]:
        return tuple(t.id for t in self.tests)

    def test(self, test_id: str) -> TestPoint:
        for t in self.tests:
            if t.id == test_id:
                return t
        raise KeyError(test_id)

    def without(self, test_id: str) -> "Campaign":
        """The campaign with one test (its rows included) left out."""
        return self.subset([t for t in self.test_ids if t != test_id])

    def subset(self, test_ids) -> "Campaign":
        keep = set(test_ids)
        d, t = self.displacement, self.temperatures
        md = np.isin(d.test_id, list(keep))
        mt = np.isin(t.test_id, list(keep))
        return Campaign(
            tests=tuple(x for x in self.tests if x.id in keep),
            displacement=DisplacementTable(*(getattr(d, f)[md] for f in DISP_COLUMNS)),
            temperatures=t.rows(mt),
            friction_rpm=self.friction_rpm,
            friction_torque_Nm=self.friction_torque_Nm,
            sensors=self.sensors,
        )


# --------------------------------------------------------------------------- reading
def _read_csv(path: Path, columns: tuple[str, ...]) -> list[tuple[int, dict]]:
    """Rows as (line number, {column: text}); checks the header names every column."""
    name = path.name
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MeasurementError(name, None, None, f"file missing from {path.parent}") from None
    reader = csv.reader(text.splitlines())
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise MeasurementError(name, 1, None, f"empty file; expected header {','.join(columns)}") from None
    for c in columns:
        if c not in header:
            raise MeasurementError(name, 1, c, f"missing column; header is {header}, required {list(columns)}")
    rows = []
    for lineno, cells in enumerate(reader, start=2):
        if not cells or all(not c.strip() for c in cells):
            continue
        if len(cells) != len(header):
            raise MeasurementError(name, lineno, None, f"{len(cells)} cells, header has {len(header)}")
        rows.append((lineno, {h: c.strip() for h, c in zip(header, cells)}))
    if not rows:
        raise MeasurementError(name, None, None, "no data rows")
    return rows


def _number(
    name: str, lineno: int, column: str, text: str, *, ge: float | None = None, gt: float | None = None
) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MeasurementError(name, lineno, column, f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise MeasurementError(name, lineno, column, f"{text!r} is not finite; a finite number is required")
    if ge is not None and value < ge:
        raise MeasurementError(name, lineno, column, f"{value} is negative; must be >= {ge}")
    if gt is not None and value <= gt:
        raise MeasurementError(name, lineno, column, f"{value} must be > {gt}")
    return value


def _read_tests(folder: Path) -> tuple[tuple[TestPoint, ...], dict | None]:
    path = folder / TESTS_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MeasurementError(TESTS_FILE, None, None, f"file missing from {folder}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MeasurementError(TESTS_FILE, None, None, f"not valid TOML: {exc}") from exc
    # line of the n-th [[test]] header, for error messages
    all_lines = text.splitlines()
    lines = [i for i, ln in enumerate(all_lines, start=1) if ln.strip().startswith("[[test]]")]

    def key_line(block: int, key: str) -> int | None:
        """Line of ``key = ...`` inside the block-th [[test]] table (its header line if absent)."""
        if block >= len(lines):
            return None
        end = lines[block + 1] if block + 1 < len(lines) else len(all_lines) + 1
        for i in range(lines[block], end):
            if all_lines[i - 1].split("=", 1)[0].strip() == key:
                return i
        return lines[block]

    unknown = sorted(set(data) - {"test", "sensors"})
    if unknown:
        raise MeasurementError(TESTS_FILE, None, unknown[0], "unknown top-level key; allowed: [[test]], [sensors]")
    entries = data.get("test")
    if not isinstance(entries, list) or not entries:
        raise MeasurementError(TESTS_FILE, None, "test", "no [[test]] tables; at least one is required")
    tests, seen = [], {}
    allowed = {"id", "kind", "ambient_C", "rpm", "heat_pad_W", "nut_position_mm", "note"}
    for i, e in enumerate(entries):
        ln = lines[i] if i < len(lines) else None
        for key in e:
            if key not in allowed:
                raise MeasurementError(TESTS_FILE, key_line(i, key), key, f"unknown key; allowed {sorted(allowed)}")
        for key in ("id", "kind", "ambient_C", "rpm"):
            if key not in e:
                raise MeasurementError(TESTS_FILE, ln, key, "missing; id, kind, ambient_C and rpm are required")
        tid = e["id"]
        if not isinstance(tid, str) or not tid.strip():
            raise MeasurementError(TESTS_FILE, key_line(i, "id"), "id", f"{tid!r}: a non-empty string is required")
        if tid in seen:
            raise MeasurementError(
                TESTS_FILE, key_line(i, "id"), "id", f"duplicate test id {tid!r} (first at line {seen[tid]})"
            )
        seen[tid] = ln
        if e["kind"] not in KINDS:
            raise MeasurementError(TESTS_FILE, key_line(i, "kind"), "kind", f"{e['kind']!r}; allowed {KINDS}")
        vals = {}
        for key, lo in (("ambient_C", None), ("rpm", 0.0), ("heat_pad_W", 0.0), ("nut_position_mm", None)):
            if key not in e:
                continue
            v = e[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise MeasurementError(TESTS_FILE, key_line(i, key), key, f"{v!r} is not a finite number")
            if lo is not None and v < lo:
                raise MeasurementError(TESTS_FILE, key_line(i, key), key, f"{v} is negative; must be >= {lo}")
            vals[key] = float(v)
        tests.append(
            TestPoint(
                id=tid,
                kind=e["kind"],
                ambient_C=vals["ambient_C"],
                rpm=vals["rpm"],
                heat_pad_W=vals.get("heat_pad_W", 0.0),
                nut_position_mm=vals.get("nut_position_mm"),
                note=str(e.get("note", "")),
            )
        )
    return tuple(tests), data.get("sensors")


def _campaign_sensors(table, spec, text_lines):
    """The [sensors] table of tests.toml validated as the spec's (MeasurementError naming the key)."""
    from ballscrew.spec import SpecError
    from ballscrew.spec._fields import from_dict
    from ballscrew.spec.model import Sensors

    line = next((i for i, ln in enumerate(text_lines, start=1) if ln.strip().startswith("[sensors")), None)
    try:
        sensors = from_dict(Sensors, table, "sensors")
        spec.replace(sensors=sensors)
    except SpecError as exc:
        raise MeasurementError(TESTS_FILE, line, exc.field, str(exc)) from None
    return sensors


def _point(ln: int, r: dict) -> tuple[float, float]:
    """(y_mm, z_mm) of a temperatures.csv row; NaN when both cells are empty or absent."""
    cells = [r.get(c, "") for c in TEMP_POINT_COLUMNS]
    if not any(cells):
        return (float("nan"), float("nan"))
    if not all(cells):
        missing = TEMP_POINT_COLUMNS[cells.index("")]
        raise MeasurementError(TEMP_FILE, ln, missing, "y_mm and z_mm go together; give both or neither")
    return tuple(_number(TEMP_FILE, ln, c, v) for c, v in zip(TEMP_POINT_COLUMNS, cells))


def load_campaign(folder: str | Path, spec) -> Campaign:
    """Read and validate the measurement folder ``folder`` against ``spec``.

    Parameters
    ----------
    folder : path
        the measurement folder (DESIGN 4.1).
    spec : spec.Spec
        components named in ``temperatures.csv`` must be solids of this spec.

    Raises
    ------
    MeasurementError
        naming file, line and column of the first defect: unknown test id, component not in the
        spec, missing column, NaN or non-numeric cell, negative or zero std, duplicate row.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise MeasurementError(str(folder), None, None, "measurement folder does not exist")
    tests, sensor_table = _read_tests(folder)
    sensors = None
    if sensor_table is not None:
        sensors = _campaign_sensors(sensor_table, spec, (folder / TESTS_FILE).read_text(encoding="utf-8").splitlines())
    ids = {t.id for t in tests}
    parts = set(spec.parts)

    rows = _read_csv(folder / DISP_FILE, DISP_COLUMNS)
    d = {c: [] for c in DISP_COLUMNS}
    seen: dict[tuple, int] = {}
    for ln, r in rows:
        if r["test_id"] not in ids:
            raise MeasurementError(
                DISP_FILE, ln, "test_id", f"unknown test id {r['test_id']!r}; tests.toml has {sorted(ids)}"
            )
        f = _number(DISP_FILE, ln, "force_N", r["force_N"])
        u = _number(DISP_FILE, ln, "displacement_um", r["displacement_um"])
        s = _number(DISP_FILE, ln, "std_um", r["std_um"], ge=0.0, gt=0.0)
        key = (r["test_id"], f)
        if key in seen:
            raise MeasurementError(
                DISP_FILE, ln, "force_N", f"duplicate row for test {key[0]!r} at {f} N (first at line {seen[key]})"
            )
        seen[key] = ln
        for c, v in zip(DISP_COLUMNS, (r["test_id"], f, u, s)):
            d[c].append(v)

    rows = _read_csv(folder / TEMP_FILE, TEMP_COLUMNS)
    t = {c: [] for c in TEMP_COLUMNS + TEMP_POINT_COLUMNS}
    seen = {}
    for ln, r in rows:
        if r["test_id"] not in ids:
            raise MeasurementError(
                TEMP_FILE, ln, "test_id", f"unknown test id {r['test_id']!r}; tests.toml has {sorted(ids)}"
            )
        if not r["sensor"]:
            raise MeasurementError(TEMP_FILE, ln, "sensor", "empty sensor name")
        if r["component"] not in parts:
            raise MeasurementError(
                TEMP_FILE, ln, "component", f"{r['component']!r} is not a solid of the spec; allowed {sorted(parts)}"
            )
        x = _number(TEMP_FILE, ln, "x_mm", r["x_mm"])
        lo, hi = spec.part_range_mm(r["component"])
        if not lo - 1e-9 <= x <= hi + 1e-9:
            raise MeasurementError(TEMP_FILE, ln, "x_mm", f"{x} mm lies outside {r['component']} ({lo}..{hi} mm)")
        T = _number(TEMP_FILE, ln, "T_C", r["T_C"], ge=-273.15)
        s = _number(TEMP_FILE, ln, "std_C", r["std_C"], ge=0.0, gt=0.0)
        key = (r["test_id"], r["sensor"])
        if key in seen:
            raise MeasurementError(
                TEMP_FILE,
                ln,
                "sensor",
                f"duplicate row for test {key[0]!r}, sensor {key[1]!r} (first at line {seen[key]})",
            )
        seen[key] = ln
        for c, v in zip(
            TEMP_COLUMNS + TEMP_POINT_COLUMNS, (r["test_id"], r["sensor"], r["component"], x, T, s, *_point(ln, r))
        ):
            t[c].append(v)

    fr = fm = None
    if (folder / TORQUE_FILE).exists():
        rows = _read_csv(folder / TORQUE_FILE, TORQUE_COLUMNS)
        pairs, seen = [], {}
        for ln, r in rows:
            n = _number(TORQUE_FILE, ln, "rpm", r["rpm"], ge=0.0)
            m = _number(TORQUE_FILE, ln, "torque_Nm", r["torque_Nm"], ge=0.0)
            if n in seen:
                raise MeasurementError(TORQUE_FILE, ln, "rpm", f"duplicate row at {n} rpm (first at line {seen[n]})")
            seen[n] = ln
            pairs.append((n, m))
        pairs.sort()
        fr = np.array([p[0] for p in pairs])
        fm = np.array([p[1] for p in pairs])

    for tp in tests:
        if tp.id not in d["test_id"]:
            raise MeasurementError(DISP_FILE, None, "test_id", f"no load steps for test {tp.id!r}")

    return Campaign(
        tests=tests,
        displacement=DisplacementTable(
            np.array(d["test_id"], dtype=object), *(np.array(d[c], dtype=float) for c in DISP_COLUMNS[1:])
        ),
        temperatures=TemperatureTable(
            np.array(t["test_id"], dtype=object),
            np.array(t["sensor"], dtype=object),
            np.array(t["component"], dtype=object),
            *(np.array(t[c], dtype=float) for c in TEMP_COLUMNS[3:] + TEMP_POINT_COLUMNS),
        ),
        friction_rpm=fr,
        friction_torque_Nm=fm,
        sensors=sensors,
    )


# --------------------------------------------------------------------------- writing
def write_campaign(folder: str | Path, campaign: Campaign) -> None:
    """Write ``campaign`` as a measurement folder (the inverse of :func:`load_campaign`)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lines = []
    for t in campaign.tests:
        lines.append("[[test]]")
        lines.append(f'id = "{t.id}"')
        lines.append(f'kind = "{t.kind}"')
        lines.append(f"ambient_C = {t.ambient_C!r}")
        lines.append(f"rpm = {t.rpm!r}")
        if t.heat_pad_W:
            lines.append(f"heat_pad_W = {t.heat_pad_W!r}")
        if t.nut_position_mm is not None:
            lines.append(f"nut_position_mm = {t.nut_position_mm!r}")
        if t.note:
            lines.append(f'note = "{t.note}"')
        lines.append("")
    if campaign.sensors is not None:
        lines += _toml_sensors(campaign.sensors)
    (folder / TESTS_FILE).write_text("\n".join(lines), encoding="utf-8")

    def _write(name, columns, table, fmt):
        with open(folder / name, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(columns)
            for i in range(len(table)):
                w.writerow([f(getattr(table, c)[i]) for c, f in zip(columns, fmt)])

    g = lambda v: f"{float(v):.6g}"  # noqa: E731
    s = str
    _write(DISP_FILE, DISP_COLUMNS, campaign.displacement, (s, g, lambda v: f"{float(v):.5f}", g))
    tt = campaign.temperatures
    fmt = (s, s, s, g, lambda v: f"{float(v):.4f}", g)
    if np.any(np.isfinite(tt.y_mm)):
        _write(TEMP_FILE, TEMP_COLUMNS + TEMP_POINT_COLUMNS, tt, fmt + (lambda v: "" if np.isnan(v) else g(v),) * 2)
    else:
        _write(TEMP_FILE, TEMP_COLUMNS, tt, fmt)
    if campaign.friction_rpm is not None:
        with open(folder / TORQUE_FILE, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(TORQUE_COLUMNS)
            for n, m in zip(campaign.friction_rpm, campaign.friction_torque_Nm):
                w.writerow([g(n), f"{float(m):.6g}"])


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(float(v))


def _toml_sensors(sensors) -> list[str]:
    """The [sensors] table of tests.toml for a :class:`~ballscrew.spec.model.Sensors`."""
    from ballscrew.spec._fields import to_dict

    data = to_dict(sensors)
    lines = ["[sensors.displacement]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in data.get("displacement", {}).items()]
    for s in data.get("temperature", []):
        lines += ["", "[[sensors.temperature]]"] + [f"{k} = {_toml_value(v)}" for k, v in s.items()]
    return lines + [""]
