"""ballscrew.signals in-process: the handler, the deferral, and interrupts hidden by libraries."""

import os
import signal
import threading

import pytest

from ballscrew import signals
from ballscrew.cli import main


def test_sigterm_raises_terminated_and_maps_to_143():
    with signals.handling():
        with pytest.raises(signals.Terminated) as info:
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(10**6):  # the handler runs at the next bytecode boundary
                pass
    assert signals.exit_code(info.value) == 143 and signals.exit_code(KeyboardInterrupt()) == 130


def test_deferred_holds_a_signal_until_the_block_ends():
    """Also with another thread alive (the kernel may hand the signal to it: the mask of the main
    thread alone would not hold it back)."""
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    done = []
    try:
        with signals.handling():
            with pytest.raises(KeyboardInterrupt):
                with signals.deferred():
                    os.kill(os.getpid(), signal.SIGINT)
                    for _ in range(10**5):
                        pass
                    done.append("inside")  # not cut by the signal
                done.append("after")  # raised when the block ends
    finally:
        stop.set()
        other.join()
    assert done == ["inside"]


def test_a_signal_while_the_output_is_published_is_noted_not_raised(tmp_path, monkeypatch):
    """SIGTERM arriving in the rename that publishes an output folder: the folder is the new one,
    and the signal is noted, not raised (a command must not report a published output as not
    written); before the rename, the same signal stops the block and keeps the old folder."""
    from ballscrew.pipeline import outdir

    real = os.replace
    out = tmp_path / "out"

    def replace_with_a_signal(src, dst):
        if os.fspath(dst) == os.fspath(out):  # the rename that publishes the folder
            os.kill(os.getpid(), signal.SIGTERM)  # held back by the publishing block
        return real(src, dst)

    monkeypatch.setattr(outdir.os, "replace", replace_with_a_signal)
    with signals.handling():
        with outdir.atomic_output_dir(out) as tmp:
            (tmp / "result.txt").write_text("new")
        for _ in range(10**5):  # a raised signal would surface here at the latest
            pass
        assert signals.received() is not None
    assert (out / "result.txt").read_text() == "new"

    monkeypatch.setattr(outdir.os, "replace", real)
    with signals.handling():
        with pytest.raises(signals.Terminated):
            with outdir.atomic_output_dir(out) as tmp:
                (tmp / "result.txt").write_text("newer")
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(10**6):
                    pass
    assert (out / "result.txt").read_text() == "new"


def test_an_interrupt_behind_another_error_is_found():
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise ImportError("initialization failed") from ki
    except ImportError as exc:
        assert isinstance(signals.interrupt_behind(exc), KeyboardInterrupt)
    assert signals.interrupt_behind(ValueError("x")) is None


def test_a_swallowed_interrupt_stops_the_command_with_130(monkeypatch, capsys, tmp_path):
    """A library eats the KeyboardInterrupt and fails later: reported as the interrupt, not as a defect."""

    def swallowing(*a, **k):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10**6):
                pass
        except BaseException:  # a library's bare except
            pass
        raise RuntimeError("a later failure of the half-done work")

    monkeypatch.setattr("ballscrew.spec.load", swallowing)
    assert main(["cad", "x.toml", "--out", str(tmp_path / "o")]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert signals.received() is None  # nothing carried over to the callers after main
    signals.check()


def test_handlers_are_restored_after_main(tmp_path):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    main(["cad", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")])
    assert {s: signal.getsignal(s) for s in before} == before
