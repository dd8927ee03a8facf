"""Motion models: how the simulator moves aircraft through a decision step (a strategy object).

:class:`~quietsky.sim.core.Simulator` owns the step's orchestration (commands, metrics, arrivals,
traffic, the neighbour list); a :class:`MotionModel` moves the aircraft. The built-in one
(:class:`BuiltinMotion`) integrates quietsky's kinematics (:func:`quietsky.sim.motion.advance`);
BlueSky's (``quietsky.bluesky.backend.BlueSkyMotion``) lets BlueSky fly them. Backends are
named in :data:`BACKENDS` as ``"module:factory"`` strings, like Gymnasium's entry points, so the
simulator and the env never import a backend they do not use (BlueSky is an optional extra).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from quietsky.errors import ConfigError
from quietsky.sim.motion import StepMotion, advance

if TYPE_CHECKING:
    from quietsky.network import Network
    from quietsky.sim.config import SimConfig
    from quietsky.sim.core import Simulator

#: backend name -> "module:factory"; the factory takes (net, num_envs, sim config)
BACKENDS: dict[str, str] = {
    "builtin": "quietsky.sim.backends:BuiltinMotion.create",
    "bluesky": "quietsky.bluesky.backend:BlueSkyMotion",
}


class MotionModel(Protocol):
    """What the simulator asks of a motion model (every method receives the simulator)."""

    def move(self, sim: Simulator, act: np.ndarray, hi: int) -> StepMotion:
        """Move every slot of ``act`` [E, W] through the step's substeps."""
        ...

    def on_takeoffs(self, sim: Simulator, e: np.ndarray, a: np.ndarray) -> None:
        """Slots ``(e, a)`` just took off."""
        ...

    def on_arrivals(self, sim: Simulator, e: np.ndarray, a: np.ndarray) -> None:
        """Slots ``(e, a)`` reached their goal during the step."""
        ...

    def on_reset(self, sim: Simulator, envs: np.ndarray) -> None:
        """The envs of the mask ``envs`` are about to start new episodes."""
        ...

    def close(self) -> None:
        """Release what the model holds."""
        ...


class BuiltinMotion:
    """quietsky's own kinematics: vertical and speed profiles, bank-limited fly-by turns."""

    @classmethod
    def create(cls, net: Network, num_envs: int, config: SimConfig) -> BuiltinMotion:
        return cls()

    def move(self, sim: Simulator, act: np.ndarray, hi: int) -> StepMotion:
        st, net, cfg = sim.state, sim.net, sim.config
        perf = net.scenario.performance
        route = st.route[:, :hi]
        kernel = sim._kernel
        if kernel:
            tas0, limit = kernel.cruise_inputs(sim, hi)
        else:
            tas0 = sim.layer_tas_mps[st.layer[:, :hi]]
            limit = net.route_length_m[route] - sim.goal_m
        return (kernel.advance if kernel else advance)(
            act=act,
            route=route,
            leg=st.leg[:, :hi],
            x_m=st.x_m[:, :hi],
            y_m=st.y_m[:, :hi],
            s_m=st.s_m[:, :hi],
            hdg_rad=st.hdg_rad[:, :hi],
            ux=st.ux[:, :hi],
            uy=st.uy[:, :hi],
            aimed=st.aimed[:, :hi],
            switch_s_m=st.switch_s_m[:, :hi],
            hold_heading=st.north_step[:, :hi],
            alt_m=st.alt_m[:, :hi],
            vs_mps=st.vs_mps[:, :hi],
            gs_mps=st.gs_mps[:, :hi],
            target_m=st.target_alt_m[:, :hi],
            level_tas_mps=tas0,
            limit_m=limit,
            net=net,
            tas=sim.tas,
            dt_s=cfg.dt_s,
            substeps=cfg.substeps,
            vs_max_mps=perf.max_vertical_speed_mps,
            vz_accel_mps2=perf.vertical_accel_mps2,
            capture=perf.level_capture_factor,
            residual_vs=cfg.capture == "residual",
            h_accel_mps2=sim._accel_h(),
            tan_bank=sim.tan_bank,
            antic_factor=sim.antic_factor,
        )

    def on_takeoffs(self, sim: Simulator, e: np.ndarray, a: np.ndarray) -> None:
        pass

    def on_arrivals(self, sim: Simulator, e: np.ndarray, a: np.ndarray) -> None:
        pass

    def on_reset(self, sim: Simulator, envs: np.ndarray) -> None:
        pass

    def close(self) -> None:
        pass


def motion_model(name: str, net: Network, num_envs: int, config: SimConfig) -> MotionModel:
    """The motion model of backend ``name`` (:data:`BACKENDS`) for a simulator of ``num_envs``
    envs of ``net``; a backend whose package is not installed fails here with what to install."""
    if name not in BACKENDS:
        raise ConfigError(f"unknown simulator backend {name!r}; expected one of {sorted(BACKENDS)}")
    module, _, attr = BACKENDS[name].partition(":")
    try:
        target: Any = import_module(module)
    except ImportError as e:
        raise ConfigError(
            f"the {name} backend needs {e.name}, which is not installed "
            f"(pip install 'quietsky[{name}]')"
        ) from e
    for part in attr.split("."):
        target = getattr(target, part)
    return target(net, num_envs, config)
