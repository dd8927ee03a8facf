"""Render a recorded episode: an animated GIF and a self-contained interactive HTML page.

Both show the vertiports (zone circles, labelled), the corridors, every airborne aircraft
coloured by layer with a short trail, the losses of separation (red rings) where and when they
happen, and the clock. The HTML page needs no network (no tile server, no CDN): its data and
code are inline; it has play / pause, a time slider and a speed control, and opens on the
busiest moment of the episode.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from quietsky.io import atomic_write_text
from quietsky.viz.trajectory import Trajectory

LAYER_COLOURS = ("#1f77b4", "#2ca02c", "#bcbd22", "#ff7f0e", "#d62728")  # low -> high
GROUND = "#7f7f7f"


def _network(net) -> tuple[list, list]:
    vports = [
        [float(x), float(y), float(r), vid]
        for (x, y), r, vid in zip(
            net.vport_xy_m, net.vport_radius_m, (v.id for v in net.scenario.vertiports)
        )
    ]
    links = [
        [*map(float, a), *map(float, b)] for a, b in zip(net.link_start_xy_m, net.link_end_xy_m)
    ]
    return vports, links


def _clock(t_s: float) -> str:
    m, s = divmod(int(round(t_s)), 60)
    return f"{m:02d}:{s:02d}"


def busiest_step(traj: Trajectory) -> int:
    """The step with the most airborne aircraft (the first of ties)."""
    counts = np.bincount(traj.step[traj.airborne], minlength=traj.num_steps)
    return int(np.argmax(counts))


def render_gif(
    traj: Trajectory, net, path: str | Path, max_frames: int = 150, fps: int = 10, trail: int = 5
) -> Path:
    """Write the animated GIF of ``traj`` to ``path`` (at most ``max_frames`` frames at ``fps``,
    trails over the last ``trail`` frames) atomically; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = Path(path)
    stride = max(1, int(np.ceil(traj.num_steps / max_frames)))
    frames = list(range(0, traj.num_steps, stride))
    vports, links = _network(net)
    fig, ax = plt.subplots(figsize=(8, 6), dpi=80)
    for x1, y1, x2, y2 in links:
        ax.plot([x1 / 1e3, x2 / 1e3], [y1 / 1e3, y2 / 1e3], color="0.75", lw=1, zorder=1)
    for x, y, r, vid in vports:
        ax.add_patch(plt.Circle((x / 1e3, y / 1e3), r / 1e3, color="0.88", zorder=0))
        ax.annotate(
            vid, (x / 1e3, y / 1e3), ha="center", va="center", fontsize=8, weight="bold", zorder=5
        )
    ax.set_aspect("equal")
    ax.set_xlabel("east of the network centre, km")
    ax.set_ylabel("north of the network centre, km")
    layers = traj.meta["layers_ft"]
    for k, z in enumerate(layers):
        ax.plot([], [], "o", color=LAYER_COLOURS[k % len(LAYER_COLOURS)], label=f"{z:g} ft")
    ax.plot([], [], "o", color=GROUND, label="climbing from the ground")
    ax.plot([], [], "o", mfc="none", mec="red", ms=10, label="loss of separation")
    ax.legend(loc="lower left", fontsize=7, framealpha=0.8)
    _map_furniture(ax)
    dots = ax.scatter([], [], s=18, zorder=4)
    rings = ax.scatter([], [], s=180, facecolors="none", edgecolors="red", lw=1.5, zorder=6)
    trails = ax.scatter([], [], s=3, c="0.4", alpha=0.5, zorder=3)
    title = ax.set_title("")
    by_step = {s: np.flatnonzero((traj.step == s) & traj.airborne) for s in range(traj.num_steps)}

    def colour(idx):
        lay = np.clip(traj.layer[idx], 0, len(LAYER_COLOURS) - 1)
        below = traj.alt_m[idx] < (layers[0] * 0.3048 - 1.0)
        return [GROUND if b else LAYER_COLOURS[k] for k, b in zip(lay, below)]

    def draw(s):
        idx = by_step[s]
        dots.set_offsets(
            np.c_[traj.x_m[idx], traj.y_m[idx]] / 1e3 if idx.size else np.zeros((0, 2))
        )
        dots.set_color(colour(idx) if idx.size else [])
        tr = np.concatenate(
            [by_step[q] for q in range(max(0, s - trail * stride), s)] or [np.zeros(0, dtype=int)]
        )
        trails.set_offsets(np.c_[traj.x_m[tr], traj.y_m[tr]] / 1e3 if tr.size else np.zeros((0, 2)))
        lm = traj.los_step == s
        pos = _los_positions(traj, s, lm)
        rings.set_offsets(pos / 1e3 if len(pos) else np.zeros((0, 2)))
        title.set_text(
            f"{traj.meta['scenario']} · {traj.meta['policy']} · "
            f"t = {_clock(s * traj.dt_s)} · {idx.size} airborne · "
            f"LOS pairs {int(lm.sum())}"
        )
        return dots, rings, trails, title

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    tmp = path.with_name(f".{path.name}.tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=fps))
    plt.close(fig)
    tmp.replace(path)
    return path


def _scale_bar_km(span_km: float) -> float:
    """A round scale-bar length, about an eighth of ``span_km`` or more."""
    for km in (0.5, 1, 2, 5, 10, 20, 50, 100):
        if km >= span_km / 8:
            return km
    return 100.0


def _map_furniture(ax) -> None:
    """North arrow (the local frame's y axis points to true north at the network centre) and a
    scale bar, on axes in km."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    ax.annotate(
        "N",
        xy=(0.96, 0.97),
        xytext=(0.96, 0.87),
        xycoords="axes fraction",
        ha="center",
        va="center",
        fontsize=9,
        weight="bold",
        arrowprops={"arrowstyle": "-|>", "color": "0.2"},
    )
    x0, x1 = ax.get_xlim()
    km = _scale_bar_km(x1 - x0)
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData, km, f"{km:g} km", "lower right", frameon=False, size_vertical=0.04
        )
    )


def _los_positions(traj: Trajectory, s: int, lm: np.ndarray) -> np.ndarray:
    if not lm.any():
        return np.zeros((0, 2))
    here = (traj.step == s) & traj.airborne
    pos = {int(a): (traj.x_m[i], traj.y_m[i]) for a, i in zip(traj.ac[here], np.flatnonzero(here))}
    pts = [
        ((pos[i][0] + pos[j][0]) / 2, (pos[i][1] + pos[j][1]) / 2)
        for i, j in zip(traj.los_i[lm], traj.los_j[lm])
        if i in pos and j in pos
    ]
    return np.array(pts) if pts else np.zeros((0, 2))


def replay_data(traj: Trajectory, net) -> dict:
    """The HTML page's data: the network (m), per step each airborne aircraft ``[index, x, y,
    layer]`` (layer -1 below the lowest layer) and the LOS midpoints, the busiest step to open on,
    and the view bounds."""
    vports, links = _network(net)
    frames = []
    layers_m = np.asarray(traj.meta["layers_ft"]) * 0.3048
    for s in range(traj.num_steps):
        idx = np.flatnonzero((traj.step == s) & traj.airborne)
        lay = np.where(traj.alt_m[idx] < layers_m[0] - 1.0, -1, traj.layer[idx])
        frames.append(
            [
                [int(a), int(round(x)), int(round(y)), int(k)]
                for a, x, y, k in zip(traj.ac[idx], traj.x_m[idx], traj.y_m[idx], lay)
            ]
        )
    los: list[list[list[int]]] = [[] for _ in range(traj.num_steps)]
    for s in range(traj.num_steps):
        lm = traj.los_step == s
        los[s] = [[int(round(x)), int(round(y))] for x, y in _los_positions(traj, s, lm)]
    xs = [v[0] for v in vports] + [lk[0] for lk in links] + [lk[2] for lk in links]
    ys = [v[1] for v in vports] + [lk[1] for lk in links] + [lk[3] for lk in links]
    pad = 2000.0
    return {
        "meta": {k: traj.meta[k] for k in ("scenario", "policy", "seed", "layers_ft")},
        "dt": traj.dt_s,
        "start": busiest_step(traj),
        "bounds": [min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad],
        "vertiports": vports,
        "links": links,
        "frames": frames,
        "los": los,
        "ids": traj.meta["aircraft"],
        "colours": list(LAYER_COLOURS),
        "ground": GROUND,
    }


_HTML = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>quietsky replay: loading</title>
<style>
body{font:13px system-ui,sans-serif;margin:0;background:#fafafa;color:#222}
header{padding:6px 12px;background:#20303f;color:#fff}
#bar{display:flex;gap:10px;align-items:center;padding:6px 12px}
#slider{flex:1}
canvas{display:block;margin:0 auto;background:#fff;border:1px solid #ccc}
.legend span{display:inline-block;width:10px;height:10px;border-radius:50%;margin:0 3px 0 10px}
</style></head><body>
<header><b>quietsky replay</b> · <span id="what"></span></header>
<div id="bar"><button id="play">Play</button>
<input id="slider" type="range" min="0" value="0">
<span id="clock"></span>
<label>speed <select id="speed"><option>1</option><option selected>4</option><option>16</option>
<option>64</option></select>x</label></div>
<div class="legend" id="legend" style="padding:0 12px 6px"></div>
<canvas id="map" width="1100" height="760"></canvas>
<script id="data" type="application/json">__DATA__</script>
<script>
"use strict";
window.onerror = function (m) { document.title = "quietsky replay: error: " + m; };
const D = JSON.parse(document.getElementById("data").textContent);
const cv = document.getElementById("map"), ctx = cv.getContext("2d");
const slider = document.getElementById("slider"), clock = document.getElementById("clock");
const [x0, y0, x1, y1] = D.bounds;
const scale = Math.min(cv.width / (x1 - x0), cv.height / (y1 - y0));
const X = x => (x - x0) * scale, Y = y => cv.height - (y - y0) * scale;
slider.max = D.frames.length - 1;
document.getElementById("what").textContent =
  D.meta.scenario + " · " + D.meta.policy + " · seed " + D.meta.seed;
const lg = document.getElementById("legend");
D.meta.layers_ft.forEach((z, k) => { lg.innerHTML += '<span style="background:' +
  D.colours[k % D.colours.length] + '"></span>' + z + " ft"; });
lg.innerHTML += '<span style="background:' + D.ground + '"></span>climbing from the ground' +
  '<span style="border:2px solid red;background:none"></span>loss of separation';
const trailLen = 6;
function colour(k) { return k < 0 ? D.ground : D.colours[k % D.colours.length]; }
function draw(s) {
  ctx.clearRect(0, 0, cv.width, cv.height);
  ctx.fillStyle = "#e8e8e8";
  for (const [x, y, r] of D.vertiports) { ctx.beginPath(); ctx.arc(X(x), Y(y), r * scale, 0, 7); ctx.fill(); }
  ctx.strokeStyle = "#b0b0b0"; ctx.lineWidth = 1;
  for (const [a, b, c, d] of D.links) { ctx.beginPath(); ctx.moveTo(X(a), Y(b)); ctx.lineTo(X(c), Y(d)); ctx.stroke(); }
  ctx.fillStyle = "#333"; ctx.font = "bold 12px sans-serif"; ctx.textAlign = "center";
  for (const [x, y, , id] of D.vertiports) ctx.fillText(id, X(x), Y(y) + 4);
  const last = new Map();
  for (let q = Math.max(0, s - trailLen); q < s; q++)
    for (const [a, x, y] of D.frames[q]) { if (!last.has(a)) last.set(a, []); last.get(a).push([x, y]); }
  ctx.fillStyle = "rgba(80,80,80,0.45)";
  for (const pts of last.values()) for (const [x, y] of pts) ctx.fillRect(X(x) - 1, Y(y) - 1, 2, 2);
  for (const [a, x, y, k] of D.frames[s]) {
    ctx.fillStyle = colour(k); ctx.beginPath(); ctx.arc(X(x), Y(y), 4.5, 0, 7); ctx.fill();
  }
  ctx.strokeStyle = "red"; ctx.lineWidth = 2;
  for (const [x, y] of D.los[s]) { ctx.beginPath(); ctx.arc(X(x), Y(y), 11, 0, 7); ctx.stroke(); }
  furniture();
  const t = Math.round(s * D.dt), mm = String(Math.floor(t / 60)).padStart(2, "0"),
        ss = String(t % 60).padStart(2, "0");
  clock.textContent = "t = " + mm + ":" + ss + " · " + D.frames[s].length + " airborne · " +
    D.los[s].length + " LOS pairs";
  slider.value = s;
}
function furniture() {  // north arrow (y points to true north at the centre), scale bar
  const km = [0.5, 1, 2, 5, 10, 20, 50, 100].find(k => k * 1000 * scale >= cv.width / 8) || 100;
  const w = km * 1000 * scale, xr = cv.width - 20, yb = cv.height - 18;
  ctx.strokeStyle = "#333"; ctx.fillStyle = "#333"; ctx.lineWidth = 2; ctx.beginPath();
  ctx.moveTo(xr - w, yb - 5); ctx.lineTo(xr - w, yb); ctx.lineTo(xr, yb); ctx.lineTo(xr, yb - 5);
  ctx.stroke(); ctx.font = "12px sans-serif"; ctx.textAlign = "center";
  ctx.fillText(km + " km", xr - w / 2, yb - 8);
  const nx = cv.width - 30, ny = 14;
  ctx.beginPath(); ctx.moveTo(nx, ny); ctx.lineTo(nx - 7, ny + 22); ctx.lineTo(nx, ny + 16);
  ctx.lineTo(nx + 7, ny + 22); ctx.closePath(); ctx.fill();
  ctx.font = "bold 12px sans-serif"; ctx.fillText("N", nx, ny + 36);
}
let frame = D.start, timer = null;
slider.oninput = () => { frame = +slider.value; draw(frame); };
document.getElementById("play").onclick = function () {
  if (timer) { clearInterval(timer); timer = null; this.textContent = "Play"; return; }
  this.textContent = "Pause";
  timer = setInterval(() => {
    const sp = +document.getElementById("speed").value;
    frame = (frame + Math.max(1, Math.round(sp / 4))) % D.frames.length; draw(frame);
  }, Math.max(15, 250 / (+document.getElementById("speed").value)));
};
draw(frame);
document.title = "quietsky replay: ready (" + D.frames[frame].length + " aircraft at t = " +
  Math.round(frame * D.dt) + " s)";
</script></body></html>
"""


def render_html(traj: Trajectory, net, path: str | Path) -> Path:
    """Write the self-contained replay page of ``traj`` (:func:`replay_data` inlined in the
    template) to ``path`` atomically; returns the path."""
    data = json.dumps(replay_data(traj, net), separators=(",", ":")).replace("</", "<\\/")
    return atomic_write_text(path, _HTML.replace("__DATA__", data))
