"""Simulator timing, capacity, DCB and kernel configuration (:class:`SimConfig`), and the choice
of the compiled kernels."""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, replace
from typing import ClassVar

from quietsky.atmosphere import TasTable
from quietsky.dcb import check_dcb_nodes, dcb_active
from quietsky.errors import ConfigError
from quietsky.network import Network

LOG = logging.getLogger(__name__)

#: Choices of SimConfig.kernel.
KERNELS = ("auto", "numba", "numpy")
#: Choices of SimConfig.takeoff and SimConfig.capture.
TAKEOFFS = ("aligned", "north")
CAPTURES = ("zero", "residual")


@dataclass(frozen=True)
class SimConfig:
    """Simulator timing and capacity."""

    #: the allowed values of the fields that have a fixed set
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {
        "takeoff": TAKEOFFS,
        "capture": CAPTURES,
        "kernel": KERNELS,
    }

    decision_interval_s: float = 4.0
    """one policy decision (and one paper sample) per interval, s"""
    substeps: int = 4
    """physics substeps per decision; separation is checked at each"""
    max_episode_s: float = 4 * 3600.0
    """truncation guard, s (South Austin finishes in ~2,700 s)"""
    max_aircraft: int | None = None
    """slots per env; None: every scheduled aircraft"""
    neighbour_list_steps: int = 8
    """decision steps between neighbour-list rebuilds (speed only)"""
    takeoff: str = "aligned"
    """take-off: aligned (heading along the first leg) or north (the reference: one step due
    north with the spawn point as the active waypoint, then a turn onto the first link)"""
    capture: str = "residual"
    """level capture: residual (the reference and BlueSky: the snap onto the level keeps the
    vertical speed, which decays by accel x dt per substep, so a change right after a capture
    starts faster; spec 2.2) or zero (the vertical speed zeroed at the snap: quietsky before
    0.3)"""
    first_departure_s: float = 0.0
    """departures scheduled before this time (s) are created at it (the reference creates its
    t = 0 departures at 4 s, spec 2.3)"""
    dcb_headway_s: float = 0.0
    """ground-delay DCB (quietsky.dcb): minimum headway (s) between planned passages at every
    node (vertiports and link crossings), the delays added to the schedule before the episode;
    0: off"""
    dcb_nodes: tuple[tuple[str, float], ...] = ()
    """per-node headways overriding it: (name, s) pairs, name vertiports, crossings or a
    vertiport id (quietsky.dcb.node_headways)"""
    dcb_replan_s: float = 0.0
    """rolling DCB: re-plan the flights not yet created every this many seconds from the env's
    own traffic (quietsky.dcb.rolling); 0: the static plan only"""
    kernel: str = "auto"
    """the motion step: auto (compiled with numba when it is installed, unless the environment
    variable QUIETSKY_KERNEL says numpy), numba or numpy (the reference); the same results bit
    for bit (quietsky.sim.motion_kernel), speed only"""

    def __post_init__(self) -> None:
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ConfigError(f"substeps must be an integer >= 1, got {self.substeps!r}")
        if not self.decision_interval_s > 0:
            raise ConfigError(f"decision_interval_s must be > 0, got {self.decision_interval_s!r}")
        if not self.max_episode_s > 0:
            raise ConfigError(f"max_episode_s must be > 0, got {self.max_episode_s!r}")
        if not (isinstance(self.neighbour_list_steps, int) and self.neighbour_list_steps >= 1):
            raise ConfigError(
                f"neighbour_list_steps must be an integer >= 1, got {self.neighbour_list_steps!r}"
            )
        if self.max_aircraft is not None and self.max_aircraft < 1:
            raise ConfigError(f"max_aircraft must be >= 1, got {self.max_aircraft!r}")
        if self.takeoff not in TAKEOFFS:
            raise ConfigError(f"takeoff must be 'aligned' or 'north', got {self.takeoff!r}")
        if self.capture not in CAPTURES:
            raise ConfigError(f"capture must be 'zero' or 'residual', got {self.capture!r}")
        if not self.first_departure_s >= 0:
            raise ConfigError(f"first_departure_s must be >= 0, got {self.first_departure_s!r}")
        if not (0.0 <= self.dcb_headway_s <= 3600.0):
            raise ConfigError(
                f"dcb_headway_s must be in [0, 3600] s (0 = no DCB), got {self.dcb_headway_s!r}"
            )
        nodes = check_dcb_nodes(self.dcb_nodes)
        object.__setattr__(self, "dcb_nodes", nodes)
        if not (0.0 <= self.dcb_replan_s <= 86_400.0):
            raise ConfigError(
                f"dcb_replan_s must be in [0, 86400] s (0 = static DCB), got {self.dcb_replan_s!r}"
            )
        if self.kernel not in KERNELS:
            raise ConfigError(f"kernel must be one of {', '.join(KERNELS)}, got {self.kernel!r}")
        if self.dcb_replan_s and not self.dcb:
            raise ConfigError("dcb_replan_s needs a DCB headway (dcb_headway_s or dcb_nodes)")

    @property
    def dcb(self) -> bool:
        """Whether DCB plans ground delays at all."""
        return dcb_active(self.dcb_headway_s, self.dcb_nodes)

    @property
    def dt_s(self) -> float:
        return self.decision_interval_s / self.substeps

    @classmethod
    def paper(cls, **kw) -> SimConfig:
        """The reference timing and motion: one 4 s step, separation sampled every 4 s, the
        north take-off step, the residual vertical speed, t = 0 departures created at 4 s."""
        return replace(
            cls(substeps=1, takeoff="north", capture="residual", first_departure_s=4.0), **kw
        )


SIM_PRESETS = {"default": SimConfig(), "paper": SimConfig.paper()}


def compiled_kernels(kernel: str, net: Network, tas: TasTable):
    """The compiled kernels for ``SimConfig.kernel``: a
    :class:`quietsky.sim.kernels.CompiledKernels` (the numpy reference's results, bit for bit),
    or None for the numpy reference. ``"auto"`` compiles when numba is installed unless the
    environment variable ``QUIETSKY_KERNEL`` is ``numpy``."""
    if kernel == "auto":
        kernel = os.environ.get("QUIETSKY_KERNEL", "") or "auto"
        if kernel not in KERNELS:
            raise ConfigError(
                f"QUIETSKY_KERNEL must be one of {', '.join(KERNELS)}, got {kernel!r}"
            )
    if kernel == "numpy":
        return None
    try:
        from quietsky.sim.kernels import CompiledKernels
    except ImportError:
        if kernel == "numba":
            raise ImportError(
                "the compiled simulator kernels need numba: pip install 'quietsky[fast]'"
            ) from None
        LOG.debug("numba not installed: the simulator runs in numpy")
        return None
    return CompiledKernels(net, tas)
