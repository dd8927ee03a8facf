"""Rotorcraft power and electrical energy: momentum theory for a lumped rotor disk.

Pure functions over arrays of any shape (``[E, A]`` in the simulator), SI units throughout.

Model (the standard blade-element-momentum estimate of conceptual design; Johnson, *Helicopter
Theory*, 1980, ch. 2 and 5; Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed., 2006,
ch. 2 and 5; applied to the NASA UAM reference vehicles in Johnson & Silva, "NASA concept
vehicles and the engineering of advanced air mobility aircraft", *The Aeronautical Journal*
126(1295), 2022, and Silva, Johnson, Antcliff & Patterson, "VTOL urban air mobility concept
vehicles for technology development", AIAA Aviation 2018, whose six-passenger quadrotor is the
``nasa-quad-6pax-electric`` preset):

* hover induced velocity ``v_h = sqrt(DL / (2 rho))`` with disk loading ``DL = W / A``;
* forward-flight induced velocity from Glauert's relation at zero disk incidence,
  ``v_i = sqrt(-V^2/2 + sqrt(V^4/4 + v_h^4))``;
* level shaft power ``P = kappa W v_i + (sigma C_d0 / 8) rho A V_tip^3 (1 + 4.65 mu^2)
  + rho f V^3 / 2`` with advance ratio ``mu = V / V_tip`` (induced, profile and parasite
  power; 4.65 is the profile-power factor for the reverse-flow-corrected blade);
* a climb at ``V_c > 0`` adds ``W V_c``, the rate of change of potential energy; a descent takes
  ``W |V_c|`` off, but never below ``descent_floor`` times the level power (rotors cannot return
  the energy unless ``regeneration``: then the descent power is ``P_level - W |V_c|``, which may
  be negative, i.e. energy recovered);
* electrical power ``P / eta`` (``P * eta`` when regenerating), energy its integral over time;
* ISA density (:func:`quietsky.atmosphere.isa_density_kgm3`).

The climb increment ``W V_c`` integrated over a level change is ``m g dh`` whatever the climb rate,
so a 500 ft climb of the 2,939 kg preset costs ``m g dh / eta`` = 1.36 kWh of electrical energy on
top of level flight (``tests/test_energy.py`` holds the golden values: hover 341 kW shaft at sea
level, level flight at 60 kt and 1,000 ft 183 kW, lift-to-equivalent-drag ``W V / P`` 5.8 at 98 kt).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from quietsky.atmosphere import isa_density_kgm3
from quietsky.units import FT_TO_M, ISA_G0_MPS2

LBF_TO_N = 4.4482216152605  # exact, pound-force
PSF_TO_PA = LBF_TO_N / FT_TO_M**2  # lb/ft^2 -> N/m^2
J_PER_KWH = 3.6e6


@dataclass(frozen=True)
class RotorcraftPower:
    """Parameters of the lumped-rotor power model (SI units)."""

    mass_kg: float
    disk_loading_pa: float  # W / A, N/m^2
    solidity: float  # blade area / disk area
    tip_speed_mps: float
    induced_power_factor: float  # kappa
    profile_drag_coefficient: float  # C_d0, mean blade section
    parasite_area_m2: float  # f, equivalent flat-plate drag area
    efficiency: float  # eta: shaft power / electrical power (battery to shaft)
    descent_floor: float = 0.25  # descent shaft power >= this x level power (no regeneration)
    regeneration: bool = False

    def __post_init__(self) -> None:
        positive = (
            "mass_kg",
            "disk_loading_pa",
            "solidity",
            "tip_speed_mps",
            "induced_power_factor",
            "profile_drag_coefficient",
            "parasite_area_m2",
            "efficiency",
        )
        for name in positive:
            v = getattr(self, name)
            bad = isinstance(v, bool) or not isinstance(v, (int, float))
            if bad or not np.isfinite(v) or v <= 0:
                raise ValueError(f"power model: {name} must be a finite number > 0, got {v!r}")
        if self.efficiency > 1:
            raise ValueError(f"power model: efficiency must be in (0, 1], got {self.efficiency!r}")
        if not 0 <= self.descent_floor <= 1:
            raise ValueError(
                f"power model: descent_floor must be in [0, 1], got {self.descent_floor!r}"
            )

    @property
    def weight_n(self) -> float:
        return self.mass_kg * ISA_G0_MPS2

    @property
    def disk_area_m2(self) -> float:
        return self.weight_n / self.disk_loading_pa

    def with_(self, **changes) -> RotorcraftPower:
        return dataclasses.replace(self, **changes)


#: NASA's six-passenger electric quadrotor (Silva et al. 2018; Johnson & Silva 2022): design gross
#: mass 2,939 kg (6,479 lb), disk loading 3.0 lb/ft^2, solidity 0.055, tip speed 550 ft/s,
#: kappa 1.15, C_d0 0.011; the drag area 1.12 m^2 gives W V / P = 5.8 at the 98 kt cruise
#: (sea level), efficiency 0.90 battery to shaft.
POWER_PRESETS: dict[str, RotorcraftPower] = {
    "nasa-quad-6pax-electric": RotorcraftPower(
        mass_kg=2939.0,
        disk_loading_pa=3.00 * PSF_TO_PA,
        solidity=0.055,
        tip_speed_mps=550.0 * FT_TO_M,
        induced_power_factor=1.15,
        profile_drag_coefficient=0.011,
        parasite_area_m2=1.12,
        efficiency=0.90,
    ),
}
DEFAULT_POWER_MODEL = "nasa-quad-6pax-electric"


def hover_induced_velocity_mps(disk_loading_pa, rho_kgm3):
    """``v_h = sqrt(DL / (2 rho))``, m/s."""
    return np.sqrt(np.asarray(disk_loading_pa, dtype=np.float64) / (2.0 * rho_kgm3))


def induced_velocity_mps(airspeed_mps, v_hover_mps):
    """Glauert's forward-flight induced velocity at zero disk incidence, m/s:
    ``sqrt(-V^2/2 + sqrt(V^4/4 + v_h^4))`` (``v_h`` at V = 0, ``v_h^2 / V`` at high speed)."""
    v2 = np.square(np.asarray(airspeed_mps, dtype=np.float64))
    vh2 = np.square(np.asarray(v_hover_mps, dtype=np.float64))
    # the form below equals the relation but keeps its precision at high speed
    return vh2 / np.sqrt(0.5 * v2 + np.sqrt(0.25 * v2 * v2 + vh2 * vh2))


def level_power_w(airspeed_mps, alt_m, p: RotorcraftPower):
    """Shaft power in level flight, W: induced + profile + parasite."""
    rho = isa_density_kgm3(alt_m)
    v = np.asarray(airspeed_mps, dtype=np.float64)
    vi = induced_velocity_mps(v, hover_induced_velocity_mps(p.disk_loading_pa, rho))
    mu = v / p.tip_speed_mps
    induced = p.induced_power_factor * p.weight_n * vi
    profile = (
        p.solidity
        * p.profile_drag_coefficient
        / 8.0
        * rho
        * p.disk_area_m2
        * p.tip_speed_mps**3
        * (1.0 + 4.65 * mu * mu)
    )
    parasite = 0.5 * rho * p.parasite_area_m2 * v**3
    return induced + profile + parasite


def shaft_power_w(airspeed_mps, vertical_speed_mps, alt_m, p: RotorcraftPower):
    """Shaft power, W, at horizontal airspeed ``airspeed_mps`` and vertical speed
    ``vertical_speed_mps`` (> 0 climbing): level power + ``W V_c`` climbing; descending
    ``max(P_level - W |V_c|, descent_floor P_level)``, or ``P_level - W |V_c|`` with
    regeneration."""
    level = level_power_w(airspeed_mps, alt_m, p)
    vs = np.asarray(vertical_speed_mps, dtype=np.float64)
    change = p.weight_n * vs
    total = level + change
    if p.regeneration:
        return total
    return np.where(vs < 0.0, np.maximum(total, p.descent_floor * level), total)


def electrical_power_w(shaft_w, p: RotorcraftPower):
    """Battery power, W: shaft power / efficiency (recovered power x efficiency when < 0)."""
    shaft = np.asarray(shaft_w, dtype=np.float64)
    return np.where(shaft >= 0.0, shaft / p.efficiency, shaft * p.efficiency)


def electrical_energy_j(airspeed_mps, vertical_speed_mps, alt_m, dt_s, p: RotorcraftPower):
    """Battery energy over a step of ``dt_s`` seconds at constant state, J."""
    shaft = shaft_power_w(airspeed_mps, vertical_speed_mps, alt_m, p)
    return electrical_power_w(shaft, p) * dt_s


def climb_energy_j(delta_alt_m, p: RotorcraftPower):
    """Electrical energy a climb of ``delta_alt_m`` adds to level flight, J: ``m g dh / eta``,
    whatever the climb rate. Descents (``dh <= 0``) give 0 here: what they save depends on the
    descent rate through the floor of :func:`shaft_power_w`."""
    dh = np.asarray(delta_alt_m, dtype=np.float64)
    return np.where(dh > 0.0, p.weight_n * dh / p.efficiency, 0.0)


def step_energy_j(airspeed_mps, alt0_m, alt1_m, flown_s, p: RotorcraftPower):
    """Battery energy of a step flown for ``flown_s`` seconds from ``alt0_m`` to ``alt1_m`` at
    mean horizontal airspeed ``airspeed_mps``; returns ``(total_j, change_j)`` where ``change_j``
    is the part above level flight at the same speed and mean altitude.

    The vertical term is integrated exactly, ``W (alt1 - alt0)``, so the increments of the steps
    of a climb add up to ``m g dh / eta`` whatever the vertical-speed profile; a descent's saving
    is bounded by the floor (``descent_floor`` x level energy) unless regenerating.
    """
    flown = np.asarray(flown_s, dtype=np.float64)
    dh = np.asarray(alt1_m, dtype=np.float64) - alt0_m
    level = level_power_w(airspeed_mps, 0.5 * (np.asarray(alt0_m, dtype=np.float64) + alt1_m), p)
    level_j = level * flown
    shaft_j = level_j + p.weight_n * dh
    if not p.regeneration:
        shaft_j = np.where(dh < 0.0, np.maximum(shaft_j, p.descent_floor * level_j), shaft_j)
    total = electrical_power_w(shaft_j, p)  # the same conversion applies to energies
    return total, total - level_j / p.efficiency
