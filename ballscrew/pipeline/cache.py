"""Content-addressed stage cache.

A stage's key is the hash of exactly the spec sections it reads (plus a per-stage code version),
so a rerun with an unchanged spec reuses the mesh and the field, and a changed load step reuses
everything up to the beam.  Entries are written atomically (temporary folder, then rename).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections import OrderedDict
from pathlib import Path

from ballscrew.spec._fields import to_dict

# bump when a stage's numerics change so stale entries are not reused
STAGE_VERSIONS = {"mesh": 1, "thermal": 2}

MESH_SECTIONS = (
    "screw",
    "balls",
    "nut1",
    "nut2",
    "spacer",
    "table",
    "bearing_fixed",
    "bearing_floating",
    "mesh",
    "thermal",
    "operation",
)
THERMAL_SECTIONS = (
    "screw",
    "balls",
    "nut1",
    "nut2",
    "spacer",
    "table",
    "bearing_fixed",
    "bearing_floating",
    "mesh",
    "thermal",
    "operation",
    "materials",
    "contact",
    "preload",
)


def default_cache_dir() -> Path:
    env = os.environ.get("BALLSCREW_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ballscrew"


def stage_key(spec, stage: str, sections: tuple[str, ...]) -> str:
    data = to_dict(spec)
    if stage == "mesh":
        # the mesh depends on where faces split (stroke) and which pairs are bonded, not on rpm etc.
        op = data.get("operation", {})
        data["operation"] = {"stroke_mm": op.get("stroke_mm")}
        th = data.get("thermal", {})
        data["thermal"] = {
            k: v
            for k, v in th.items()
            if k.endswith("_conductance_W_per_m2K") and k != "nut_screw_conductance_W_per_m2K"
        }
    payload = {"stage": stage, "version": STAGE_VERSIONS[stage], "spec": {k: data.get(k) for k in sections}}
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


class StageCache:
    """Folder-per-entry cache: ``root/<stage>/<key>/``.

    ``keep_loaded``: :meth:`load` keeps the objects it loaded last (a study runs many points on
    one mesh in one process); they are shared, not copied, so a caller must not modify them.
    """

    KEEP = 2  # loaded objects kept with keep_loaded

    def __init__(self, root: str | Path | None, keep_loaded: bool = False):
        self.root = Path(root) if root is not None else None
        self.keep_loaded = keep_loaded
        self._loaded: OrderedDict = OrderedDict()

    def load(self, entry: Path, loader):
        """``loader(entry)``; with ``keep_loaded`` the object loaded before from ``entry``."""
        if not self.keep_loaded:
            return loader(entry)
        key = str(entry)
        if key not in self._loaded:
            self._loaded[key] = loader(entry)
            while len(self._loaded) > self.KEEP:
                self._loaded.popitem(last=False)
        self._loaded.move_to_end(key)
        return self._loaded[key]

    def lookup(self, stage: str, key: str) -> Path | None:
        if self.root is None:
            return None
        p = self.root / stage / key
        return p if (p / "COMPLETE").exists() else None

    def store(self, stage: str, key: str, write) -> Path | None:
        """Call ``write(folder)`` into a temporary folder and publish it as the entry.

        Several processes may share the cache (the workers of a study): a complete entry of the
        same key is never replaced, as another process may be reading it and the key fixes its
        content; the first one published wins and the others discard theirs.
        """
        if self.root is None:
            return None
        final = self.root / stage / key
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=final.parent))
        try:
            write(tmp)
            (tmp / "COMPLETE").write_text("ok\n")
            if not (final / "COMPLETE").exists():
                if final.exists():  # an incomplete leftover
                    shutil.rmtree(final, ignore_errors=True)
                try:
                    os.replace(tmp, final)
                except OSError:
                    if not (final / "COMPLETE").exists():
                        raise
                    # published by another process in the meantime
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        shutil.rmtree(tmp, ignore_errors=True)
        return final
