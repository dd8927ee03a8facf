"""Recorded episodes: every aircraft at every decision time, plus the losses of separation.

A trajectory file (``.traj.npz``, compressed numpy, no pickles) holds flat arrays, one row per
(decision time, aircraft present)::

    step [M] int32, ac [M] int32, x_m / y_m / alt_m [M] float32, layer [M] int8,
    airborne [M] bool (False: waiting on the ground)
    los_step / los_i / los_j [L]: aircraft pairs closer than the LOS distance (3-D) at that time
    meta: JSON (scenario name, source and hash, policy, seed, decision interval, aircraft ids,
          routes and scheduled departures, projection: centre, radius and CRS as a PROJ string
          and WKT, :func:`quietsky.gis.crs_metadata`)

Positions are local metres of the scenario's projection (:mod:`quietsky.gis` describes its CRS
and exports a trajectory as CSV or GeoJSON in latitude and longitude). A trajectory has
everything a renderer, the receiver-grid noise map or a BlueSky scenario export needs.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quietsky import gis
from quietsky.errors import TrajectoryError
from quietsky.io import atomic_write_bytes

FORMAT = "quietsky-trajectory/1"
ARRAYS = ("step", "ac", "x_m", "y_m", "alt_m", "layer", "airborne", "los_step", "los_i", "los_j")


@dataclass
class Trajectory:
    step: np.ndarray
    ac: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    alt_m: np.ndarray
    layer: np.ndarray
    airborne: np.ndarray
    los_step: np.ndarray
    los_i: np.ndarray
    los_j: np.ndarray
    meta: dict

    @property
    def num_steps(self) -> int:
        return int(self.step.max()) + 1 if self.step.size else 0

    @property
    def dt_s(self) -> float:
        return float(self.meta["decision_interval_s"])

    def aircraft_track(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(steps, [n, 3] positions x, y, alt) of aircraft ``k`` while airborne."""
        m = (self.ac == k) & self.airborne
        order = np.argsort(self.step[m], kind="stable")
        pts = np.stack([self.x_m[m], self.y_m[m], self.alt_m[m]], axis=1)[order]
        return self.step[m][order], pts.astype(np.float64)

    def save(self, path: str | Path) -> Path:
        buf = io.BytesIO()
        arrays = {
            k: getattr(self, k)
            for k in (
                "step",
                "ac",
                "x_m",
                "y_m",
                "alt_m",
                "layer",
                "airborne",
                "los_step",
                "los_i",
                "los_j",
            )
        }
        meta = np.frombuffer(json.dumps({"format": FORMAT, **self.meta}).encode(), dtype=np.uint8)
        np.savez_compressed(buf, meta=meta, **arrays)
        return atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a ``.traj.npz``; any unreadable, truncated or foreign file is a
        :class:`TrajectoryError` naming it."""
        p = Path(path)
        if not p.is_file():
            raise TrajectoryError(f"{p}: no such trajectory file")
        try:
            with np.load(p, allow_pickle=False) as z:
                meta = json.loads(bytes(z["meta"]).decode())
                arrays = {k: np.asarray(z[k]) for k in ARRAYS}
        except Exception as e:  # zip, zlib, numpy, JSON and decoding errors alike
            msg = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise TrajectoryError(f"{p}: not a readable quietsky trajectory file: {msg}") from None
        if not isinstance(meta, dict) or meta.pop("format", None) != FORMAT:
            raise TrajectoryError(f"{p}: not a {FORMAT} file")
        rows = {arrays[k].shape for k in ARRAYS[:7]}
        links = {arrays[k].shape for k in ARRAYS[7:]}
        if len(rows) != 1 or len(links) != 1 or any(len(r) != 1 for r in rows | links):
            raise TrajectoryError(f"{p}: inconsistent array lengths; the file is damaged")
        need = (
            "scenario",
            "scenario_source",
            "scenario_sha256",
            "decision_interval_s",
            "policy",
            "seed",
            "aircraft",
            "layers_ft",
        )
        missing = [k for k in need if k not in meta]
        if missing:
            raise TrajectoryError(f"{p}: metadata lacks {', '.join(missing)}")
        _check_values(p, arrays, meta)
        return cls(meta=meta, **arrays)


def _check_values(p: Path, a: dict, meta: dict) -> None:
    """Values a recorder can write: finite positions, aircraft and LOS indices within the
    roster, steps not negative (a file edited into nonsense is refused, not mapped)."""
    for k in ("x_m", "y_m", "alt_m"):
        if not np.issubdtype(a[k].dtype, np.floating) or not np.isfinite(a[k]).all():
            raise TrajectoryError(
                f"{p}: '{k}' holds non-finite or non-numeric values; the file is damaged"
            )
    roster = meta["aircraft"]  # the aircraft ids, in index order
    n = len(roster) if isinstance(roster, list) else -1
    for k in ("ac", "los_i", "los_j", "step", "los_step"):
        v = a[k]
        if not np.issubdtype(v.dtype, np.integer) or (v.size and v.min() < 0):
            raise TrajectoryError(
                f"{p}: '{k}' holds values a recording cannot have; the file is damaged"
            )
    for k in ("ac", "los_i", "los_j"):
        if a[k].size and a[k].max() >= n:
            raise TrajectoryError(
                f"{p}: '{k}' names aircraft beyond the {n} of the recording; the file is damaged"
            )


class TrajectoryRecorder:
    """An episode loop's ``on_step`` hook (:func:`quietsky.compose.run_episodes`) that records env
    0 of the loop's env at every decision time: positions, layers, airborne flags and the
    aircraft pairs closer than the LOS distance (3-D); ``result`` is that env's first
    finished episode (the env's result dict)."""

    def __init__(self, net) -> None:
        self.net = net
        self.d_los_m = net.scenario.separation.los_distance_m
        self.cols: dict[str, list] = {
            k: [] for k in ("step", "ac", "x_m", "y_m", "alt_m", "layer", "airborne")
        }
        self.los: dict[str, list] = {"los_step": [], "los_i": [], "los_j": []}
        self.result: dict = {}

    def __call__(self, env, k: int, info: dict | None) -> None:
        if self.result:  # env 0's episode is over: later steps are not part of it
            return
        self.snapshot(env.sim.state, k)
        for ep in (info or {}).get("episodes", ()):
            if ep["env"] == 0:
                self.result = ep
                break

    def snapshot(self, st, k: int) -> None:
        cols, los, d_los = self.cols, self.los, self.d_los_m
        present = st.used[0] & ~st.done_now[0]
        idx = np.flatnonzero(present | st.done_now[0])
        cols["step"].append(np.full(idx.size, k, dtype=np.int32))
        cols["ac"].append(st.ac[0, idx].astype(np.int32))
        for name in ("x_m", "y_m", "alt_m"):
            cols[name].append(getattr(st, name)[0, idx].astype(np.float32))
        cols["layer"].append(st.layer[0, idx].astype(np.int8))
        cols["airborne"].append(st.airborne[0, idx] | st.done_now[0, idx])
        fly = np.flatnonzero(st.airborne[0] | st.done_now[0])
        if fly.size > 1:
            p = np.stack([st.x_m[0, fly], st.y_m[0, fly], st.alt_m[0, fly]], axis=1)
            d = np.linalg.norm(p[:, None] - p[None], axis=-1)
            a, b = np.nonzero(np.triu(d < d_los, k=1))
            los["los_step"].append(np.full(a.size, k, dtype=np.int32))
            los["los_i"].append(st.ac[0, fly[a]].astype(np.int32))
            los["los_j"].append(st.ac[0, fly[b]].astype(np.int32))

    def meta(self, policy_name: str, seed: int, env_config) -> dict:
        """The trajectory's metadata for a recording of ``policy_name`` with ``seed``."""
        net = self.net
        sc = net.scenario
        return {
            "scenario": sc.name,
            "scenario_source": sc.source,
            "scenario_sha256": sc.content_hash(),
            "policy": policy_name,
            "seed": seed,
            "decision_interval_s": env_config.sim.decision_interval_s,
            "aircraft": list(net.ac_ids),
            "routes": [sc.routes[r].od for r in net.ac_route],
            "departure_s": net.ac_dep_time_s.tolist(),
            "projection": gis.crs_metadata(net.projection),
            "layers_ft": list(sc.layers_ft),
            "los_distance_m": self.d_los_m,
        }

    def trajectory(self, meta: dict) -> Trajectory:
        """What was recorded, as a :class:`Trajectory` with ``meta``."""
        parts = {**self.cols, **self.los}
        cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in parts.items()}
        for name in ("los_step", "los_i", "los_j"):
            cat[name] = cat[name].astype(np.int32)
        return Trajectory(meta=meta, **cat)
