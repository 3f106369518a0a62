"""Errors of the pipeline layer."""

from ballscrew.errors import SolveError


class StageError(SolveError):
    """A pipeline stage failed or did not converge; ``stage`` names it (CLI exit code 1)."""

    def __init__(self, stage: str, message: str):
        self.stage = stage
        super().__init__(f"stage '{stage}' failed: {message}")
