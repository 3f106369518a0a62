"""Progress lines on stderr for long commands: the stage, how far, and the time left (tqdm).

Library code reports progress through a plain callable ``progress(stage, done, total)``; the CLI
passes :func:`stderr_progress`, which shows one bar per stage with its ETA, on a terminal or not.
"""

from __future__ import annotations

import sys


def stderr_progress(stream=None):
    """A ``progress(stage, done, total)`` callable drawing a tqdm bar per stage on ``stream``."""
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    state = {"stage": None, "bar": None}

    def show(stage: str, done: int, total: int) -> None:
        if stage != state["stage"]:
            if state["bar"] is not None:
                state["bar"].close()
            state["stage"] = stage
            state["bar"] = tqdm(total=total, desc=f"  {stage}", file=stream, leave=True, mininterval=1.0,
                                dynamic_ncols=False, ncols=100)  # fmt: skip
        bar = state["bar"]
        bar.total = total
        bar.n = done
        bar.refresh()
        if done >= total:
            bar.close()
            state["stage"], state["bar"] = None, None

    return show
