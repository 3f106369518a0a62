"""Errors of the gap diagnosis."""

from __future__ import annotations

from ballscrew.errors import InputError


class MeasurementError(InputError):
    """A defect in a measurement folder (docs/formats.md).

    ``file``, ``line`` (1-based, the header is line 1; ``None`` for whole-file defects) and
    ``column`` name where the defect sits; the message says what was found and what is allowed.
    """

    def __init__(self, file: str, line: int | None, column: str | None, message: str):
        self.file = file
        self.line = line
        self.column = column
        where = file
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column '{column}'"
        super().__init__(f"{where}: {message}")
