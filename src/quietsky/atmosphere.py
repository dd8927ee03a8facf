"""International Standard Atmosphere (troposphere) and CAS -> TAS conversion.

Altitudes are geopotential metres above mean sea level, treated as height above a flat ground at
0 m, as BlueSky does in the reference scenario. Sources: ICAO Doc 7488 (ISA); the compressible
CAS/TAS relations of aeronautics textbooks (also what BlueSky's ``vcas2tas`` implements).
"""

from __future__ import annotations

import numpy as np

from quietsky.units import (
    ISA_G0_MPS2,
    ISA_GAMMA,
    ISA_LAPSE_KPM,
    ISA_P0_PA,
    ISA_R_JKGK,
    ISA_RHO0_KGM3,
    ISA_T0_K,
)

_MU = (ISA_GAMMA - 1.0) / ISA_GAMMA  # 2/7


def isa_temperature_k(alt_m):
    """Static temperature, K, for 0 <= alt_m <= 11,000 m."""
    return ISA_T0_K + ISA_LAPSE_KPM * np.asarray(alt_m, dtype=np.float64)


def isa_pressure_pa(alt_m):
    """Static pressure, Pa, for 0 <= alt_m <= 11,000 m."""
    t = isa_temperature_k(alt_m)
    return ISA_P0_PA * (t / ISA_T0_K) ** (-ISA_G0_MPS2 / (ISA_LAPSE_KPM * ISA_R_JKGK))


def isa_density_kgm3(alt_m):
    """Air density, kg/m^3."""
    return isa_pressure_pa(alt_m) / (ISA_R_JKGK * isa_temperature_k(alt_m))


def cas_to_tas_mps(cas_mps, alt_m):
    """True airspeed, m/s, for calibrated airspeed ``cas_mps`` at altitude ``alt_m`` (ISA)."""
    cas = np.asarray(cas_mps, dtype=np.float64)
    p = isa_pressure_pa(alt_m)
    rho = isa_density_kgm3(alt_m)
    qdyn = ISA_P0_PA * ((1.0 + ISA_RHO0_KGM3 * cas * cas / (7.0 * ISA_P0_PA)) ** 3.5 - 1.0)
    return np.sqrt(2.0 / _MU * p / rho * ((1.0 + qdyn / p) ** _MU - 1.0))


class TasTable:
    """TAS(alt) for one CAS, tabulated on a 1 m grid and linearly interpolated (error < 1e-7 m/s).

    The simulator evaluates TAS for every aircraft at every substep; interpolation is one numpy
    call instead of a dozen.
    """

    def __init__(self, cas_mps: float, max_alt_m: float) -> None:
        self.alt_grid_m = np.arange(0.0, np.ceil(max_alt_m) + 2.0)
        self.tas_grid_mps = cas_to_tas_mps(cas_mps, self.alt_grid_m)
        self.max_tas_mps = float(self.tas_grid_mps.max())

    def __call__(self, alt_m: np.ndarray) -> np.ndarray:
        return np.interp(alt_m, self.alt_grid_m, self.tas_grid_mps)
