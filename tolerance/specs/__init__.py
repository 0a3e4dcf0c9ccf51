"""Pydantic specs: the only input boundary of `tolerance`."""

from tolerance.specs.loading import SpecError, load
from tolerance.specs.vehicle import VehicleConfig

__all__ = ["SpecError", "VehicleConfig", "load"]
