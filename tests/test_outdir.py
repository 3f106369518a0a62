"""The output folder is replaced atomically: an error or an interrupt leaves the old one intact."""

import pytest

from ballscrew.pipeline.outdir import atomic_output_dir


def _siblings(tmp_path):
    return sorted(p.name for p in tmp_path.iterdir())


def test_success_replaces_previous(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with atomic_output_dir(out) as tmp:
        (tmp / "new.txt").write_text("new")
        assert not (out / "new.txt").exists()  # nothing visible before the end
    assert (out / "new.txt").read_text() == "new"
    assert not (out / "old.txt").exists()
    assert _siblings(tmp_path) == ["out"]


@pytest.mark.parametrize("exc", [RuntimeError("stage failed"), KeyboardInterrupt()])
def test_failure_keeps_previous_and_leaves_no_partial(tmp_path, exc):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(type(exc)):
        with atomic_output_dir(out) as tmp:
            (tmp / "half.txt").write_text("half")
            raise exc
    assert (out / "old.txt").read_text() == "old"
    assert _siblings(tmp_path) == ["out"]


def test_failure_without_previous_leaves_nothing(tmp_path):
    with pytest.raises(ValueError):
        with atomic_output_dir(tmp_path / "fresh") as tmp:
            (tmp / "x").write_text("x")
            raise ValueError("bad")
    assert _siblings(tmp_path) == []
