"""The compiled simulator and observation kernels against the numpy reference: the same state,
metrics, observations and rewards after every step, bit for bit."""

from dataclasses import fields, replace

import numpy as np
import pytest

from quietsky.errors import ConfigError
from quietsky.network import build_network
from quietsky.scenario import load_scenario
from quietsky.sim.core import SimConfig, Simulator, compiled_kernels

pytest.importorskip("numba")


def _differs(a, b) -> str | None:
    """Name of the first array field of dataclasses ``a``, ``b`` that differs (nan == nan)."""
    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            same = x.dtype == y.dtype and x.shape == y.shape
            if not (same and np.array_equal(x, y, equal_nan=x.dtype.kind == "f")):
                return f.name
    return None


def _same(a, b, path: str = "") -> None:
    """Equal nested outputs (arrays bit for bit, dataclasses, dicts, sequences, scalars)."""
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, path
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), path
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif hasattr(a, "__dataclass_fields__"):
        for f in fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    else:
        assert a == b or (a != a and b != b), (path, a, b)


def _episode_pair(net, cfg, num_envs, rng):
    sims = [Simulator(net, num_envs, replace(cfg, kernel=k)) for k in ("numpy", "numba")]
    assert not sims[0].compiled and sims[1].compiled
    steps = 0
    while not sims[0].state.finished.all():
        actions = rng.integers(0, 3, (num_envs, sims[0].max_aircraft))
        for s in sims:
            s.step(actions)
        steps += 1
        bad = _differs(sims[0].state, sims[1].state) or _differs(sims[0].metrics, sims[1].metrics)
        assert bad is None, f"step {steps}: {bad}"
    return sims, steps


@pytest.mark.parametrize(
    "cfg",
    [SimConfig(), SimConfig.paper(), SimConfig(substeps=3, neighbour_list_steps=3)],
    ids=["default", "paper", "substeps3"],
)
def test_whole_episodes_equal_the_reference(sa_net, rng, cfg):
    sims, steps = _episode_pair(sa_net, cfg, 2, rng)
    assert steps > 600  # whole episodes, every kind of motion: take-offs, climbs, turns, arrivals
    for e in range(2):
        _same(sims[0].episode_result(e), sims[1].episode_result(e))
    assert sims[1].metrics.los_events.sum() > 0  # random actions meet: LOS is exercised


def test_a_dense_generated_city_equals_the_reference(tmp_path, rng):
    from quietsky.experiments.scaling import generated_scenario

    net = build_network(load_scenario(generated_scenario(20, 6.0, 2, tmp_path)))
    sims, _ = _episode_pair(net, SimConfig(), 1, rng)
    assert sims[1].metrics.los_events.sum() > 100


@pytest.mark.parametrize("preset", ["default", "paper", "rich-risk"])
def test_env_outputs_equal_the_reference(sa_net, monkeypatch, preset):
    from quietsky.env.vector import ENV_PRESETS, VectorEnv

    cfg = ENV_PRESETS[preset].with_(scenario="south-austin")
    envs = []
    for k in ("numpy", "numba"):
        monkeypatch.setenv("QUIETSKY_KERNEL", k)
        envs.append(VectorEnv(cfg, 2, network=sa_net))
    assert envs[1].sim.compiled and not envs[0].sim.compiled
    _same(envs[0].reset(seed=3), envs[1].reset(seed=3))
    rng = np.random.default_rng(5)
    episodes = 0
    for t in range(700):
        actions = rng.integers(0, 3, (2, envs[0].max_aircraft))
        out = [env.step(actions) for env in envs]
        _same(out[0], out[1], f"step {t}")
        episodes += len(out[0][4]["episodes"])
    assert episodes >= 2


def test_rank_nearest_equals_the_reference_below_k(rng):
    from quietsky.env import kernels
    from quietsky.env.observation import _rank_nearest

    for _ in range(50):
        n, groups = int(rng.integers(0, 400)), int(rng.integers(1, 40))
        group = rng.integers(0, groups, n)
        d = rng.uniform(0, 2500, n)
        d[rng.random(n) < 0.3] = 100.0  # ties keep input order
        d[rng.random(n) < 0.05] = 1e5  # beyond the packed range
        for K in (1, 3, 16, 500):
            want = np.minimum(_rank_nearest(group, d), K)
            assert np.array_equal(kernels.rank_nearest(group, d, groups, K), want)


def test_kernel_choice_is_checked(sa_net, monkeypatch):
    with pytest.raises(ConfigError, match="kernel must be one of auto, numba, numpy"):
        SimConfig(kernel="fortran")
    monkeypatch.setenv("QUIETSKY_KERNEL", "fast")
    with pytest.raises(ConfigError, match="QUIETSKY_KERNEL must be one of"):
        Simulator(sa_net, 1)
    monkeypatch.setenv("QUIETSKY_KERNEL", "numpy")
    assert not Simulator(sa_net, 1).compiled  # "auto" follows the variable
    assert Simulator(sa_net, 1, SimConfig(kernel="numba")).compiled  # an explicit choice wins


def test_without_numba_auto_falls_back_and_numba_says_how_to_install(sa_net, monkeypatch):
    import sys

    monkeypatch.delenv("QUIETSKY_KERNEL", raising=False)
    monkeypatch.setitem(sys.modules, "quietsky.sim.kernels", None)  # import fails
    assert compiled_kernels("auto", sa_net, None) is None
    with pytest.raises(ImportError, match=r"pip install 'quietsky\[fast\]'"):
        compiled_kernels("numba", sa_net, None)
