"""Typed configurations of the ``quietsky`` commands: one frozen dataclass per command (or group
of commands), every field documented once by its attribute docstring, each built from the
parsed command line by one ``from_args`` and then the only thing the command reads.

* :mod:`.train`: :class:`~quietsky.commands.train.RunConfig` (``train``: scenario, env, model,
  PPO, budget, run directory);
* :mod:`.episodes`: ``EpisodesConfig`` (``simulate``, ``evaluate``);
* :mod:`.study`: ``sweep_from_args`` (``SweepConfig`` + ``ExecutorConfig``),
  ``ReproduceConfig``, ``CurveConfig``, ``PlotConfig``;
* :mod:`.tools`: replay, noise maps, exports, ``validate-sim``, ``plan``;
* :mod:`.kit`: benchmarks, scenario tools, shipped policies.

They sit between the CLI and the layers they configure (import-linter checks it), so the
library can build the same runs without the command line.
"""
