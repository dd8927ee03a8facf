"""Exporting a sweep's policies as the shipped set (quietsky.experiments.pretrained)."""

import json

from quietsky.experiments.pretrained import PRETRAINED_DIR, export_pretrained
from quietsky.experiments.sweep import SweepConfig, run_sweep


def test_a_per_rho_export_keeps_the_shipped_conditioned_policy_and_says_how_it_selected(
    crossing_scenario, tmp_path
):
    cfg = SweepConfig(
        rhos=(0.0, 1.0), seeds=1, scenario=str(crossing_scenario), train_updates=1,
        eval_episodes=2, baselines=("always-climb",), select_by="front",
    )  # fmt: skip
    out = tmp_path / "sweep"
    run_sweep(cfg, out, backend="local", workers=1)
    dest = tmp_path / "shipped"
    dest.mkdir()
    shipped = json.loads((PRETRAINED_DIR / "index.json").read_text())
    (dest / "index.json").write_text(json.dumps(shipped))
    idx = export_pretrained(out, 0, dest, command="test")
    # the per-rho set is the sweep's, the conditioned entry the one that was shipped
    assert sorted(idx["policies"]) == ["0", "1"]
    assert idx["conditioned"] == shipped["conditioned"]
    for rho in ("0", "1"):
        entry = idx["policies"][rho]
        assert (dest / entry["file"]).read_bytes() == (
            out / f"cells/rho{rho}-seed0/best.pt"
        ).read_bytes()
    assert "selection score" in idx["recipe"]["selection"]
    assert idx["recipe"]["sweep"]["select_by"] == "front"
    assert json.loads((dest / "index.json").read_text()) == json.loads(json.dumps(idx))
    # into an empty folder: no conditioned policy to keep
    fresh = tmp_path / "fresh"
    idx = export_pretrained(out, 0, fresh)
    assert "conditioned" not in idx and (fresh / "rho0.pt").exists()
