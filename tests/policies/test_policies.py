import numpy as np
import pytest

from quietsky.compose import resolve_policy, run_episodes
from quietsky.env.observation import build_observation
from quietsky.policies import BASELINES
from quietsky.sim.core import Simulator


@pytest.fixture(scope="module")
def obs(sa_net):
    sim = Simulator(sa_net, 2, neighbour_radius_m=2500.0)
    rng = np.random.default_rng(1)
    for _ in range(100):
        sim.step(rng.integers(0, 3, (2, sim.max_aircraft)))
    return build_observation(sim)


@pytest.mark.parametrize("name", BASELINES)
def test_every_baseline_gives_valid_actions(sa_net, obs, name):
    p = resolve_policy(name, sa_net)
    p.reset(np.ones(2, dtype=bool), [1, 2])
    a = p.act(obs)
    assert a.shape == obs.active.shape
    assert set(np.unique(a[obs.active])) <= {0, 1, 2}


def test_random_respects_mask_and_seed(sa_net, obs):
    p = resolve_policy("random", sa_net)
    p.reset(np.ones(2, dtype=bool), [7, 8])
    a1 = p.act(obs)
    valid = np.take_along_axis(obs.action_mask, a1[..., None], -1)[..., 0]
    assert valid[obs.active].all()
    p.reset(np.ones(2, dtype=bool), [7, 8])
    assert np.array_equal(p.act(obs), a1)
    p.reset(np.ones(2, dtype=bool), [9, 10])
    assert not np.array_equal(p.act(obs), a1)


def test_layer_by_route_flies_assigned_layers(sa_net):
    p = resolve_policy("layer-by-route", sa_net)
    (rec,) = run_episodes(sa_net, p, 1)
    assert (
        rec.scalars["clean_los_events"]
        < 0.5
        * run_episodes(sa_net, resolve_policy("always-climb", sa_net), 1)[0].scalars[
            "clean_los_events"
        ]
    )


def test_climb_avoid_steps_aside(sa_net, obs):
    p = resolve_policy("climb-avoid", sa_net)
    a = p.act(obs)
    # with an empty sky it climbs whenever it can
    empty = obs.__class__(**{**obs.__dict__, "intr_mask": np.zeros_like(obs.intr_mask)})
    b = p.act(empty)
    can = obs.action_mask[..., 2] & obs.active
    assert (b[can] == 2).all()
    assert (a[can] != 2).any()  # traffic makes it hold or step aside somewhere


def test_climb_if_worth_it_weighs_the_remaining_route(sa_net, obs):
    """Without an energy weight every climb is worth it (always-climb where climbing is
    possible); with one, only aircraft with enough route left climb, and the shorter the route
    left the likelier they hold."""
    free = resolve_policy("climb-if-worth-it:rho=0.3,energy=0", sa_net)
    can = obs.action_mask[..., 2] & obs.active
    a = free.act(obs)
    assert (a[can] == 2).all() and (a[obs.active & ~can] == 1).all()
    costly = resolve_policy("climb-if-worth-it:rho=0.1,energy=0.5", sa_net)
    b = costly.act(obs)
    climb, hold = can & (b == 2), can & (b == 1)
    assert climb.any() and hold.any()
    # at one layer, every climbing aircraft has more route left than every holding one
    for layer in np.unique(obs.layer[can]):
        c, h = climb & (obs.layer == layer), hold & (obs.layer == layer)
        if c.any() and h.any():
            assert obs.remaining_m[c].min() > obs.remaining_m[h].max()
    assert (
        resolve_policy("climb-if-worth-it:rho=0,energy=1", sa_net).act(obs)[obs.active] == 1
    ).all()


@pytest.mark.parametrize(
    "name", ["climb-if-worth-it:rho=0.9,energy=0.2", "climb-if-worth-it:speed=3",
             "climb-if-worth-it:rho"],
)  # fmt: skip
def test_climb_if_worth_it_checks_its_weights(sa_net, name):
    with pytest.raises(ValueError, match="rho|climb-if-worth-it"):
        resolve_policy(name, sa_net)
