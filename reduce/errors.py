"""Errors of the reduction stage."""

from __future__ import annotations

from ballscrew.errors import InputError


class ReductionError(InputError):
    """Bad input to the reduction, or a beam node whose plane does not cut its component."""
