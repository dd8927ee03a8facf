"""Moved to :mod:`quietsky.atmosphere` (below both the simulator and the energy model); these
names still import from here."""

from quietsky.atmosphere import (
    TasTable,
    cas_to_tas_mps,
    isa_density_kgm3,
    isa_pressure_pa,
    isa_temperature_k,
)

__all__ = ["TasTable", "cas_to_tas_mps", "isa_density_kgm3", "isa_pressure_pa", "isa_temperature_k"]
