"""tolerance: how tight must the asymmetry tolerances be so that a spinning re-entry vehicle
does not lock into roll resonance."""

from tolerance.simd import configure_numba_when_it_loads

__version__ = "0.1.0"

configure_numba_when_it_loads()  # numba's vector width and cache folder: tolerance.simd, tolerance.numba_cache
