"""``bench scale``: the env step cost of generated cities, traffic x1 to x100."""

from __future__ import annotations

from quietsky import __version__
from quietsky.commands.kit import BenchScaleConfig


def cmd_bench_scale(args) -> int:
    from quietsky.bench import bench_scale
    from quietsky.cli.args import out_dir
    from quietsky.experiments.scaling import (
        fit_exponent,
        physics_checks,
        plot_scale,
        scale_markdown,
    )
    from quietsky.io import atomic_write_json, atomic_write_text
    from quietsky.provenance import machine

    cfg = BenchScaleConfig.from_args(args)
    out = out_dir(cfg.out) if cfg.out else None
    print(
        f"quietsky {__version__} · city scale · generated cities (seed {cfg.seed}) · one env · "
        "always-climb · full env step (sim, observations, rewards, metrics), one episode each"
    )
    print(f"machine: {machine()}")
    rows = bench_scale(cfg.levels, seed=cfg.seed)
    exponent = fit_exponent([r["mean_airborne"] for r in rows], [r["s_per_step"] for r in rows])
    physics = physics_checks() if cfg.physics else None
    text = scale_markdown(rows, exponent, physics)
    print(text)
    if out is not None:
        cols = list(rows[0])
        csv = (
            ",".join(cols)
            + "\n"
            + "".join(
                ",".join(f"{r[c]:.6g}" if isinstance(r[c], float) else str(r[c]) for c in cols)
                + "\n"
                for r in rows
            )
        )
        atomic_write_text(out / "scale.csv", csv)
        atomic_write_json(
            out / "scale.json",
            {"machine": machine(), "rows": rows, "exponent": exponent, "physics": physics},
        )
        atomic_write_text(out / "scale.md", text + "\n")
        plot_scale(rows, exponent, out)
        print(f"written to {out}/ (scale.csv, scale.json, scale.md, scale.png, scale.svg)")
    return 0
