"""A sweep's configuration and its cells: what to train and evaluate, and where it lives.

A cell is one training run (one ρ, one seed) or one baseline. Training cells live in
``cells/rho<R>-seed<S>/`` where ``<R>`` is the canonical text of ρ (:func:`rho_text`: the
shortest decimal that reads back as exactly that float), so two different ρ values never share
a directory (0.3 and 0.3000001 are ``rho0.3`` and ``rho0.3000001``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from quietsky.agent.config import IMITATION_RULES, SELECTIONS
from quietsky.env.reward import ENERGY_TERMS
from quietsky.errors import DataError, QuietskyError
from quietsky.io import read_json_file
from quietsky.limits import MAX_EPISODES, MAX_SEEDS, MAX_SWEEP_CELLS
from quietsky.policies import BASELINES

EVAL_MODES = ("sampled", "greedy")
SOURCES = ("train", "pretrained")


class SweepError(QuietskyError, ValueError):
    """Bad sweep arguments, or a directory holding a different sweep."""


def rho_text(rho: float) -> str:
    """Canonical, collision-free text of a ρ value: ``repr`` without a trailing ``.0``
    (0 -> "0", 0.5 -> "0.5", 0.3000001 -> "0.3000001")."""
    text = repr(float(rho))
    return text[:-2] if text.endswith(".0") else text


def parse_rho_range(text: str) -> tuple[float, ...]:
    """``"0:1:0.1"`` (start:stop:step, stop included), ``"0,0.5,1"`` or ``"0.3"``."""
    text = text.strip()
    try:
        parts = [float(p) for p in text.split(":" if ":" in text else ",") if p.strip()]
    except ValueError:
        parts = None
    if parts is None or (":" in text and len(parts) != 3):
        raise SweepError(
            f"--rho {text!r}: expected start:stop:step (e.g. 0:1:0.1) or a comma list "
            "(e.g. 0,0.5,1)"
        )
    if not all(np.isfinite(parts)):
        raise SweepError(f"--rho {text!r}: every value must be a finite number")
    if ":" in text:
        start, stop, step = parts
        if step <= 0:
            raise SweepError(f"--rho {text!r}: the step must be > 0")
        count = np.floor((stop - start) / step + 1e-9) + 1
        if count > MAX_SWEEP_CELLS:
            raise SweepError(
                f"--rho {text!r}: {count:,.0f} values, more than the limit of "
                f"{MAX_SWEEP_CELLS:,} sweep cells; use a coarser step"
            )
        values = [round(start + k * step, 10) for k in range(max(int(count), 0))]
    else:
        values = parts
    if not values:
        raise SweepError(f"--rho {text!r} is an empty range; e.g. 0:1:0.1 gives 0, 0.1, ..., 1")
    bad = [v for v in values if not 0.0 <= v <= 1.0]
    if bad:
        raise SweepError(f"--rho {text!r}: every rho must be in [0, 1], got {bad[0]:g}")
    return tuple(dict.fromkeys(values))


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep trains and evaluates (sweep.json holds it)."""

    #: the allowed values of the fields that have a fixed set
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {
        "source": SOURCES,
        "energy_term": ENERGY_TERMS,
        "imitate": IMITATION_RULES,
        "select_by": tuple(SELECTIONS),
    }

    rhos: tuple[float, ...]
    """the rho grid: one policy per rho (and seed)"""
    seeds: int = 3
    """training seeds per rho"""
    preset: str = "fast"
    """PPO preset: fast or paper"""
    env_preset: str = "default"
    """env preset: default, paper, rich, risk, rich-risk, rich-route-risk, rich-risk-priority,
    rich-route-risk-priority, rich-risk-plan, rich-route-risk-plan, rich-risk-los-plan or
    rich-risk-jitter"""
    scenario: str = "south-austin"
    """built-in name (south-austin, lakeside) or path to a scenario .toml"""
    train_updates: int = 250
    """PPO updates per (rho, seed) cell (a deterministic budget)"""
    eval_episodes: int = 100
    """evaluation episodes per policy"""
    eval_seed: int = 20250117
    """first seed of the evaluation episodes, the same for every policy"""
    baselines: tuple[str, ...] = BASELINES
    """the baselines evaluated next to the learned policies"""
    eval_modes: tuple[str, ...] = EVAL_MODES
    """how the learned policies are evaluated: sampled, greedy or both"""
    source: str = "train"
    """train: train every cell; pretrained: evaluate the policies shipped with the package (one
    per rho, the seed recorded in their index) instead of training"""
    conditioned: bool = False
    """also one rho-conditioned policy per seed (rho uniform on the grid's range), evaluated at
    every rho of the grid on the same episodes as the per-rho policies"""
    conditioned_updates: int | None = None
    """PPO updates of each rho-conditioned policy; None: train_updates"""
    conditioned_rhos: tuple[float, ...] | None = None
    """the list each rho-conditioned policy draws its training rho from, a value given twice
    drawn twice as often (None: uniform on the grid's range)"""
    conditioned_only: bool = False
    """only the rho-conditioned policies (conditioned): no per-rho cells are trained, the rho
    grid is where the conditioned policies are evaluated"""
    snapshot_every: int | None = None
    """keep each cell's best.pt every this many updates (cells/<cell>/snapshots/; a multiple
    of the preset's evaluation interval, 10 for fast) for learning curves (quietsky curve)"""
    dcb_headway_s: float = 0.0
    """ground-delay DCB of every cell's env (quietsky.dcb): headway (s) at every node; 0: off"""
    dcb_nodes: tuple[tuple[str, float], ...] = ()
    """per-node DCB headways overriding it: (name, s) pairs"""
    dcb_replan_s: float = 0.0
    """rolling DCB re-plan interval (s); 0: the static plan"""
    energy_weights: tuple[float, ...] = (0.0,)
    """the energy axis of a 2-D weight grid: one cell per (rho, w_E, seed) with the weights
    (rho, w_E, 1 - rho - w_E) on the simplex (points off it are skipped; the separation weight
    is the rest); 0 alone: no energy term"""
    energy_term: str = "power"
    """power: battery energy above level flight; per-climb: the fixed penalty of 0.05 per climb
    (energy weights 0.05), at every rho"""
    imitate: str = ""
    """a rule every trained cell imitates for its first imitate_updates updates before PPO
    (quietsky.agent.ppo): layer-by-route, climb-avoid, always-climb or hold-lowest"""
    imitate_updates: int = 0
    """updates of imitation (with imitate)"""
    imitate_smoothing: float = 0.1
    """label smoothing of the imitation (the share of the target on the other valid commands)"""
    select_by: str = "return"
    """what picks each per-rho cell's best.pt: return, or front (its rho's weighting of the
    front's normalised noise and LOS, both protocols; quietsky.agent.config.PPOConfig);
    conditioned cells are selected by return"""
    eval_jitter_s: float = 0.0
    """departure jitter (s) of every trained cell's in-training evaluation episodes, the ones
    that pick best.pt (0: the cell's own env; the sweep's own evaluation is unchanged)"""

    def __post_init__(self) -> None:
        from quietsky.agent.config import PPOConfig
        from quietsky.agent.ppo import PPO_PRESETS
        from quietsky.dcb import check_dcb_nodes
        from quietsky.env.vector import ENV_PRESETS
        from quietsky.errors import ConfigError
        from quietsky.sim.core import SimConfig

        if not self.rhos:
            raise SweepError("the rho range is empty")
        for r in self.rhos:
            if not 0.0 <= r <= 1.0:
                raise SweepError(f"every rho must be in [0, 1], got {r:g}")
        limits = {"seeds": MAX_SEEDS, "train_updates": 10**9, "eval_episodes": MAX_EPISODES}
        for name, limit in limits.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= limit:
                raise SweepError(f"{name} must be an integer in [1, {limit:,}], got {v!r}")
        for name in ("conditioned_updates", "snapshot_every"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise SweepError(f"{name} must be an integer >= 1 or unset, got {v!r}")
        if self.conditioned_rhos is not None:
            cr = self.conditioned_rhos
            if not cr or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and 0.0 <= v <= 1.0
                for v in cr
            ):
                raise SweepError(f"conditioned_rhos must be rho values in [0, 1], got {cr!r}")
            if not self.conditioned:
                raise SweepError("conditioned_rhos needs conditioned (--conditioned)")
        if self.conditioned_only and not self.conditioned:
            raise SweepError("conditioned_only needs conditioned (--conditioned)")
        if self.snapshot_every is not None:
            every = PPO_PRESETS[self.preset].eval_every if self.preset in PPO_PRESETS else 1
            if self.snapshot_every % every:
                raise SweepError(
                    f"snapshot_every must be a multiple of the {self.preset!r} preset's "
                    f"evaluation interval ({every} updates), got {self.snapshot_every}"
                )
        dcb = self.dcb_headway_s
        if isinstance(dcb, bool) or not isinstance(dcb, (int, float)) or not 0 <= dcb <= 3600:
            raise SweepError(f"dcb_headway_s must be in [0, 3600] s (0: off), got {dcb!r}")
        try:
            object.__setattr__(self, "dcb_nodes", check_dcb_nodes(self.dcb_nodes))
            SimConfig(
                dcb_headway_s=float(dcb), dcb_nodes=self.dcb_nodes, dcb_replan_s=self.dcb_replan_s
            )
        except (ConfigError, TypeError) as e:
            raise SweepError(str(e)) from None
        self._check_energy()
        try:
            PPOConfig(
                imitate=self.imitate,
                imitate_updates=self.imitate_updates,
                imitate_smoothing=self.imitate_smoothing,
                select_by=self.select_by,
                eval_jitter_s=self.eval_jitter_s,
            )
        except ConfigError as e:
            raise SweepError(str(e)) from None
        if len(self.rhos) * len(self.energy_weights) * self.seeds > MAX_SWEEP_CELLS:
            raise SweepError(
                f"{len(self.rhos)} rho values x {self.seeds} seeds = "
                f"{len(self.rhos) * self.seeds:,} cells, more than the limit of "
                f"{MAX_SWEEP_CELLS:,}"
            )
        if self.preset not in PPO_PRESETS:
            raise SweepError(
                f"unknown preset {self.preset!r}; expected one of {', '.join(PPO_PRESETS)}"
            )
        if self.env_preset not in ENV_PRESETS:
            raise SweepError(
                f"unknown env preset {self.env_preset!r}; expected one of {', '.join(ENV_PRESETS)}"
            )
        unknown = [b for b in self.baselines if b not in BASELINES]
        if unknown:
            raise SweepError(f"unknown baseline {unknown[0]!r}; expected {', '.join(BASELINES)}")
        unknown = [m for m in self.eval_modes if m not in EVAL_MODES]
        if unknown:
            raise SweepError(f"unknown evaluation mode {unknown[0]!r}; expected sampled, greedy")
        if self.source not in SOURCES:
            raise SweepError(f"unknown source {self.source!r}; expected train or pretrained")
        if self.source == "pretrained":
            from quietsky.pretrained import available

            have = available()
            if self.seeds != 1:
                raise SweepError("a sweep of the pretrained policies has one seed (--seeds 1)")
            missing = [r for r in self.rhos if not any(abs(r - h) < 1e-9 for h in have)]
            if missing and not self.conditioned_only:
                raise SweepError(
                    f"no pretrained policy for rho = {missing[0]:g}; shipped: "
                    f"{', '.join(f'{h:g}' for h in have) or 'none'}"
                )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def _check_energy(self) -> None:
        from quietsky.env.reward import ENERGY_TERMS, PER_CLIMB_PENALTY

        ws = self.energy_weights
        if not isinstance(ws, tuple) or not ws:
            raise SweepError(f"energy_weights must be a non-empty tuple, got {ws!r}")
        for w in ws:
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not 0.0 <= w <= 1.0:
                raise SweepError(f"every energy weight must be in [0, 1], got {w!r}")
        if self.energy_term not in ENERGY_TERMS:
            raise SweepError(
                f"energy_term must be one of {', '.join(ENERGY_TERMS)}, got {self.energy_term!r}"
            )
        if self.energy_term == "per-climb" and set(ws) - {0.0, PER_CLIMB_PENALTY}:
            raise SweepError(
                f"energy_term 'per-climb' is a fixed penalty of {PER_CLIMB_PENALTY} per climb: "
                f"energy weights must be 0 or {PER_CLIMB_PENALTY}, got {ws!r}"
            )
        if any(ws) and (self.source == "pretrained" or self.conditioned):
            raise SweepError(
                "energy weights other than 0 need trained per-rho cells (not --pretrained, "
                "not --conditioned)"
            )
        if not self.grid():
            raise SweepError("no (rho, energy weight) of the grid is on the simplex rho + w_E <= 1")

    def grid(self) -> list[tuple[float, float]]:
        """The (rho, w_E) points of the training cells: energy weight by energy weight, rho by
        rho; with the power term only those on the simplex."""
        on = lambda r, w: self.energy_term == "per-climb" or r + w <= 1.0 + 1e-9  # noqa: E731
        return [(r, w) for w in self.energy_weights for r in self.rhos if on(r, w)]

    def dcb_env(self) -> dict:
        """The DCB fields of every cell's EnvConfig."""
        return {
            "dcb_headway_s": float(self.dcb_headway_s),
            "dcb_nodes": self.dcb_nodes,
            "dcb_replan_s": float(self.dcb_replan_s),
        }

    @classmethod
    def from_dict(cls, d: dict) -> SweepConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        d = {k: v for k, v in d.items() if k in names}  # sweep.json also holds the scenario hash
        for k in ("rhos", "baselines", "eval_modes", "energy_weights", "conditioned_rhos"):
            if d.get(k) is not None:
                d[k] = tuple(d[k])
        return cls(**d)


#: what a sweep record (sweep.json) and a baseline's evaluation file must hold
SWEEP_KEYS = ("rhos", "baselines", "eval_modes")
BASELINE_KEYS = ("policy", "rho", "seed", "episodes")


def read_sweep_config(out: str | Path) -> SweepConfig:
    """The SweepConfig of the sweep directory ``out`` (its ``sweep.json``); a missing or
    damaged record is a located error."""
    marker = Path(out) / "sweep.json"
    if not marker.exists():
        raise SweepError(f"{out}: not a sweep directory (no sweep.json)")
    rec = read_json_file(marker, "sweep record", SWEEP_KEYS)
    try:
        return SweepConfig.from_dict(rec)
    except QuietskyError as e:
        raise DataError(f"{marker}: {e}") from None
    except (TypeError, ValueError, KeyError) as e:
        raise DataError(
            f"{marker}: not a sweep record quietsky can read ({e}); it was damaged or edited"
        ) from None
