"""Training: learnability, determinism, exact resume after SIGKILL, checkpoints (issue 4)."""

import os
import pickle
import signal
import subprocess
import time

import numpy as np
import pytest
import torch

from quietsky.agent.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from quietsky.agent.policy import load_policy
from quietsky.agent.ppo import Budget, make_train_config, train
from quietsky.compose import resolve_policy, run_episodes
from quietsky.experiments.train import run_training
from quietsky.network import build_network
from quietsky.scenario import load_scenario
from tests.builders import crossing_toml, quietsky_cmd, train_args

Q = quietsky_cmd()


@pytest.fixture(scope="module")
def trained(crossing_scenario, tmp_path_factory):
    cfg = make_train_config(0.5, "fast", 0, threads=1, scenario=str(crossing_scenario))
    out = tmp_path_factory.mktemp("run")
    res = run_training(cfg, out, Budget(updates=30))
    return cfg, out, res


def test_learns_better_than_random_after_30_updates(crossing_scenario, trained):
    cfg, out, res = trained
    assert res.updates == 30
    net = build_network(load_scenario(str(crossing_scenario)))
    rand = run_episodes(
        net, resolve_policy("random", net), 8, seed=1, num_envs=8, env_config=cfg.env
    )
    r_rand = np.mean([r.scalars["return_per_aircraft"] for r in rand])
    policy, _ = load_policy(out / "best.pt", greedy=True)
    learned = run_episodes(net, policy, 8, seed=1, num_envs=8, env_config=cfg.env)
    r_learned = np.mean([r.scalars["return_per_aircraft"] for r in learned])
    assert r_learned > r_rand + 0.3 * abs(r_rand), (r_learned, r_rand)


def test_run_directory(trained):
    _, out, res = trained
    for name in (
        "last.pt",
        "best.pt",
        "progress.csv",
        "eval.csv",
        "config.json",
        "manifest.json",
        "learning_curve.png",
    ):
        assert (out / name).exists(), name
    assert any((out / "tb").iterdir())
    rows = (out / "progress.csv").read_text().splitlines()
    assert len(rows) == 1 + res.updates
    assert len((out / "eval.csv").read_text().splitlines()) == 1 + 3  # updates 10, 20, 30


def test_same_seed_same_weights(crossing_scenario, tmp_path):
    cfg = make_train_config(0.5, "fast", 3, threads=1, scenario=str(crossing_scenario))
    a = train(cfg, tmp_path / "a", Budget(updates=3))
    b = train(cfg, tmp_path / "b", Budget(updates=3))
    wa = load_checkpoint(a.out_dir / "last.pt")["model"]
    wb = load_checkpoint(b.out_dir / "last.pt")["model"]
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    c = train(
        make_train_config(0.5, "fast", 4, threads=1, scenario=str(crossing_scenario)),
        tmp_path / "c",
        Budget(updates=1),
    )
    wc = load_checkpoint(c.out_dir / "last.pt")["model"]
    assert not all(torch.equal(wa[k], wc[k]) for k in wa)


@pytest.mark.slow
def test_resume_after_sigkill_gives_identical_weights(crossing_scenario, tmp_path):
    args = [
        "train",
        "--rho",
        "0.5",
        "--scenario",
        str(crossing_scenario),
        "--updates",
        "9",
        "--threads",
        "1",
        "--quiet",
    ]
    straight = tmp_path / "straight"
    subprocess.run(
        [*Q, *args, "--out", str(straight)], check=True, capture_output=True, timeout=300
    )
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        [*Q, *args, "--out", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.time() + 120
    while not (killed / "last.pt").exists():  # the first checkpoint is at update 5 of 9
        assert proc.poll() is None, "finished before it could be killed"
        assert time.time() < deadline
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    at_kill = load_checkpoint(killed / "last.pt")["progress"]["update"]
    assert at_kill < 9
    subprocess.run(
        [*Q, *args, "--out", str(killed), "--resume"], check=True, capture_output=True, timeout=300
    )
    a = load_checkpoint(straight / "last.pt")
    b = load_checkpoint(killed / "last.pt")
    assert b["progress"]["update"] == 9
    assert all(torch.equal(a["model"][k], b["model"][k]) for k in a["model"])
    assert all(
        torch.equal(a["optimizer"]["state"][k]["exp_avg"], b["optimizer"]["state"][k]["exp_avg"])
        for k in a["optimizer"]["state"]
    )
    csv_rows = (killed / "progress.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in csv_rows[1:]] == [str(u) for u in range(1, 10)]


def test_resume_with_other_config_is_refused(crossing_scenario, trained):
    _, out, _ = trained
    cfg = make_train_config(0.2, "fast", 0, threads=1, scenario=str(crossing_scenario))
    with pytest.raises(CheckpointError, match="env.rho: checkpoint 0.5, now 0.2"):
        train(cfg, out, Budget(updates=31), resume=True)


# -- safe loading ----------------------------------------------------------------------------------


def test_corrupt_and_truncated_checkpoints(trained, tmp_path):
    _, out, _ = trained
    data = (out / "last.pt").read_bytes()
    for name, blob in (
        ("truncated.pt", data[: len(data) // 2]),
        ("garbage.pt", b"\x00" * 1000),
        ("empty.pt", b""),
    ):
        p = tmp_path / name
        p.write_bytes(blob)
        with pytest.raises(CheckpointError, match=f"{name}: not a readable quietsky checkpoint"):
            load_checkpoint(p)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_foreign_and_mismatched_checkpoints(trained, tmp_path):
    _, out, _ = trained
    p = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, p)
    with pytest.raises(CheckpointError, match="expected format 'quietsky-checkpoint/1'"):
        load_checkpoint(p)
    ck = load_checkpoint(out / "best.pt")
    ck["model_config"] = {**ck["model_config"], "hidden": 32}
    bad = tmp_path / "mismatch.pt"
    save_checkpoint(bad, {k: v for k, v in ck.items() if k != "format"})
    with pytest.raises(CheckpointError, match="weights do not match the model configuration"):
        load_policy(bad)


class _Evil:
    def __reduce__(self):
        return (os.system, (f"touch {_Evil.marker}",))


def test_loading_never_executes_code(tmp_path):
    _Evil.marker = tmp_path / "pwned"
    p = tmp_path / "evil.pt"
    with p.open("wb") as fh:
        pickle.dump({"format": "quietsky-checkpoint/1", "x": _Evil()}, fh)
    with pytest.raises(CheckpointError):
        load_checkpoint(p)
    torch.save({"format": "quietsky-checkpoint/1", "x": _Evil()}, tmp_path / "evil2.pt")
    with pytest.raises(CheckpointError):
        load_checkpoint(tmp_path / "evil2.pt")
    assert not _Evil.marker.exists()


# -- CLI -------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_cli_train_and_evaluate(crossing_scenario, tmp_path, run_cli):
    out = tmp_path / "cli"
    p = run_cli(*train_args(crossing_scenario, out), via="script")
    assert p.returncode == 0, p.stderr
    assert "trained 2 updates" in p.stdout and "best evaluation at update 2" in p.stdout
    ev = tmp_path / "ev"
    p = run_cli(
        "evaluate", "--policy", out / "best.pt", "--episodes", "3", "--greedy", "--out", ev,
        "--quiet", via="script",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "LOS events / episode" in p.stdout and (ev / "episodes.csv").exists()
    header = (ev / "episodes.csv").read_text().splitlines()[0]
    assert "return_per_aircraft" in header and "clean_los_events" in header
    p = run_cli(
        "evaluate", "--policy", "layer-by-route", "--scenario", crossing_scenario, "--episodes",
        "2", "--quiet", via="script",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    # refusing to clobber, bad checkpoints, bad arguments
    p = run_cli(*train_args(crossing_scenario, out), via="script")
    assert p.returncode == 2 and "pass --resume" in p.stderr
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    p = run_cli("evaluate", "--policy", tmp_path / "bad.pt", via="script")
    assert p.returncode == 2 and "not a readable quietsky checkpoint" in p.stderr
    p = run_cli("train", "--rho", "1.5", "--updates", "1", via="script")
    assert p.returncode == 2 and "argument --rho: expected a finite number in [0, 1]" in p.stderr


def test_resume_refuses_a_changed_scenario_unless_told(tmp_path):
    scn = tmp_path / "c.toml"
    scn.write_text(crossing_toml())
    cfg = make_train_config(0.5, "fast", 0, threads=1, scenario=str(scn))
    out = tmp_path / "run"
    run_training(cfg, out, Budget(updates=5))
    # same array sizes, other numbers: departures 60 s -> 65 s apart
    scn.write_text(crossing_toml(spacing_s=65.0))
    with pytest.raises(CheckpointError, match="changed since this run was checkpointed"):
        run_training(cfg, out, Budget(updates=6), resume=True)
    res = run_training(cfg, out, Budget(updates=6), resume=True, allow_scenario_change=True)
    assert res.updates == 6
    # other sizes: one more aircraft per route
    scn.write_text(crossing_toml(per_route=5))
    with pytest.raises(CheckpointError, match="changed since"):
        run_training(cfg, out, Budget(updates=11), resume=True)
    with pytest.raises(CheckpointError, match="cannot resume on it"):
        run_training(cfg, out, Budget(updates=11), resume=True, allow_scenario_change=True)


def test_a_fresh_run_refuses_a_directory_holding_a_run(crossing_scenario, trained):
    cfg, out, _ = trained
    with pytest.raises(CheckpointError, match="already holds a run"):
        run_training(cfg, out, Budget(updates=1))


def test_a_tiny_time_budget_still_makes_one_update(crossing_scenario, tmp_path):
    cfg = make_train_config(0.5, "fast", 0, threads=1, scenario=str(crossing_scenario))
    res = run_training(cfg, tmp_path / "t", Budget(minutes=1e-9))
    assert res.updates == 1 and (tmp_path / "t" / "learning_curve.png").exists()


@pytest.mark.parametrize("env_preset", ["rich", "rich-risk"])
def test_options_beyond_the_paper_train_and_evaluate(crossing_scenario, tmp_path, env_preset):
    cfg = make_train_config(0.0, "fast", 0, env_preset, threads=1, scenario=str(crossing_scenario))
    run_training(cfg, tmp_path, Budget(updates=1))
    policy, ckpt_cfg = load_policy(tmp_path / "last.pt", greedy=True, max_threads=1)
    assert policy.model.config.own_features == 9 and policy.model.config.intruder_features == 8
    assert ckpt_cfg.env.obs_features == "rich"
    net = build_network(load_scenario(str(crossing_scenario)))
    (rec,) = run_episodes(net, policy, 1, seed=0, num_envs=1, env_config=ckpt_cfg.env)
    assert rec.scalars["aircraft_done"] == net.num_aircraft


def test_anneal_lr_decays_the_learning_rate_to_zero_over_the_budget(crossing_scenario, tmp_path):
    import csv

    cfg = make_train_config(
        0.5, "fast", 0, threads=1, scenario=str(crossing_scenario), anneal_lr=True
    )
    run_training(cfg, tmp_path / "run", Budget(updates=4))
    with open(tmp_path / "run" / "progress.csv") as f:
        lr = [float(r["learning_rate"]) for r in csv.DictReader(f)]
    base = cfg.ppo.learning_rate
    assert lr == pytest.approx([base, 0.75 * base, 0.5 * base, 0.25 * base])


def test_imitation_first_flies_like_the_rule(crossing_scenario, tmp_path):
    """A run that imitates layer-by-route for its updates ends with a greedy policy that
    gives the rule's commands where a command takes effect, in the states it flies into
    itself; a PPO run's first update is a PPO update (a ratio: a KL)."""
    from quietsky.compose import make_env

    def agreement(out) -> float:
        policy, cfg = load_policy(out / "best.pt", greedy=True)
        env = make_env(cfg.env, num_envs=2, autoreset=False)
        rule = resolve_policy("layer-by-route", env.net)
        obs, _ = env.reset(seed=3)
        same = total = 0
        for _ in range(400):
            free = obs.active & (obs.action_mask.sum(-1) > 1)  # level: a command matters
            a = policy.act(obs)
            same += int((a == rule.act(obs))[free].sum())
            total += int(free.sum())
            obs, _, _, _, info = env.step(a)
            if env.sim.state.finished.all():
                break
        return same / max(total, 1)

    kw = dict(threads=1, env_preset="rich-risk-plan", scenario=str(crossing_scenario))
    cfg = make_train_config(0.0, "fast", 0, imitate="layer-by-route", imitate_updates=50, **kw)
    res = run_training(cfg, tmp_path / "bc", Budget(updates=50))
    assert all(h["approx_kl"] == 0.0 for h in res.history)
    losses = [h["policy_loss"] for h in res.history]  # the cross-entropy falls
    assert np.mean(losses[-5:]) < 0.85 * np.mean(losses[:5]), losses  # to the smoothing floor
    ppo = run_training(make_train_config(0.0, "fast", 0, **kw), tmp_path / "ppo", Budget(updates=1))
    assert ppo.history[0]["approx_kl"] != 0.0
    assert agreement(tmp_path / "bc") > 0.9 > 0.7 > agreement(tmp_path / "ppo")


def test_imitation_config_errors():
    from quietsky.agent.config import PPOConfig
    from quietsky.errors import ConfigError

    with pytest.raises(ConfigError, match="imitate must be one of layer-by-route"):
        PPOConfig(imitate="random", imitate_updates=3)
    with pytest.raises(ConfigError, match="go together"):
        PPOConfig(imitate="layer-by-route")
    with pytest.raises(ConfigError, match="go together"):
        PPOConfig(imitate_updates=4)
    with pytest.raises(ConfigError, match="imitate_updates must be an integer"):
        PPOConfig(imitate="layer-by-route", imitate_updates=-1)
    with pytest.raises(ConfigError, match="imitate_smoothing must be a number in"):
        PPOConfig(imitate="layer-by-route", imitate_updates=3, imitate_smoothing=1.0)


def test_select_by_front_scores_every_evaluation(crossing_scenario, tmp_path):
    """With select_by front every evaluation row carries its selection score: the front's
    normalisation by the anchor baselines flown on the same evaluation episodes."""
    import csv

    from quietsky.experiments.front import selection_score
    from quietsky.experiments.train import EVAL_SEED_OFFSET, selection_anchors

    cfg = make_train_config(
        0.0, "fast", 0, threads=1, scenario=str(crossing_scenario), select_by="front"
    )
    run_training(cfg, tmp_path / "r", Budget(updates=1))
    with (tmp_path / "r" / "eval.csv").open() as fh:
        (row,) = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    net = build_network(load_scenario(str(crossing_scenario)))
    anchors = selection_anchors(cfg, net, cfg.seed + EVAL_SEED_OFFSET)
    assert anchors["hold-lowest"]["clean_los_events"] > 0  # the crossing has LOS at one layer
    assert row["selection_score"] == pytest.approx(selection_score(row, anchors, 0.0))
    best = load_checkpoint(tmp_path / "r" / "best.pt")
    assert best["eval"]["selection_score"] == pytest.approx(row["selection_score"])


def test_evaluations_can_fly_jittered_schedules(crossing_scenario):
    """eval_jitter_s moves only the evaluation episodes' departures: the training env and the
    rest of the configuration are the run's."""
    import dataclasses

    from quietsky.experiments.train import evaluation_config

    cfg = make_train_config(0.0, "fast", 0, threads=1, scenario=str(crossing_scenario))
    assert evaluation_config(cfg) is cfg
    jit = make_train_config(
        0.0, "fast", 0, threads=1, scenario=str(crossing_scenario), eval_jitter_s=60.0
    )
    ev = evaluation_config(jit)
    assert jit.env.departure_jitter_s == 0.0 and ev.env.departure_jitter_s == 60.0
    assert dataclasses.replace(ev.env, departure_jitter_s=0.0) == cfg.env and ev.ppo == jit.ppo
