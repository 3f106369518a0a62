"""Errors of the reduction stage."""

from __future__ import annotations


class ReductionError(ValueError):
    """Bad input to the reduction, or a beam node whose plane does not cut its component."""
