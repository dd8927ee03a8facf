"""D2MAV-A: parameter count and the masked attention (issue 4 acceptance 1, 2)."""

import pytest
import torch
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from quietsky.agent.model import D2MAVA, ModelConfig, count_parameters
from quietsky.agent.ppo import PPO_PRESETS
from quietsky.errors import ConfigError


def test_paper_preset_has_660996_parameters():
    assert count_parameters(D2MAVA(ModelConfig(5, 3, 256, 512))) == 660_996
    assert count_parameters(D2MAVA(PPO_PRESETS["paper"].model)) == 660_996


@pytest.fixture
def model():
    torch.manual_seed(0)
    return D2MAVA(ModelConfig(hidden=32, trunk=64)).eval()


def batch(B=6, K=8, seed=1):
    g = torch.Generator().manual_seed(seed)
    own = torch.rand(B, 5, generator=g)
    intr = torch.rand(B, K, 3, generator=g)
    mask = torch.rand(B, K, generator=g) > 0.4
    return own, intr, mask


def test_shapes_and_finite(model):
    own, intr, mask = batch()
    logits, value = model(own, intr, mask)
    assert logits.shape == (6, 3) and value.shape == (6,)
    assert torch.isfinite(logits).all() and torch.isfinite(value).all()


#: the model fixture is built once per test and never changed: examples may share it
SHARED_MODEL = settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@SHARED_MODEL
@given(batch_seed=st.integers(0, 2**32 - 1), perm_seed=st.integers(0, 2**32 - 1))
@example(batch_seed=1, perm_seed=3)  # the original case
def test_permuting_intruders_changes_nothing(model, batch_seed, perm_seed):
    own, intr, mask = batch(seed=batch_seed)
    perm = torch.randperm(intr.shape[1], generator=torch.Generator().manual_seed(perm_seed))
    a = model(own, intr, mask)
    b = model(own, intr[:, perm], mask[:, perm])
    assert torch.allclose(a[0], b[0], atol=1e-6) and torch.allclose(a[1], b[1], atol=1e-6)


@SHARED_MODEL
@given(
    batch_seed=st.integers(0, 2**32 - 1),
    fill=st.floats(-100.0, 100.0),
    n_pad=st.integers(1, 8),
)
@example(batch_seed=1, fill=7.0, n_pad=5)  # the original case
def test_padded_rows_change_nothing(model, batch_seed, fill, n_pad):
    own, intr, mask = batch(seed=batch_seed)
    a = model(own, intr, mask)
    garbage = torch.where(mask[..., None], intr, torch.full_like(intr, fill))
    b = model(own, garbage, mask)
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])
    # adding padded rows
    pad = torch.rand(6, n_pad, 3)
    c = model(
        own, torch.cat([intr, pad], 1), torch.cat([mask, torch.zeros(6, n_pad, dtype=bool)], 1)
    )
    assert torch.allclose(a[0], c[0], atol=1e-6) and torch.allclose(a[1], c[1], atol=1e-6)


def test_no_intruders_gives_zero_context_and_finite_outputs(model):
    own, intr, mask = batch()
    mask[:] = False
    logits, value = model(own, intr, mask)
    assert torch.isfinite(logits).all() and torch.isfinite(value).all()
    empty = model(own, intr[:, :0], mask[:, :0])
    assert torch.allclose(empty[0], logits, atol=1e-6)
    # and a gradient flows
    loss = logits.sum() + value.sum()
    loss.backward()
    assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)


def test_action_mask_removes_commands(model):
    own, intr, mask = batch()
    amask = torch.tensor([[False, True, True]] * 3 + [[False, True, False]] * 3)
    logits, _ = model(own, intr, mask, amask)
    assert torch.isinf(logits[~amask]).all() and torch.isfinite(logits[amask]).all()
    probs = torch.softmax(logits, -1)
    assert torch.allclose(probs[3:, 1], torch.ones(3))


def test_attention_ignores_unmasked_order_but_not_content(model):
    own, intr, mask = batch()
    a = model(own, intr, mask)[0]
    intr2 = intr.clone()
    intr2[mask] += 0.5
    assert not torch.allclose(a, model(own, intr2, mask)[0])


def test_config_validation():
    with pytest.raises(ValueError, match="hidden"):
        ModelConfig(hidden=0)


def test_hat_weights_interpolate_between_neighbouring_knots():
    from quietsky.agent.model import hat_weights

    knots = torch.tensor([0.0, 0.05, 0.1, 0.3])
    rho = torch.tensor([-1.0, 0.0, 0.025, 0.05, 0.07, 0.2, 0.3, 0.9])
    w = hat_weights(rho, knots)
    expect = torch.tensor([
        [1, 0, 0, 0], [1, 0, 0, 0], [0.5, 0.5, 0, 0], [0, 1, 0, 0],
        [0, 0.6, 0.4, 0], [0, 0, 0.5, 0.5], [0, 0, 0, 1], [0, 0, 0, 1],
    ], dtype=torch.float32)  # fmt: skip
    assert torch.allclose(w, expect, atol=1e-6)
    assert torch.allclose(w.sum(1), torch.ones(len(rho)))


def test_rho_heads_at_a_knot_are_that_knots_head():
    from quietsky.agent.model import hat_weights

    torch.manual_seed(0)
    cfg = ModelConfig(
        own_features=6, intruder_features=3, hidden=8, trunk=16, rho_knots=(0, 0.1, 0.3)
    )
    model = D2MAVA(cfg)
    assert model.policy_head.out_features == 9 and model.value_head.out_features == 3
    own = torch.rand(4, 6)
    own[:, -1] = torch.tensor([0.0, 0.1, 0.3, 0.2])
    intr, imask = torch.rand(4, 2, 3), torch.ones(4, 2, dtype=torch.bool)
    logits, value = model(own, intr, imask)
    assert logits.shape == (4, 3) and value.shape == (4,)
    # recompute by hand: trunk on [e_own, a, phi], knot k's head picked at rho = knot k
    with torch.no_grad():
        e_own = model.act(model.own_encoder(own))
        e_int = model.act(model.intruder_encoder(intr))
        alpha = torch.softmax(torch.einsum("bkh,bh->bk", e_int, e_own @ model.w_score.weight), 1)
        a = torch.tanh(model.w_context(torch.einsum("bk,bkh->bh", alpha, e_int)))
        phi = hat_weights(own[:, -1], torch.tensor([0.0, 0.1, 0.3]))
        h = model.act(model.trunk2(model.act(model.trunk1(torch.cat([e_own, a, phi], 1)))))
        heads = model.policy_head(h).view(4, 3, 3)
        for b, k in ((0, 0), (1, 1), (2, 2)):
            assert torch.allclose(logits[b], heads[b, k], atol=1e-6)
            assert value[b] == pytest.approx(float(model.value_head(h)[b, k]), abs=1e-6)
        assert torch.allclose(logits[3], 0.5 * heads[3, 1] + 0.5 * heads[3, 2], atol=1e-6)
    with pytest.raises(ConfigError, match="increasing"):
        ModelConfig(rho_knots=(0.1, 0.0))
    with pytest.raises(ConfigError, match="two or more"):
        ModelConfig(rho_knots=(0.1,))
