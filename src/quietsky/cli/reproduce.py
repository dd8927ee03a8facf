"""``reproduce``: the whole study (sweep, figures, Markdown report), or the beyond study."""

from __future__ import annotations

import sys

from quietsky.cli import args as A
from quietsky.cli.study import _progress_cb
from quietsky.commands.study import ReproduceConfig


def cmd_reproduce(args) -> int:
    """The command line's boundary: the namespace becomes a ReproduceConfig here, and only
    here."""
    return reproduce(ReproduceConfig.from_args(args, sys.argv[1:]), quiet=args.quiet)


def reproduce(cfg: ReproduceConfig, quiet: bool = False) -> int:
    from quietsky.experiments import report as R
    from quietsky.experiments.sweep import cells_of

    if cfg.sweep is None:
        return _reproduce_beyond(cfg, quiet)
    ex = cfg.executor
    out = A.out_dir(ex.out)
    bar, cb = _progress_cb(len(cells_of(cfg.sweep)), quiet, "reproduce")
    try:
        res = R.reproduce(
            out,
            config=cfg.sweep,
            backend=ex.executor,
            workers=ex.workers,
            address=ex.address,
            on_done=cb,
            command=cfg.command,
            allow_scenario_change=ex.allow_scenario_change,
            curve=cfg.curve,
        )
    finally:
        bar.close()
    print(
        f"study finished in {res['wall_s'] / 60:.1f} min: report {res['report']}, "
        f"{len(res['figures'])} figure files in {out / 'figures'}/"
    )
    for c in res["checks"]:
        print(f"  [{'ok' if c.passed else 'FAILED'}] {c.name}: {c.value}")
    return 0


def _reproduce_beyond(cfg: ReproduceConfig, quiet: bool) -> int:
    from quietsky.experiments.beyond import HEADWAYS, POLICIES, run_beyond

    out = A.out_dir(cfg.executor.out)
    with A.progress(len(POLICIES) * len(HEADWAYS), "run", "beyond", quiet) as bar:
        run_beyond(out, cfg.scenario, cfg.beyond_episodes, on_done=lambda r: bar.update(1))
    print((out / "beyond.md").read_text(), end="")
    print(f"written to {out}/ (beyond.csv, beyond.md, beyond.png, beyond.svg)")
    return 0
