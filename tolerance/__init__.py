"""tolerance: how tight must the asymmetry tolerances be so that a spinning re-entry vehicle
does not lock into roll resonance."""

__version__ = "0.1.0"
