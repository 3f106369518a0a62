"""SIGINT and SIGTERM end a command cleanly: the same unwinding as Ctrl-C, then exit 130 or 143.

:func:`handling` installs a handler for both signals that raises :class:`KeyboardInterrupt`
(SIGINT) or :class:`Terminated`, a subclass of it (SIGTERM), so every ``except KeyboardInterrupt``
and ``finally`` that removes a temporary folder or keeps the previous output also runs when a job
scheduler or ``kill`` ends the process.  A second signal while the first one unwinds is ignored,
so the clean-up is not cut short; a third ends the process the default way.  SIGKILL still ends
it at once; the debris it leaves is swept by the next command (:mod:`ballscrew.scratch`).

:func:`deferred` holds both signals back over a few lines that must not be cut (the renames that
publish an output folder): a signal that arrives there is handled right after them.

The CLI installs the handler before any heavy import (numpy, gmsh, OCC), so an interrupt during
the first seconds also ends with 130 and no traceback.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading

EXIT_SIGINT = 130  # 128 + SIGINT, what a shell reports for Ctrl-C
EXIT_SIGTERM = 143  # 128 + SIGTERM

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_state = {"received": None, "count": 0}


class Terminated(KeyboardInterrupt):
    """Raised in the main thread on SIGTERM; unwinds like Ctrl-C."""


def _handler(signum, frame):
    if _state["received"] is not None:
        _state["count"] += 1
        if _state["count"] >= 3:  # the third: the user insists, end at once the default way
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
        return  # the second: already unwinding, let the clean-up finish
    _state["received"] = signum
    _state["count"] = 1
    if signum == signal.SIGTERM:
        raise Terminated("terminated (SIGTERM)")
    raise KeyboardInterrupt


@contextlib.contextmanager
def handling():
    """Install the handler for SIGINT and SIGTERM; restore the previous handlers on exit.

    Outside the main thread (where Python cannot install handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _state["received"] = None
    previous = {s: signal.signal(s, _handler) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def exit_code(exc: BaseException) -> int:
    """130 for Ctrl-C (SIGINT), 143 for SIGTERM."""
    return EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT


def interrupt_behind(exc: BaseException) -> KeyboardInterrupt | None:
    """The interrupt that caused ``exc`` (e.g. numpy's ``ImportError: initialization failed``
    when Ctrl-C hits an extension module's import), or None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


@contextlib.contextmanager
def deferred():
    """Hold SIGINT and SIGTERM back inside the block; a pending one is handled after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
