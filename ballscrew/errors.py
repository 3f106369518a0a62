"""The two error bases of the project.

Every stage raises a subclass of one of these, so that the CLI can tell the user's input from a
failure of ours without guessing from the exception type of some library:

- :class:`InputError` (a ``ValueError``): the input is outside what the model allows; the message
  names the field (and the file and line where there is one), the value and what is allowed. The
  CLI prints it in one line and exits with code 2.
- :class:`SolveError` (a ``RuntimeError``): a computation did not converge or failed although
  its input was valid. The CLI prints it and exits with code 1; nothing is written.

Anything else that escapes a stage is a defect of the project; the CLI reports it as an internal
error (exit 1), never as bad input.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: a value, file or option outside what is allowed (CLI exit code 2)."""


class SolveError(RuntimeError):
    """A valid problem whose solve failed or did not converge (CLI exit code 1)."""
