"""The shipped policies load and evaluate offline and reproduce their recorded evaluation (issue 5)."""

import pytest

from quietsky.compose import resolve_policy, run_episodes
from quietsky.pretrained import available, index, resolve

RHOS = [round(0.1 * k, 10) for k in range(11)]


@pytest.fixture
def one_thread():
    """The sweep evaluated with one torch thread per worker; do the same."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_every_rho_is_shipped_with_its_recipe():
    assert available() == RHOS
    idx = index()
    recipe = idx["recipe"]
    assert recipe["seed"] == 0 and recipe["sweep"]["rhos"] == RHOS
    for rho in RHOS:
        path = resolve(f"pretrained:rho={rho:g}")
        assert path.exists() and path.stat().st_size < 400_000
        entry = idx["policies"][f"{rho:g}"]
        assert set(entry["evaluation"]) == {"sampled", "greedy"}


@pytest.mark.parametrize("rho", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("mode", ["greedy", "sampled"])
@pytest.mark.slow
def test_evaluation_reproduces_the_recorded_one(sa_net, rho, mode, one_thread):
    from quietsky.agent.policy import load_policy

    idx = index()
    entry = idx["policies"][f"{rho:g}"]
    recorded = entry["evaluation"][mode]["first_episodes"][:2]
    policy, cfg = load_policy(resolve(f"pretrained:rho={rho:g}"), greedy=(mode == "greedy"))
    sweep = idx["recipe"]["sweep"]
    recs = run_episodes(
        sa_net,
        policy,
        sweep["eval_episodes"],
        seed=sweep["eval_seed"],
        num_envs=2,
        env_config=cfg.env,
        indices=[0, 1],
    )
    for rec, ref in zip(recs, recorded):
        for k, v in ref.items():
            assert rec.scalars[k] == pytest.approx(v, rel=1e-9, abs=1e-9), k
    summary = entry["evaluation"][mode]["summary"]
    for rec in recs:  # and the episodes fall inside the recorded spread
        s = summary["clean_los_events"]
        assert (
            s["mean"] - 4 * s["std"] - 1
            <= rec.scalars["clean_los_events"]
            <= s["mean"] + 4 * s["std"] + 1
        )


def test_bad_pretrained_names(sa_net):
    with pytest.raises(ValueError, match="no pretrained policy for rho = 0.33"):
        resolve("pretrained:rho=0.33")
    with pytest.raises(ValueError, match="expected pretrained:rho=R"):
        resolve("pretrained:beta=1")
    assert resolve_policy("pretrained:rho=0.3", sa_net).needs_intruders


@pytest.mark.slow
def test_a_sweep_of_the_shipped_policies_reproduces_their_recorded_episodes(tmp_path, one_thread):
    """``quietsky sweep --pretrained`` / ``reproduce --pretrained``: plots without training."""
    import dataclasses

    from quietsky.experiments.report import pretrained_study
    from quietsky.experiments.sweep import SweepResults, run_sweep

    cfg = dataclasses.replace(
        pretrained_study(episodes=2), rhos=(0.0, 1.0), baselines=("always-climb",)
    )
    assert cfg.source == "pretrained" and cfg.seeds == 1
    run_sweep(cfg, tmp_path / "sw", workers=1)
    res = SweepResults.load(tmp_path / "sw")
    idx = index()
    for rho in (0.0, 1.0):
        for mode in ("sampled", "greedy"):
            rows = [r for r in res.rows if r["policy"] == f"learned-{mode}" and r["rho"] == rho]
            ref = idx["policies"][f"{rho:g}"]["evaluation"][mode]["first_episodes"][:2]
            assert len(rows) == 2
            for row, want in zip(rows, ref):
                for k, v in want.items():
                    assert row[k] == pytest.approx(v, rel=1e-9, abs=1e-9), (rho, mode, k)
    cells = tmp_path / "sw" / "cells"
    assert not any(cells.glob("*/last.pt"))  # nothing was trained


@pytest.mark.slow
def test_pretrained_sweeps_refuse_what_is_not_shipped(run_cli):
    from quietsky.experiments.sweep import SweepConfig, SweepError

    with pytest.raises(SweepError, match="one seed"):
        SweepConfig(rhos=(0.0,), seeds=3, source="pretrained")
    with pytest.raises(SweepError, match="no pretrained policy for rho = 0.33"):
        SweepConfig(rhos=(0.33,), seeds=1, source="pretrained")
    with pytest.raises(SweepError, match="unknown source"):
        SweepConfig(rhos=(0.0,), source="downloaded")
    for args, match in (
        (["reproduce", "--quick", "--pretrained"], "choose one"),
        (["sweep", "--pretrained", "--seeds", "2"], "one seed (--seeds 1)"),
        (["sweep", "--pretrained", "--rho", "0.25"], "no pretrained policy for rho = 0.25"),
    ):
        p = run_cli(*args, via="script")
        assert p.returncode == 2 and match in p.stderr, (args, p.stderr)


@pytest.mark.slow
def test_the_conditioned_policy_is_shipped_and_flies_at_any_rho(sa_net, one_thread):
    """pretrained:conditioned: one policy whose behaviour follows the rho it is given."""
    from quietsky.compose import resolve_run

    cond = index()["conditioned"]
    assert cond["recipe"]["rho_range"] == [0.0, 0.3] and resolve("pretrained:conditioned").exists()
    tops = []
    for rho in (0.0, 0.3):
        run = resolve_run("pretrained:conditioned", greedy=True, rho=rho, threads=1)
        assert run.env_config.rho == rho and run.env_config.rho_range is None
        (rec,) = run_episodes(sa_net, run.policy, 1, seed=0, num_envs=1, env_config=run.env_config)
        tops.append(rec.scalars["clean_top_layer_fraction"])
    assert tops[1] > tops[0]  # a larger noise weight flies higher
