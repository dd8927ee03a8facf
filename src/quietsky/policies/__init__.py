"""Policies: rule-based baselines now; learned policies load through the same registry."""

from __future__ import annotations

from quietsky.errors import ConfigError
from quietsky.policies.base import CLIMB, DESCEND, HOLD, Policy
from quietsky.policies.baselines import (
    ClimbAvoid,
    LayerByRoute,
    RandomPolicy,
    always_climb,
    hold_lowest,
    parse_climb_if_worth_it,
)

BASELINES = ("hold-lowest", "always-climb", "random", "layer-by-route", "climb-avoid")

__all__ = ["BASELINES", "CLIMB", "DESCEND", "HOLD", "Policy", "make_policy"]


def make_policy(
    name: str, net, greedy: bool = False, device: str = "cpu", threads: int | None = None
) -> Policy:
    """A baseline by name, a learned policy from a checkpoint path (``runs/x/best.pt``), or a
    shipped one (``pretrained:rho=0.3``); ``threads`` (None: auto) for learned ones."""
    if name.startswith("pretrained:"):
        from quietsky.pretrained import resolve

        name = str(resolve(name))
    if name.endswith(".pt"):
        from quietsky.agent.policy import load_policy

        return load_policy(name, greedy=greedy, device=device, threads=threads)[0]
    if name == "hold-lowest":
        return hold_lowest()
    if name == "always-climb":
        return always_climb()
    if name == "random":
        return RandomPolicy()
    if name == "layer-by-route":
        return LayerByRoute(net)
    if name == "climb-avoid":
        return ClimbAvoid(comm_distance_m=net.scenario.separation.communication_distance_m)
    if name.split(":")[0] == "climb-if-worth-it":
        return parse_climb_if_worth_it(name, net)
    if name.split(":")[0] == "rh-plan":
        from quietsky.planning.receding import parse_rh_plan

        return parse_rh_plan(name, net)
    if name.startswith("plan:"):
        from quietsky.planning.plan import PlanPolicy

        return PlanPolicy(name[len("plan:") :], net)
    raise ConfigError(
        f"unknown policy {name!r}; expected one of {', '.join(BASELINES)}, "
        "climb-if-worth-it[:rho=R,energy=W], plan:PLAN.json, rh-plan[:method=M,info=I], "
        "a checkpoint (.pt) or pretrained:rho=R"
    )
