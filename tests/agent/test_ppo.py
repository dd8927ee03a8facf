"""GAE against a slow per-trajectory reference, the loss, presets and budgets (issue 4)."""

import math

import numpy as np
import pytest
import torch

from quietsky.agent.ppo import (
    PPO_PRESETS,
    Budget,
    PPOConfig,
    gae,
    improves,
    make_train_config,
    ppo_loss,
)
from quietsky.errors import ConfigError


def slow_gae(r, v, term, trunc, active, next_v, trunc_v, gamma, lam):
    """Walk each slot's trajectories forwards, then compute GAE backwards per trajectory."""
    T, N = r.shape
    adv = np.zeros((T, N))
    for n in range(N):
        t = 0
        while t < T:
            if not active[t, n]:
                t += 1
                continue
            traj = []
            while t < T and active[t, n]:
                traj.append(t)
                if term[t, n] or trunc[t, n]:
                    break
                t += 1
            last_t = traj[-1]
            if term[last_t, n]:
                tail = 0.0
            elif trunc[last_t, n]:
                tail = trunc_v[last_t, n]
            elif last_t == T - 1:
                tail = next_v[n]
            else:
                tail = 0.0  # the slot went inactive without a done flag
            a = 0.0
            for k in reversed(range(len(traj))):
                s = traj[k]
                nxt = v[traj[k + 1], n] if k + 1 < len(traj) else tail
                delta = r[s, n] + gamma * nxt - v[s, n]
                a = delta + gamma * lam * (a if k + 1 < len(traj) else 0.0)
                adv[s, n] = a
            t = last_t + 1
    return adv


@pytest.mark.parametrize("seed", range(5))
def test_gae_equals_slow_reference(seed):
    rng = np.random.default_rng(seed)
    T, N = 16, 12
    active = rng.random((T, N)) < 0.8
    term = active & (rng.random((T, N)) < 0.1)
    trunc = active & ~term & (rng.random((T, N)) < 0.05)
    # the env guarantees continuation: an active slot without a done flag is active next step
    for t in range(T - 1):
        active[t + 1] |= active[t] & ~term[t] & ~trunc[t]
    term &= active
    trunc &= active
    r = rng.normal(size=(T, N))
    v = rng.normal(size=(T, N)) * active
    next_v = rng.normal(size=N)
    trunc_v = rng.normal(size=(T, N)) * trunc
    adv, ret = gae(r, v, term, trunc, active, next_v, trunc_v, 0.97, 0.9)
    ref = slow_gae(r, v, term, trunc, active, next_v, trunc_v, 0.97, 0.9)
    assert np.allclose(adv, ref)
    assert np.allclose(ret, np.where(active, ref + v, 0.0))
    assert not adv[~active].any()


def test_gae_hand_computed():
    # one slot: r = 1 each step, V = 0, terminated at step 2 of 3
    r = np.ones((3, 1))
    v = np.zeros((3, 1))
    term = np.array([[False], [False], [True]])
    adv, _ = gae(
        r, v, term, np.zeros_like(term), np.ones_like(term), np.zeros(1), np.zeros((3, 1)), 0.5, 1.0
    )
    assert adv[:, 0].tolist() == [1.75, 1.5, 1.0]
    # truncation bootstraps from its final value, the rollout cut from next_values
    trunc = term.copy()
    adv, _ = gae(
        r,
        v,
        np.zeros_like(term),
        trunc,
        np.ones_like(term),
        np.zeros(1),
        np.full((3, 1), 2.0) * trunc,
        0.5,
        1.0,
    )
    assert adv[2, 0] == 2.0
    adv, _ = gae(
        r,
        v,
        np.zeros_like(term),
        np.zeros_like(term),
        np.ones_like(term),
        np.array([4.0]),
        np.zeros((3, 1)),
        0.5,
        1.0,
    )
    assert adv[2, 0] == 3.0


def test_ppo_loss_pieces():
    B = 5
    logits = torch.zeros(B, 3, requires_grad=True)
    values = torch.zeros(B, requires_grad=True)
    actions = torch.tensor([0, 1, 2, 1, 0])
    old_logp = torch.full((B,), -math.log(3))
    adv = torch.tensor([1.0, -1.0, 2.0, 0.0, 1.0])
    ret = torch.ones(B)
    loss, st = ppo_loss(logits, values, actions, old_logp, adv, ret, 0.2, 0.5, 0.01)
    assert st["policy_loss"] == pytest.approx(-adv.mean().item())  # ratio 1
    assert st["entropy"] == pytest.approx(math.log(3))
    assert st["value_loss"] == pytest.approx(0.5)
    assert st["approx_kl"] == pytest.approx(0.0) and st["clip_fraction"] == 0.0
    assert loss.item() == pytest.approx(-0.6 + 0.25 - 0.01 * math.log(3), abs=1e-6)
    # masked commands: entropy over the valid ones, finite gradients
    masked = torch.tensor([[0.0, 0.0, float("-inf")]] * B, requires_grad=True)
    loss, st = ppo_loss(
        masked,
        values,
        torch.tensor([0, 1, 0, 1, 0]),
        torch.full((B,), -math.log(2)),
        adv,
        ret,
        0.2,
        0.5,
        0.01,
        value_loss="huber",
    )
    assert st["entropy"] == pytest.approx(math.log(2))
    loss.backward()
    assert torch.isfinite(masked.grad).all()


def test_imitation_loss_hand_computed():
    from quietsky.agent.losses import imitation_loss

    inf = float("-inf")
    # two samples with a choice (uniform over 3, and over 2), one with a single valid command
    logits = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, inf], [inf, 0.0, inf]], requires_grad=True)
    values = torch.tensor([0.0, 1.0, 2.0], requires_grad=True)
    ret = torch.tensor([1.0, 1.0, 0.0])
    loss, st = imitation_loss(logits, values, torch.tensor([2, 0, 1]), ret, 0.5)
    ce = (math.log(3) + math.log(2)) / 2  # the forced sample is left out of the mean
    assert st["policy_loss"] == pytest.approx(ce)
    assert st["value_loss"] == pytest.approx(0.5 * (1 + 0 + 4) / 3)
    assert st["approx_kl"] == 0.0 and st["clip_fraction"] == 0.0
    assert loss.item() == pytest.approx(ce + 0.5 * st["value_loss"], abs=1e-6)
    loss.backward()
    assert torch.isfinite(logits.grad).all()
    assert logits.grad[0, 2] < 0 < logits.grad[0, 0]  # towards the teacher's command
    # smoothing 0.1: 0.9 on the teacher's command, 0.1 shared by the other valid ones
    _, st = imitation_loss(logits, values, torch.tensor([2, 0, 1]), ret, 0.5, smoothing=0.1)
    assert st["policy_loss"] == pytest.approx(ce)  # uniform rows: every target costs the same
    skewed = torch.tensor([[0.0, 0.0, 2.0]])
    _, st = imitation_loss(
        skewed, torch.zeros(1), torch.tensor([2]), torch.zeros(1), 0.5, smoothing=0.1
    )
    lp = torch.log_softmax(skewed, -1)[0]
    want = -(0.9 * lp[2] + 0.05 * lp[0] + 0.05 * lp[1]).item()
    assert st["policy_loss"] == pytest.approx(want)


def test_presets_and_config_validation():
    assert set(PPO_PRESETS) == {"fast", "paper"}
    p = PPO_PRESETS["paper"]
    assert (p.learning_rate, p.clip_coef, p.ent_coef, p.vf_coef, p.value_loss) == (
        1e-5,
        0.4,
        1e-3,
        0.01,
        "huber",
    )
    assert (
        p.minibatch_size,
        p.epochs,
        p.gamma,
        p.gae_lambda,
        p.rollout_steps,
        p.num_envs,
        p.hidden,
    ) == (512, 6, 0.95, 0.95, 32, 5, 256)
    assert not p.norm_adv
    for name in PPO_PRESETS:
        cfg = make_train_config(0.3, name, 1)
        assert cfg.env.rho == 0.3 and cfg.seed == 1
    with pytest.raises(ValueError, match="unknown preset"):
        make_train_config(0.3, "slow")
    with pytest.raises(ValueError, match="rho must be"):
        make_train_config(3.0)
    with pytest.raises(ValueError, match="minibatch_size"):
        PPOConfig(minibatch_size=0)


def test_budget():
    with pytest.raises(ValueError, match="give a budget"):
        Budget()
    with pytest.raises(ValueError, match=r"must be in \(0, "):
        Budget(updates=0)
    b = Budget(updates=3, minutes=1.0)
    assert not b.spent(2, 100, 10.0) and b.spent(3, 100, 10.0) and b.spent(1, 1, 61.0)


def test_select_by_front_keeps_the_best_selection_score(crossing_scenario, tmp_path):
    """best.pt follows the evaluation key select_by names: here the return rises at every
    evaluation while the selection score peaks at the second."""
    import dataclasses

    from quietsky.agent.checkpoint import load_checkpoint
    from quietsky.agent.ppo import train

    scores = {1: -0.5, 2: -0.1, 3: -0.3}

    def evaluate(model, cfg, update):
        return {"return_per_aircraft": float(update), "selection_score": scores[update]}

    for select_by, want in (("return", 3), ("front", 2)):
        cfg = make_train_config(
            0.0, "fast", 0, threads=1, scenario=str(crossing_scenario), select_by=select_by
        )
        cfg = dataclasses.replace(cfg, ppo=dataclasses.replace(cfg.ppo, eval_every=1))
        res = train(cfg, tmp_path / select_by, Budget(updates=3), evaluate=evaluate)
        assert res.best_update == want
        assert load_checkpoint(tmp_path / select_by / "best.pt")["eval"]["update"] == want


def test_select_by_is_checked():
    from quietsky.agent.config import conditioned_env

    with pytest.raises(ConfigError, match="select_by must be one of return, front"):
        PPOConfig(select_by="los")
    rho, extra = conditioned_env(rho_range=(0.0, 1.0))
    with pytest.raises(ConfigError, match="a rho-conditioned policy is selected by return"):
        make_train_config(rho, select_by="front", **extra)
    with pytest.raises(ConfigError, match=r"eval_jitter_s must be a number in \[0, 3600\] s"):
        PPOConfig(eval_jitter_s=-1.0)


def test_best_checkpoint_ties_go_to_the_later_one():
    assert improves(-20.0, -21.0)
    assert improves(-20.72, -20.72)  # a plateaued greedy evaluation keeps the newer weights
    assert not improves(-21.0, -20.0)
    assert improves(-1e9, -float("inf"))  # the first evaluation always becomes best


def test_progress_reads_the_best_value_of_checkpoints_before_its_rename():
    from quietsky.agent.ppo import Progress

    old = {"update": 7, "best_eval_return": -0.5, "best_update": 5}
    p = Progress.from_dict(old)
    assert (p.best_eval_value, p.best_update, p.update) == (-0.5, 5, 7)
    assert Progress.from_dict(p.to_dict()) == p and "best_eval_return" not in p.to_dict()
