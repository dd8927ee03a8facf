"""Policy names resolved: to a policy (:func:`resolve_policy`), and to everything a run needs:
policy, env, network, label (:func:`resolve_run`).

A policy is named by a baseline (``always-climb``), a checkpoint path (``runs/x/best.pt``) or a
shipped policy (``pretrained:rho=0.3``). A learned policy brings its own env configuration (the
one it was trained in); the caller may move it to another scenario, timing, ρ or backend.
``simulate``, ``evaluate``, ``replay``, ``noise-map`` and the library all go through
:func:`resolve_run`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

from quietsky.env.vector import EnvConfig
from quietsky.errors import ConfigError
from quietsky.network import Network, load_network
from quietsky.policies import BASELINES, Policy, make_baseline
from quietsky.policies.baselines import ClimbIfWorthIt


def resolve_policy(
    name: str, net: Network, greedy: bool = False, device: str = "cpu", threads: int | None = None
) -> Policy:
    """A baseline by name, a learned policy from a checkpoint path (``runs/x/best.pt``), a
    shipped one (``pretrained:rho=0.3``) or a planned one (``plan:PLAN.json``,
    ``rh-plan[:...]``); ``threads`` (None: auto) for learned ones."""
    if name.startswith("pretrained:") or name.endswith(".pt"):
        from quietsky.agent.policy import load_policy

        return load_policy(
            learned_policy_path(name), greedy=greedy, device=device, threads=threads
        )[0]
    if name.split(":")[0] == "rh-plan":
        from quietsky.planning.receding import parse_rh_plan

        return parse_rh_plan(name, net)
    if name.startswith("plan:"):
        from quietsky.planning.plan import PlanPolicy

        return PlanPolicy(name[len("plan:") :], net)
    if name in BASELINES or name.split(":")[0] == "climb-if-worth-it":
        return make_baseline(name, net)
    raise ConfigError(
        f"unknown policy {name!r}; expected one of {', '.join(BASELINES)}, "
        "climb-if-worth-it[:rho=R,energy=W], plan:PLAN.json, rh-plan[:method=M,info=I], "
        "a checkpoint (.pt) or pretrained:rho=R"
    )


@dataclass
class ResolvedRun:
    policy: object
    env_config: EnvConfig
    net: Network
    label: str
    learned: bool


def resolve_run(
    name: str,
    scenario: str | None = None,
    greedy: bool = False,
    rho: float | None = None,
    backend: str = "builtin",
    device: str = "cpu",
    threads: int | None = None,
    timing: str | None = None,
    dcb: dict | None = None,
) -> ResolvedRun:
    """``name`` -> policy, env configuration, network and a label; overrides apply to the
    policy's env (None keeps it: the checkpoint's, or the defaults for baselines)."""
    changes: dict[str, Any] = {"backend": backend}
    if scenario:
        changes["scenario"] = scenario
    if timing:
        changes["timing"] = timing
    if dcb:  # EnvConfig fields: DCB, departure jitter
        changes.update(dcb)
    if rho is not None:
        changes["rho"] = rho
    if name in BASELINES or name.startswith("plan:") or name.split(":")[0] == "rh-plan":
        env_config = EnvConfig().with_(**changes)
        net = load_network(env_config.scenario)
        return ResolvedRun(resolve_policy(name, net), env_config, net, name, False)
    if name.split(":")[0] == "climb-if-worth-it":  # a rule with weights: the env reports them
        net = load_network(changes.get("scenario", EnvConfig().scenario))
        policy = cast(ClimbIfWorthIt, resolve_policy(name, net))
        weights = {"rho": policy.rho, "energy_weight": policy.energy_weight}
        env_config = EnvConfig().with_(**{**weights, **changes})
        return ResolvedRun(policy, env_config, net, policy.name, False)
    path = learned_policy_path(name)
    from quietsky.agent.device import check_device
    from quietsky.agent.policy import load_policy

    check_device(device)
    policy, cfg = load_policy(path, greedy=greedy, device=device, threads=threads)
    env_config = cfg.env
    if env_config.rho_choices is not None:  # conditioned: evaluated at one rho (default: its own)
        env_config = env_config.at_rho(changes.get("rho", env_config.rho))
    env_config = env_config.with_(**changes)
    net = load_network(env_config.scenario)
    return ResolvedRun(
        policy, env_config, net, f"{name} ({'greedy' if greedy else 'sampled'})", True
    )


def learned_policy_path(name: str) -> str:
    """The checkpoint file a learned policy ``name`` (a ``.pt`` path or ``pretrained:...``)
    names, without loading it: a bad name fails here, before any work."""
    path = name
    if name.startswith("pretrained:"):
        from quietsky.pretrained import resolve

        path = str(resolve(name))
    if not path.endswith(".pt"):
        raise ConfigError(
            f"unknown policy {name!r}; expected a checkpoint path (.pt), pretrained:rho=R, "
            f"climb-if-worth-it[:rho=R,energy=W], plan:PLAN.json or one of {', '.join(BASELINES)}"
        )
    return path
