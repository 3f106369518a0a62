"""The validated ball-screw specification (TOML -> frozen dataclasses)."""

from ._fields import SpecError
from .load import load, loads, spec_from_dict, validate
from .model import PART_NAMES, Material, Spec

__all__ = ["SpecError", "load", "loads", "spec_from_dict", "validate", "Spec", "Material", "PART_NAMES"]
