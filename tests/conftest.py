import numpy as np
import pytest
from hypothesis import settings

from quietsky.network import build_network
from quietsky.scenario import load_scenario

# Reproducible by default (the same examples every run, as CI needs); explore new ones with
# `pytest --hypothesis-profile=explore`.
settings.register_profile("default", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None, max_examples=2000)
settings.load_profile("default")


@pytest.fixture(scope="session")
def south_austin():
    return load_scenario("south-austin")


@pytest.fixture(scope="session")
def sa_net(south_austin):
    return build_network(south_austin)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def city(tmp_path_factory):
    """A small hand-built network (tests/builders.small_city_toml) for CLI smoke tests."""
    from tests.builders import small_city_toml

    p = tmp_path_factory.mktemp("scn") / "small-city.toml"
    p.write_text(small_city_toml())
    return p


@pytest.fixture(scope="session")
def crossing_scenario(tmp_path_factory):
    """The two-route crossing scenario (tests/builders.crossing_toml) as a file."""
    from tests.builders import crossing_toml

    p = tmp_path_factory.mktemp("scn") / "crossing.toml"
    p.write_text(crossing_toml())
    return p


@pytest.fixture
def run_cli(capsys):
    """``run_cli(*args)``: run ``quietsky ARGS``, return ``(returncode, stdout, stderr)``
    (a :class:`tests.builders.CliResult`).

    ``via="main"`` (default) runs ``quietsky.cli.main`` in this process (argparse's exits give
    the status; the output is what capsys captured); ``via="script"`` runs the installed console
    script and ``via="module"`` ``python -m quietsky.cli`` in a subprocess (``timeout``, ``env``
    and ``cwd`` go to it). ``check=True`` asserts exit status 0, showing the output if not.
    """
    from tests.builders import CliResult, quietsky_process

    def run(*args, via="main", check=False, **kw):
        if via == "main":
            from quietsky.cli import main

            assert not kw, f"{sorted(kw)}: for a subprocess only"
            try:
                code = main([str(a) for a in args])
            except SystemExit as e:  # argparse errors
                code = 0 if e.code is None else e.code
            out, err = capsys.readouterr()
            res = CliResult(code, out, err)
        else:
            res = quietsky_process(*args, via=via, **kw)
        if check:
            assert res.returncode == 0, res.stdout + res.stderr
        return res

    return run


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory, crossing_scenario):
    """``best.pt`` of a 2-update training run on the crossing scenario (one thread)."""
    from quietsky.agent.ppo import Budget, make_train_config
    from quietsky.experiments.train import run_training

    cfg = make_train_config(0.5, "fast", 0, threads=1, scenario=str(crossing_scenario))
    out = tmp_path_factory.mktemp("tiny-run")
    run_training(cfg, out, Budget(updates=2))
    return out / "best.pt"
