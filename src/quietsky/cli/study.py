"""``sweep``, ``curve``, ``plot`` and ``pretrained``: studies over ρ (``reproduce``:
:mod:`quietsky.cli.reproduce`)."""

from __future__ import annotations

from quietsky.cli import args as A
from quietsky.commands.kit import PretrainedConfig
from quietsky.commands.study import CurveConfig, ExecutorConfig, PlotConfig, sweep_from_args
from quietsky.experiments.sweep.config import SweepConfig


def _progress_cb(total: int, quiet: bool, label: str):
    bar = A.progress(total, "cell", label, quiet)
    return bar, (lambda res: bar.update(1, res["cell"]))


def cmd_sweep(args) -> int:
    """The command line's boundary: the namespace becomes a SweepConfig and an ExecutorConfig
    here, and only here."""
    cfg, executor = sweep_from_args(args)
    return sweep(cfg, executor, quiet=args.quiet)


def sweep(cfg: SweepConfig, executor: ExecutorConfig, quiet: bool = False) -> int:
    from quietsky.experiments.sweep import cells_of, run_sweep
    from quietsky.scenario import load_scenario

    load_scenario(cfg.scenario)  # a bad --scenario fails before the progress bar
    out = A.out_dir(executor.out)
    bar, cb = _progress_cb(len(cells_of(cfg)), quiet, "sweep")
    try:
        run_sweep(
            cfg,
            out,
            backend=executor.executor,
            workers=executor.workers,
            address=executor.address,
            on_done=cb,
            allow_scenario_change=executor.allow_scenario_change,
        )
    finally:
        bar.close()
    per_rho = (
        f"{len(cfg.rhos)} rho"
        + (
            f" x {len(cfg.energy_weights)} energy weights ({len(cfg.grid())} on the simplex)"
            if any(cfg.energy_weights)
            else ""
        )
        + f" x {cfg.seeds} seed(s) + "
    )
    cond = f"{cfg.seeds} rho-conditioned" if cfg.conditioned else ""
    if cfg.conditioned_only:
        cond += f" (evaluated at {len(cfg.rhos)} rho)"
    print(
        "sweep finished: "
        + ("" if cfg.conditioned_only else per_rho)
        + (f"{cond} + " if cond else "")
        + f"{len(cfg.baselines)} baselines -> {out}/ (results.csv, zones.csv.gz, summary.csv)"
    )
    print(f"figures: quietsky plot {out} --out {out / 'figures'}")
    return 0


def cmd_plot(args) -> int:
    return plot(PlotConfig.from_args(args))


def plot(cfg: PlotConfig) -> int:
    from quietsky.experiments.energy_study import energy_markdown, has_energy_cells
    from quietsky.experiments.figures import plot_all
    from quietsky.experiments.report import fronts_section
    from quietsky.experiments.sweep import SweepResults
    from quietsky.io import atomic_write_text

    res = SweepResults.load(cfg.results)  # a missing or unfinished sweep fails first
    other = SweepResults.load(cfg.vs) if cfg.vs else None
    out = A.out_dir(cfg.out)
    paths = plot_all(res, out)
    print(fronts_section(res))
    if has_energy_cells(res.config):
        text = energy_markdown(res.rows, other.rows if other else None, cfg.vs)
        atomic_write_text(out / "energy-front.md", text + "\n")
        paths.append(out / "energy-front.md")
        print(text)
    print(f"wrote {len(paths)} files to {out}/:")
    for p in paths:
        if p.suffix == ".png":
            print(f"  {p.stem} (.png, .svg)")
        elif p.suffix == ".md":
            print(f"  {p.name}")
    return 0


def cmd_curve(args) -> int:
    return curve(CurveConfig.from_args(args), quiet=args.quiet)


def curve(cfg: CurveConfig, quiet: bool = False) -> int:
    from quietsky.experiments.curve import curve_markdown, prepare_curve, run_curve

    out, modes = cfg.sweep, list(cfg.modes)
    updates = list(cfg.updates) if cfg.updates is not None else None
    _, tasks = prepare_curve(out, cfg.episodes, modes, updates)
    total = len(tasks)
    bar, cb = _progress_cb(total, quiet, "curve")
    try:
        res = run_curve(out, cfg.episodes, modes, updates, cfg.workers, cb)
    finally:
        bar.close()
    print(curve_markdown(res).rsplit("\n\n", 1)[0])  # the report's section, less its image
    print(f"wrote {out / 'curve.csv'} and {out / 'curve.png'} (.svg)")
    return 0


def cmd_pretrained(args) -> int:
    from quietsky.pretrained import index

    cfg = PretrainedConfig.from_args(args)
    if cfg.action == "list":
        idx = index()
        if not idx["policies"]:
            print("no pretrained policies in this installation")
            return 0
        recipe = idx["recipe"]
        print(
            f"recipe: {recipe['command'] or '(sweep)'}; seed {recipe['seed']}; "
            f"{recipe['evaluation']}"
        )
        for rho, entry in sorted(idx["policies"].items(), key=lambda kv: float(kv[0])):
            s = entry["evaluation"]["sampled"]["summary"]
            print(
                f"  pretrained:rho={rho:<4}  clean LOS {s['clean_los_events']['mean']:6.1f}  "
                f"clean noise {s['clean_median_noise_increase_db']['mean']:.2f} dB  "
                f"top {s['clean_top_layer_fraction']['mean']:.3f}  ({entry['file']})"
            )
        cond = idx.get("conditioned")
        if cond is not None:
            lo, hi = cond["recipe"]["rho_range"]
            print(
                f"  pretrained:conditioned  one policy for every rho in [{lo:g}, {hi:g}] "
                f"(evaluate --rho R)  ({cond['file']})"
            )
            for rho, s in (cond.get("evaluation") or {}).get("sampled", {}).items():
                print(
                    f"    at rho={rho:<4}  clean LOS {s['clean_los_events']['mean']:6.1f}  "
                    f"clean noise {s['clean_median_noise_increase_db']['mean']:.2f} dB  "
                    f"top {s['clean_top_layer_fraction']['mean']:.3f}"
                )
        return 0
    from quietsky.experiments.pretrained import PRETRAINED_DIR, export_pretrained

    assert cfg.sweep is not None  # export has a sweep
    dest = A.out_dir(cfg.to or PRETRAINED_DIR, "--to")
    from quietsky.experiments.sweep import read_sweep_config

    idx = export_pretrained(cfg.sweep, cfg.seed, dest, command=cfg.command)
    sweep = read_sweep_config(cfg.sweep)
    if sweep.conditioned_only:
        what = "the conditioned policy" if sweep.source == "train" else "its evaluations"
        print(f"{'exported' if sweep.source == 'train' else 're-recorded'} {what} in {dest}/")
        return 0
    verb = "re-recorded the evaluations of" if sweep.source == "pretrained" else "exported"
    cond = " and the conditioned policy" if sweep.conditioned else ""
    print(f"{verb} {len(idx['policies'])} policies{cond} in {dest}/")
    return 0
