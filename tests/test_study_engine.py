"""The engine's own LocalCluster: a worker that closes normally leaves its process without the
interpreter's teardown (:mod:`ballscrew.studies.quick_exit`), and loses nothing doing so."""

import os


def _register_teardown_marker(path: str, text: str) -> int:
    import atexit
    from pathlib import Path

    atexit.register(Path(path).write_text, "teardown ran")  # runs only if the interpreter tears down
    print(text)
    return os.getpid()


def test_a_closing_worker_skips_the_teardown_keeps_its_output_and_ends(tmp_path, capfd):
    from ballscrew.studies.engine import Engine

    marker = tmp_path / "teardown.txt"
    with Engine(workers=1) as engine:
        pids = engine.client.run(_register_teardown_marker, str(marker), "worker-output-marker")
    assert not marker.exists()  # the plugin's exit came first: no module teardown, no C++ destructors
    assert "worker-output-marker" in capfd.readouterr().out
    for pid in pids.values():
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        raise AssertionError(f"worker process {pid} still runs after the engine closed")
