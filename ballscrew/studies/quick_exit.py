"""A worker plugin of the engine's own LocalCluster: a worker that closes normally leaves its
process without the interpreter's teardown.

With the CAD kernel, VTK and the solvers loaded, that teardown (freeing every module and the C++
libraries' static objects) took 0.8-0.9 s at the end of every study, against 0.04 s this way
(measured, 2 workers).  Nothing is lost: the tasks' results are in the client, the stage cache
writes its entries atomically within a task, and the worker's logs and streams are flushed
first.  A worker that dies or is killed exits the usual way.  Its own module so that importing
the engine does not import dask.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import sys

from distributed import WorkerPlugin


class QuickExit(WorkerPlugin):
    def teardown(self, worker) -> None:
        atexit.register(exit_now)  # run first: atexit calls the last registered first


def exit_now() -> None:
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(0)
