"""``sweep``, ``plot``, ``reproduce`` and ``pretrained``: studies over ρ."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from quietsky.cli import args as A


def _sweep_config(args):
    from quietsky.experiments.sweep import SweepConfig, parse_rho_range

    pretrained = getattr(args, "pretrained", False)
    return SweepConfig(
        rhos=parse_rho_range(args.rho),
        seeds=args.seeds if args.seeds is not None else (1 if pretrained else 3),
        source="pretrained" if pretrained else "train",
        preset=args.preset,
        env_preset=args.env_preset,
        scenario=args.scenario,
        train_updates=args.updates,
        eval_episodes=args.episodes,
        conditioned=getattr(args, "conditioned", False),
        conditioned_updates=getattr(args, "conditioned_updates", None),
        conditioned_rhos=getattr(args, "conditioned_rhos", None),
        snapshot_every=getattr(args, "snapshot_every", None),
        **{k: v for k, v in A.dcb_env(args).items()},
        energy_weights=getattr(args, "energy_weights", (0.0,)),
        energy_term=getattr(args, "energy_term", "power"),
    )


def _progress_cb(total: int, quiet: bool, label: str):
    bar = A.progress(total, "cell", label, quiet)
    return bar, (lambda res: bar.update(1, res["cell"]))


def cmd_sweep(args) -> int:
    from quietsky.experiments.sweep import cells_of, run_sweep
    from quietsky.scenario import load_scenario

    cfg = _sweep_config(args)
    load_scenario(cfg.scenario)  # a bad --scenario fails before the progress bar
    out = A.out_dir(args.out or f"runs/sweep-{'pretrained' if args.pretrained else args.preset}")
    bar, cb = _progress_cb(len(cells_of(cfg)), args.quiet, "sweep")
    try:
        run_sweep(
            cfg,
            out,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            on_done=cb,
            allow_scenario_change=args.allow_scenario_change,
        )
    finally:
        bar.close()
    print(
        f"sweep finished: {len(cfg.rhos)} rho"
        + (
            f" x {len(cfg.energy_weights)} energy weights ({len(cfg.grid())} on the simplex)"
            if any(cfg.energy_weights)
            else ""
        )
        + f" x {cfg.seeds} seed(s) + "
        + (f"{cfg.seeds} rho-conditioned + " if cfg.conditioned else "")
        + f"{len(cfg.baselines)} baselines -> {out}/ (results.csv, zones.csv.gz, summary.csv)"
    )
    print(f"figures: quietsky plot {out} --out {out / 'figures'}")
    return 0


def cmd_plot(args) -> int:
    from quietsky.experiments.energy_study import energy_markdown, has_energy_cells
    from quietsky.experiments.figures import plot_all
    from quietsky.experiments.report import fronts_section
    from quietsky.experiments.sweep import SweepResults
    from quietsky.io import atomic_write_text

    res = SweepResults.load(args.results)  # a missing or unfinished sweep fails first
    other = SweepResults.load(args.vs) if args.vs else None
    out = A.out_dir(args.out or Path(args.results) / "figures")
    paths = plot_all(res, out)
    print(fronts_section(res))
    if has_energy_cells(res.config):
        text = energy_markdown(res.rows, other.rows if other else None, args.vs)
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


def _int_list(text: str | None, option: str) -> list[int] | None:
    if text is None:
        return None
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise A.CliError(f"{option} {text!r}: expected a comma list of update counts, e.g. 40,80")
    return values


def cmd_curve(args) -> int:
    from quietsky.experiments.curve import curve_markdown, prepare_curve, run_curve

    out = Path(args.sweep)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    updates = _int_list(args.updates, "--updates")
    _, tasks = prepare_curve(out, args.episodes, modes, updates)
    total = len(tasks)
    bar, cb = _progress_cb(total, args.quiet, "curve")
    try:
        res = run_curve(out, args.episodes, modes, updates, args.workers, cb)
    finally:
        bar.close()
    print(curve_markdown(res).rsplit("\n\n", 1)[0])  # the report's section, less its image
    print(f"wrote {out / 'curve.csv'} and {out / 'curve.png'} (.svg)")
    return 0


def cmd_reproduce(args) -> int:
    from quietsky.experiments import report as R
    from quietsky.experiments.sweep import cells_of

    if sum((args.quick, args.pretrained, args.front, args.beyond)) > 1:
        raise A.CliError(
            "--quick, --pretrained, --front and --beyond are different studies; choose one"
        )
    if args.beyond:
        return _reproduce_beyond(args)
    curve = None
    if args.pretrained:
        cfg = R.pretrained_study(args.episodes)
    elif args.front:
        cfg = R.FRONT
        curve = {"episodes": R.FRONT_CURVE_EPISODES, "updates": R.FRONT_CURVE_UPDATES}
    else:
        cfg = R.QUICK if args.quick else R.FULL
    if args.episodes and not args.pretrained:
        cfg = dataclasses.replace(cfg, eval_episodes=args.episodes)
        if curve:
            curve["episodes"] = min(curve["episodes"], args.episodes)
    kind = next(
        (k for k, on in (("-pretrained", args.pretrained), ("-quick", args.quick),
                         ("-front", args.front)) if on),
        "",
    )  # fmt: skip
    out = A.out_dir(args.out or f"runs/reproduce{kind}")
    bar, cb = _progress_cb(len(cells_of(cfg)), args.quiet, "reproduce")
    command = (
        "quietsky " + " ".join(sys.argv[1:])
        if sys.argv[1:2] == ["reproduce"]
        else "quietsky reproduce"
        + (" --quick" if args.quick else "")
        + (" --pretrained" if args.pretrained else "")
        + (" --front" if args.front else "")
    )
    try:
        res = R.reproduce(
            out,
            config=cfg,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            on_done=cb,
            command=command,
            allow_scenario_change=args.allow_scenario_change,
            curve=curve,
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


def _reproduce_beyond(args) -> int:
    from quietsky.experiments.beyond import HEADWAYS, POLICIES, run_beyond

    out = A.out_dir(args.out or "runs/reproduce-beyond")
    with A.progress(len(POLICIES) * len(HEADWAYS), "run", "beyond", args.quiet) as bar:
        run_beyond(out, args.scenario, args.episodes or 10, on_done=lambda r: bar.update(1))
    print((out / "beyond.md").read_text(), end="")
    print(f"written to {out}/ (beyond.csv, beyond.md, beyond.png, beyond.svg)")
    return 0


def cmd_pretrained(args) -> int:
    from quietsky.pretrained import index

    if args.pretrained_command == "list":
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
        return 0
    from quietsky.experiments.pretrained import PRETRAINED_DIR, export_pretrained

    dest = A.out_dir(args.to or PRETRAINED_DIR, "--to")
    idx = export_pretrained(
        args.sweep,
        args.seed,
        dest,
        command=f"quietsky pretrained export {args.sweep} --seed {args.seed}",
    )
    verb = "re-recorded the evaluations of" if "re_recorded" in idx["recipe"] else "exported"
    print(f"{verb} {len(idx['policies'])} policies in {dest}/")
    return 0
