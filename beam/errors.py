"""Errors of the beam stage."""

from ballscrew.errors import InputError


class BeamInputError(InputError):
    """An input to the beam model (temperatures, layout, contact geometry) outside what is allowed.

    The message names the field, the value and what is allowed.
    """


def check_positive(name: str, value: float) -> None:
    """Raise :class:`BeamInputError` unless ``value`` is a finite number > 0."""
    try:
        ok = float(value) > 0.0 and float(value) < float("inf")
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise BeamInputError(f"{name}: got {value!r}; allowed: a finite number > 0")
