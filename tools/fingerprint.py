"""A digest of South Austin outputs, to show a change leaves them bit-identical.

Runs 7 policies (the 5 baselines and two shipped learned policies) in both env presets' timings,
2 episodes each (seed 7), and hashes every episode scalar (``repr``, so bit-exact) and zone
table. A learned policy flies its own env (its observations and reward) in the preset's timing.
Run it on two versions (``git worktree``) and compare the printed digests.
"""

from __future__ import annotations

import hashlib
import json

import torch

from quietsky.compose import resolve_policy, resolve_run, run_episodes
from quietsky.env.vector import ENV_PRESETS
from quietsky.network import build_network
from quietsky.scenario import load_scenario

POLICIES = (
    "hold-lowest",
    "always-climb",
    "random",
    "layer-by-route",
    "climb-avoid",
    "pretrained:rho=0",
    "pretrained:rho=0.2",
)


def main() -> None:
    torch.set_num_threads(1)
    net = build_network(load_scenario("south-austin"))
    h = hashlib.sha256()
    for preset in ("default", "paper"):
        cfg = ENV_PRESETS[preset].with_(scenario="south-austin", rho=0.5)
        for p in POLICIES:
            if p.startswith("pretrained:"):  # loaded once, with its own env
                run = resolve_run(p, scenario="south-austin", timing=cfg.timing, rho=0.5)
                policy, env_cfg = run.policy, run.env_config
            else:
                policy, env_cfg = resolve_policy(p, net), cfg
            for r in run_episodes(net, policy, 2, 7, 2, env_cfg):
                h.update(json.dumps({k: repr(v) for k, v in r.scalars.items()}).encode())
                h.update(json.dumps(r.zones, sort_keys=True, default=repr).encode())
    print(f"south-austin outputs sha256 {h.hexdigest()}")


if __name__ == "__main__":
    main()
