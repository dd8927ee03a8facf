"""One policy for every rho (issue 14 item 2): rho as an input, drawn per env and episode."""

import json

import numpy as np
import pytest

from quietsky.env import ENV_ID, make
from quietsky.errors import ConfigError
from quietsky.experiments.sweep import SweepConfig, SweepError, SweepResults, run_sweep


def test_each_env_draws_its_rho_per_episode_and_the_reward_uses_it(crossing_scenario):
    kw = {"scenario": str(crossing_scenario), "rho_input": True, "rho_range": (0.2, 0.8)}
    env = make(ENV_ID, num_envs=3, **kw)
    obs, _ = env.reset(seed=5)
    rhos = env.rho.copy()
    assert np.all((rhos >= 0.2) & (rhos <= 0.8)) and len(set(rhos)) == 3
    again = make(ENV_ID, num_envs=1, **kw)
    again.reset(seed=5)
    assert again.rho[0] == rhos[0]  # episode 0 of seed 5: the same rho however many envs
    seen = set()
    for _ in range(400):
        obs, rew, term, trunc, info = env.step(np.full(obs.active.shape, 2))
        act = info["acted"]
        for e in range(3):  # r = -rho_e * noise - (1 - rho_e) * separation, per env
            expect = (
                -env.rho[e] * info["reward_noise"][e]
                - (1 - env.rho[e]) * info["reward_separation"][e]
            )
            if not info["episodes"]:
                assert np.allclose(rew[e][act[e]], expect[act[e]], atol=1e-6)
        # the ownship's last feature is its env's rho
        e, a = np.argwhere(obs.active)[0]
        assert obs.own[e, a, -1] == pytest.approx(env.rho[e], abs=1e-6)
        for ep in info["episodes"]:
            seen.add(ep["rho"])
    assert len(seen) >= 2  # new episodes, new rho


def test_bad_rho_ranges(crossing_scenario):
    with pytest.raises(ConfigError, match="rho_range needs rho_input"):
        make(ENV_ID, scenario=str(crossing_scenario), rho_range=(0.0, 1.0))
    with pytest.raises(ConfigError, match="0 <= lo <= hi <= 1"):
        make(ENV_ID, scenario=str(crossing_scenario), rho_input=True, rho_range=(0.5, 1.5))
    with pytest.raises(ConfigError, match="rho_values needs rho_input"):
        make(ENV_ID, scenario=str(crossing_scenario), rho_values=(0.0, 1.0))
    with pytest.raises(ConfigError, match="numbers in \\[0, 1\\]"):
        make(ENV_ID, scenario=str(crossing_scenario), rho_input=True, rho_values=(0.0, 2.0))
    with pytest.raises(ConfigError, match="not both"):
        make(
            ENV_ID,
            scenario=str(crossing_scenario),
            rho_input=True,
            rho_range=(0, 1),
            rho_values=(0.5,),
        )


def test_a_rho_list_is_drawn_from_with_its_repeats_as_weights(crossing_scenario):
    kw = {"scenario": str(crossing_scenario), "rho_input": True, "rho_values": (0.0, 0.0, 0.0, 0.3)}
    env = make(ENV_ID, num_envs=64, **kw)
    env.reset(seed=2)
    assert set(env.rho) <= {0.0, 0.3}
    zero = float(np.mean(env.rho == 0.0))
    assert 0.55 < zero < 0.95  # drawn 3 times in 4 (64 draws)
    one = make(ENV_ID, num_envs=1, **kw)
    one.reset(seed=2)
    assert one.rho[0] == env.rho[0]  # the same episode gets the same rho
    at = env.config.at_rho(0.1)  # evaluation: every episode at one rho
    assert at.rho == 0.1 and at.rho_choices is None and at.rho_input


def test_per_env_advantage_normalisation():
    from quietsky.agent.losses import normalise_per_env

    # 2 steps x 2 envs x 2 slots: env 0 has large advantages, env 1 small ones
    adv = np.array([[10.0, 30.0, 0.1, 0.0], [20.0, 0.0, 0.3, 0.2]])
    act = np.array([[True, True, True, False], [True, False, True, True]])
    out = normalise_per_env(adv, act, num_envs=2)
    for cols in ((0, 1), (2, 3)):
        x = out[:, cols][act[:, cols]]
        assert x.mean() == pytest.approx(0.0, abs=1e-9)
        assert x.std(ddof=1) == pytest.approx(1.0, rel=1e-6)
    assert out[0, 3] == 0.0 and out[1, 1] == 0.0  # inactive entries stay 0
    e0 = np.array([10.0, 30.0, 20.0])
    assert out[0, 0] == pytest.approx((10.0 - e0.mean()) / e0.std(ddof=1))


def test_conditioned_runs_normalise_advantages_per_env_by_default():
    from quietsky.agent.config import TrainConfig, make_train_config

    cond = make_train_config(0.1, rho_input=True, rho_values=(0.0, 0.2))
    assert cond.ppo.norm_adv_by == "env"
    assert make_train_config(0.1).ppo.norm_adv_by == "minibatch"
    assert (
        make_train_config(
            0.1, rho_input=True, rho_range=(0, 1), norm_adv_by="minibatch"
        ).ppo.norm_adv_by
        == "minibatch"
    )
    back = TrainConfig.from_dict(cond.to_dict())
    assert back == cond and back.env.rho_values == (0.0, 0.2)
    old = cond.to_dict()
    del old["ppo"]["norm_adv_by"], old["env"]["rho_values"]  # a checkpoint from before
    assert TrainConfig.from_dict(old).ppo.norm_adv_by == "minibatch"
    with pytest.raises(ConfigError, match="norm_adv_by must be one of"):
        make_train_config(0.1, norm_adv_by="batch")


def test_rho_arguments_parse_a_value_a_range_or_a_list():
    import argparse

    from quietsky.cli.args import rho_list, rho_or_range

    assert rho_or_range("0.3") == 0.3
    assert rho_or_range("0:0.3") == (0.0, 0.3)
    assert rho_or_range("0,0,0.1") == [0.0, 0.0, 0.1]
    assert rho_list("0,0.1,0.1") == (0.0, 0.1, 0.1)
    for bad in ("0,,0.1", "0,1.5"):
        with pytest.raises(argparse.ArgumentTypeError):
            rho_or_range(bad)
    from quietsky.experiments.sweep import SweepError

    with pytest.raises(SweepError, match="needs conditioned"):
        SweepConfig(rhos=(0.0, 0.1), conditioned_rhos=(0.0,))
    cfg = SweepConfig(rhos=(0.0, 0.1), conditioned=True, conditioned_rhos=(0.0, 0.0, 0.1))
    assert SweepConfig.from_dict(cfg.__dict__ | {"conditioned_rhos": [0.0, 0.0, 0.1]}) == cfg


@pytest.mark.slow
def test_train_a_range_and_evaluate_at_any_rho(crossing_scenario, tmp_path, run_cli):
    scn = crossing_scenario
    run = tmp_path / "cond"
    r = run_cli(
        "train", "--rho", "0:1", "--scenario", scn, "--updates", "2", "--threads", "1", "--out",
        run, "--quiet", via="script",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["env"]["rho_input"] is True and cfg["env"]["rho_range"] == [0.0, 1.0]
    out = {}
    for rho in ("0", "1"):
        r = run_cli(
            "evaluate", "--policy", run / "last.pt", "--rho", rho, "--episodes", "1", "--threads",
            "1", "--out", tmp_path / f"ev{rho}", via="script",
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert f"rho {rho}" in r.stdout
        out[rho] = r.stdout
    bad = run_cli("train", "--rho", "1:0", via="script")
    assert bad.returncode == 2 and "LO < HI" in bad.stderr
    run = tmp_path / "list"
    r = run_cli(
        "train", "--rho", "0,0,0.5", "--scenario", scn, "--updates", "10", "--threads", "1",
        "--snapshot-every", "10", "--out", run, "--quiet", via="script",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["env"]["rho_values"] == [0.0, 0.0, 0.5] and cfg["ppo"]["norm_adv_by"] == "env"
    assert cfg["ppo"]["rho_knots"] == [0.0, 0.5]  # the list's own values
    assert (run / "snapshots" / "best-u000010.pt").exists()
    bad = run_cli(
        "train", "--rho", "0", "--scenario", scn, "--updates", "1", "--snapshot-every", "7",
        "--out", tmp_path / "bad", via="script",
    )  # fmt: skip
    assert bad.returncode == 2 and "multiple of the preset's eval_every" in bad.stderr
    assert not (tmp_path / "bad").exists()


@pytest.mark.slow
def test_a_conditioned_study_cell(crossing_scenario, tmp_path):
    cfg = SweepConfig(
        rhos=(0.0, 0.5, 1.0), seeds=1, scenario=str(crossing_scenario), train_updates=1, eval_episodes=2,
        conditioned=True, baselines=("always-climb", "hold-lowest"),
    )  # fmt: skip
    run_sweep(cfg, tmp_path, backend="local", workers=1)
    res = SweepResults.load(tmp_path)
    got = {(r["policy"], r["rho"]) for r in res.rows}
    for mode in ("sampled", "greedy"):
        for rho in cfg.rhos:
            assert (f"conditioned-{mode}", rho) in got and (f"learned-{mode}", rho) in got
    from quietsky.experiments.front import front_report

    fronts = front_report(res.rows)
    assert all(f.hv_conditioned is not None for f in fronts)
    done = json.loads((tmp_path / "cells/conditioned-seed0/done.json").read_text())
    assert len(done["evals"]) == 6  # 3 rho x 2 modes, every file hashed


def test_a_conditioned_only_study_and_its_export(crossing_scenario, tmp_path, run_cli):
    """``--conditioned-only``: no per-rho cells, the conditioned policy evaluated on the grid,
    its fronts and figures, and ``pretrained export`` ships it beside the per-rho set."""
    from quietsky.experiments.figures import plot_all
    from quietsky.experiments.front import front_report
    from quietsky.experiments.pretrained import PRETRAINED_DIR, export_pretrained

    with pytest.raises(SweepError, match="conditioned_only needs conditioned"):
        SweepConfig(rhos=(0.0,), conditioned_only=True)
    cfg = SweepConfig(
        rhos=(0.0, 1.0), seeds=1, scenario=str(crossing_scenario), train_updates=1,
        eval_episodes=2, conditioned=True, conditioned_only=True,
        baselines=("always-climb", "hold-lowest"),
    )  # fmt: skip
    out = tmp_path / "sweep"
    run_sweep(cfg, out, backend="local", workers=1)
    assert sorted(p.name for p in (out / "cells").iterdir()) == ["conditioned-seed0"]
    res = SweepResults.load(out)
    assert {r["policy"] for r in res.rows} == {
        "conditioned-sampled", "conditioned-greedy", "always-climb", "hold-lowest"
    }  # fmt: skip
    for f in front_report(res.rows):  # its policies are the learned front
        assert f.hv_learned == f.hv_conditioned and f.front_learned
    stems = {p.stem for p in plot_all(res, tmp_path / "figures")}
    assert {"fig1_altitude_clean", "fig2_noise_box_paper", "fig5_pareto"} <= stems
    # exported into a copy of the shipped set: the per-rho policies stay as they are
    dest = tmp_path / "shipped"
    dest.mkdir()
    shipped = json.loads((PRETRAINED_DIR / "index.json").read_text())
    (dest / "index.json").write_text(json.dumps(shipped))
    idx = export_pretrained(out, 0, dest, command="test")
    assert idx["policies"] == shipped["policies"]
    cond = idx["conditioned"]
    assert cond["cell"] == "conditioned-seed0" and cond["recipe"]["rho_range"] == [0.0, 1.0]
    assert (dest / "conditioned.pt").read_bytes() == (
        out / "cells/conditioned-seed0/best.pt"
    ).read_bytes()
    evals = json.loads((out / "cells/conditioned-seed0/eval-greedy-rho1.json").read_text())
    los = [e["scalars"]["clean_los_events"] for e in evals["episodes"]]
    assert cond["evaluation"]["greedy"]["1"]["clean_los_events"]["mean"] == pytest.approx(
        np.mean(los)
    )
    assert json.loads((dest / "index.json").read_text()) == json.loads(json.dumps(idx))
    p = run_cli("sweep", "--rho", "0", "--conditioned-only", "--out", tmp_path / "x", via="script")
    assert p.returncode == 2 and "conditioned_only needs conditioned" in p.stderr


def test_re_recording_the_shipped_conditioned_policy_alone(crossing_scenario, tmp_path):
    """``sweep --pretrained --conditioned --conditioned-only`` then ``pretrained export``: only the
    conditioned policy's evaluation is replaced, checked against its own recipe."""
    import shutil

    from quietsky.errors import ConfigError
    from quietsky.experiments.pretrained import PRETRAINED_DIR, export_pretrained

    shipped = json.loads((PRETRAINED_DIR / "index.json").read_text())
    preset = shipped["conditioned"]["recipe"]["sweep"]["env_preset"]
    cfg = SweepConfig(
        rhos=(0.0, 0.3), seeds=1, scenario=str(crossing_scenario), eval_episodes=2,
        source="pretrained", conditioned=True, conditioned_only=True, baselines=(),
        env_preset=preset,
    )  # fmt: skip
    run_sweep(cfg, tmp_path / "sweep", backend="local", workers=1)
    dest = tmp_path / "shipped"
    dest.mkdir()
    index = json.loads(json.dumps(shipped))
    index["conditioned"]["recipe"]["sweep"].update(eval_episodes=2, scenario=str(crossing_scenario))
    (dest / "index.json").write_text(json.dumps(index))
    shutil.copy(PRETRAINED_DIR / "conditioned.pt", dest / "conditioned.pt")
    out = export_pretrained(tmp_path / "sweep", dest=dest)
    assert out["policies"] == shipped["policies"]  # the per-rho set untouched
    cond = out["conditioned"]
    assert set(cond["evaluation"]["greedy"]) == {"0", "0.3"}
    assert "--conditioned-only --episodes 2 " in cond["recipe"]["re_recorded"]
    assert "re_recorded" not in out["recipe"] or out["recipe"] == shipped["recipe"]
    index["conditioned"]["recipe"]["sweep"]["eval_seed"] += 1  # another protocol: refused
    (dest / "index.json").write_text(json.dumps(index))
    with pytest.raises(ConfigError, match="eval_seed is"):
        export_pretrained(tmp_path / "sweep", dest=dest)
