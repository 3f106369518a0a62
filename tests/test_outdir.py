"""Output folders (issue 14.1, 14.9, 14.11): replaced atomically and only when they are ours.

An error or an interrupt leaves the old folder intact; a file, a folder of the user's, an input or
the current folder is refused (OutputError, exit 2) and left byte-identical; concurrent writers of
one folder take turns; the new folder has the mode of a plain mkdir.
"""

import multiprocessing
import os
import subprocess
import sys

import pytest

from ballscrew import scratch
from ballscrew.pipeline.outdir import MARKER, OutputError, atomic_output_dir, check_target, register_file


def _siblings(tmp_path):
    return sorted(p.name for p in tmp_path.iterdir())


def snapshot(root):
    """{relative path: bytes} of every file under ``root`` (a folder) or of ``root`` (a file)."""
    if root.is_file():
        return {".": root.read_bytes()}
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _previous(out, text="old"):
    with atomic_output_dir(out) as tmp:
        (tmp / "old.txt").write_text(text)
    return out


def test_success_replaces_previous(tmp_path):
    out = _previous(tmp_path / "out")
    with atomic_output_dir(out) as tmp:
        (tmp / "new.txt").write_text("new")
        assert not (out / "new.txt").exists()  # nothing visible before the end
    assert (out / "new.txt").read_text() == "new"
    assert not (out / "old.txt").exists()
    assert _siblings(tmp_path) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "new.txt"]


def test_an_empty_folder_is_replaced(tmp_path):
    (tmp_path / "out").mkdir()
    with atomic_output_dir(tmp_path / "out") as tmp:
        (tmp / "a").write_text("a")
    assert (tmp_path / "out" / "a").read_text() == "a"


@pytest.mark.parametrize("exc", [RuntimeError("stage failed"), KeyboardInterrupt()])
def test_failure_keeps_previous_and_leaves_no_partial(tmp_path, exc):
    out = _previous(tmp_path / "out")
    before = snapshot(out)
    with pytest.raises(type(exc)):
        with atomic_output_dir(out) as tmp:
            (tmp / "half.txt").write_text("half")
            raise exc
    assert snapshot(out) == before
    assert _siblings(tmp_path) == ["out"]


def test_failure_without_previous_leaves_nothing(tmp_path):
    with pytest.raises(ValueError):
        with atomic_output_dir(tmp_path / "fresh") as tmp:
            (tmp / "x").write_text("x")
            raise ValueError("bad")
    assert _siblings(tmp_path) == []


def _user_folder(tmp_path):
    d = tmp_path / "mine"
    (d / "sub").mkdir(parents=True)
    (d / "notes.txt").write_text("my notes")
    (d / "sub" / "data.csv").write_text("1,2\n")
    return d


def _refused(target, inputs=(), match=None):
    before = snapshot(target) if target.exists() else None
    with pytest.raises(OutputError, match=match):
        with atomic_output_dir(target, inputs) as tmp:
            (tmp / "x").write_text("x")
    assert (snapshot(target) if target.exists() else None) == before


def test_a_folder_of_the_users_is_refused(tmp_path):
    _refused(_user_folder(tmp_path), match="notes.txt")


def test_a_previous_output_with_a_file_added_is_refused(tmp_path):
    out = _previous(tmp_path / "out")
    (out / "my_analysis.py").write_text("print(1)")
    _refused(out, match="my_analysis.py")


def test_a_file_is_refused(tmp_path):
    f = tmp_path / "summary.json"
    f.write_text("{}")
    _refused(f, match="is a file")


def test_a_folder_holding_an_input_is_refused_even_if_ours(tmp_path):
    out = _previous(tmp_path / "out")
    spec = out / "old.txt"  # e.g. a spec kept in a previous output folder
    _refused(out, inputs=(spec,), match="input")
    _refused(tmp_path, inputs=(spec,), match="input")


def test_the_current_folder_and_its_parents_are_refused(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for target in (work, tmp_path):
        with pytest.raises(OutputError, match="current folder"):
            check_target(target)
    with pytest.raises(OutputError, match="current folder"):
        check_target(".")


def test_a_folder_that_cannot_be_written_is_refused_first(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root writes everywhere; test_not_writable_is_refused patches os.access instead")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="not writable"):
            check_target(ro / "out")
    finally:
        ro.chmod(0o755)


def test_not_writable_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "access", lambda p, mode: False)
    with pytest.raises(OutputError, match="not writable"):
        check_target(tmp_path / "out")


def test_mode_follows_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        with atomic_output_dir(tmp_path / "out") as tmp:
            (tmp / "x").write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o750


def test_a_rendered_view_joins_the_marker(tmp_path):
    out = _previous(tmp_path / "out")
    (out / "view.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    register_file(out / "view.png")
    check_target(out)  # still ours


def test_stale_temporaries_of_a_killed_writer_are_swept(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    tag = scratch.tag().replace(f"p{os.getpid()}.", f"p{dead.pid}.")
    stale = [tmp_path / f".out.tmp-{tag}abc", tmp_path / f".out.old-{tag}def"]
    for p in stale:
        p.mkdir()
        (p / "half.vtu").write_text("x")
    alive = tmp_path / f".out.tmp-{scratch.tag()}zzz"  # a live writer's (our own pid): kept
    alive.mkdir()
    _previous(tmp_path / "out")
    assert _siblings(tmp_path) == [alive.name, "out"]


def _writer(args):
    target, n, k = args
    failures = 0
    for i in range(n):
        try:
            with atomic_output_dir(target) as tmp:
                (tmp / "a.txt").write_text(f"{k}-{i}")
                (tmp / "b.txt").write_text(f"{k}-{i}")
        except Exception:
            failures += 1
    return failures


def test_concurrent_writers_take_turns(tmp_path):
    """Issue 14.9: 4 processes replacing one folder: every write lands, no stray folder stays."""
    target = tmp_path / "out"
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(4) as pool:
        failures = pool.map(_writer, [(target, 100, k) for k in range(4)])
    assert failures == [0, 0, 0, 0]
    assert _siblings(tmp_path) == ["out"]
    a, b = ((target / n).read_text() for n in ("a.txt", "b.txt"))
    assert a == b  # one writer's folder, whole


def test_a_run_output_of_an_earlier_version_without_marker_is_replaced(tmp_path):
    """Outputs written before the marker existed: all files of the run's set, summary.json naming ballscrew."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"heat_input_W": 15.0, "versions": {"ballscrew": "0.1.0"}}')
    (out / "stiffness.csv").write_text("case\n")
    check_target(out)
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="notes.txt"):
        check_target(out)
    (out / "notes.txt").unlink()
    (out / "summary.json").write_text('{"versions": {}}')  # not ours
    with pytest.raises(OutputError, match="summary.json"):
        check_target(out)
