"""The network's static tables, computed from a scenario by pure functions: legs along the routes,
fly-by turn geometry, zone crossings per route, and the route paths (:func:`build_network`
assembles them)."""

from __future__ import annotations

import numpy as np

from quietsky.geometry import segment_circle_crossings
from quietsky.scenario import Scenario
from quietsky.segments import (
    hit_bits,
    route_segments,
    segment_pairs,
    suffix_hits,
)


def route_legs(sc: Scenario, link_start: np.ndarray, link_end: np.ndarray) -> dict:
    """The legs along every route (each link, and a connector from a link's end to the next one's
    start): endpoints, length (m), unit direction, link index (-1: connector), route, progress at
    the leg's start (m), and per route its first leg, leg count and length (m)."""
    li = sc.link_index
    starts: list[np.ndarray]
    starts, ends, link_of, route_of, s0s, first, count, total = [], [], [], [], [], [], [], []
    for r, route in enumerate(sc.routes):
        pts, kinds = [], []
        for k, lid in enumerate(route.links):
            j = li[lid]
            if k:
                kinds.append(-1)  # connector from the previous link's end to this link's start
            pts += [link_start[j], link_end[j]]
            kinds.append(j)
        first.append(len(starts))
        s = 0.0
        for a, b, kind in zip(pts[:-1], pts[1:], kinds):
            starts.append(a)
            ends.append(b)
            link_of.append(kind)
            route_of.append(r)
            s0s.append(s)
            s += float(np.hypot(*(b - a)))
        count.append(len(kinds))
        total.append(s)
    leg_start, leg_end = np.array(starts), np.array(ends)
    leg_len = np.hypot(*(leg_end - leg_start).T)
    with np.errstate(invalid="ignore", divide="ignore"):
        leg_dir = np.where(leg_len[:, None] > 0, (leg_end - leg_start) / leg_len[:, None], 0.0)
    return {
        "leg_start": leg_start,
        "leg_end": leg_end,
        "leg_len": leg_len,
        "leg_dir": leg_dir,
        "leg_link": np.array(link_of, dtype=np.int64),
        "leg_route": np.array(route_of, dtype=np.int64),
        "leg_s0": np.array(s0s),
        "route_first": np.array(first, dtype=np.int64),
        "route_n": np.array(count, dtype=np.int64),
        "route_length": np.array(total),
    }


def fly_by_tables(legs: dict) -> dict:
    """Per leg: the next leg to fly (zero-length legs skipped), the heading change at the leg's
    end waypoint, and the route length left after it."""
    G = len(legs["leg_len"])
    nxt = np.full(G, -1, dtype=np.int64)
    turn = np.zeros(G)
    rest = np.zeros(G)
    for r in range(len(legs["route_n"])):
        g0, n = int(legs["route_first"][r]), int(legs["route_n"][r])
        after = -1
        for g in range(g0 + n - 1, g0 - 1, -1):
            nxt[g] = after
            if legs["leg_len"][g] > 0:
                after = g
        total = float(legs["route_length"][r])
        for g in range(g0, g0 + n):
            rest[g] = total - float(legs["leg_s0"][g] + legs["leg_len"][g])
            if nxt[g] >= 0:
                a, b = legs["leg_dir"][g], legs["leg_dir"][nxt[g]]
                cross, dot = a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]
                turn[g] = abs(float(np.arctan2(cross, dot)))
    rest = np.maximum(rest, 0.0)
    s1 = legs["route_length"][legs["leg_route"]] - rest
    return {"leg_next": nxt, "leg_turn_rad": turn, "leg_rest_m": rest, "leg_s1_m": s1}


def zone_tables(sc: Scenario, legs: dict, vport_xy: np.ndarray, radius: np.ndarray, spacing: float):
    """Piecewise-constant zone membership along every route.

    * ``vport``: the vertiport circle containing the point (nearest centre if circles overlap).
    * ``zone`` (clean protocol): that vertiport's zone inside a circle, else the zone of the link
      being flown (a connector outside every circle keeps the previous link's zone).
    * ``link_paper`` (reference traffic manager, spec 6.2): unset at take-off inside the origin
      circle, set to the link being flown on *leaving* a vertiport circle (or at the start when
      the route starts outside every circle), and kept while crossing the next circle.
    """
    V = len(radius)
    seg, seg_start = legs["seg"], legs["seg_start"]
    first_leg = np.zeros(len(seg_start), dtype=np.int64)
    first_leg[seg[::-1]] = np.arange(len(seg))[::-1]  # a leg flying each segment
    cross = segment_circle_crossings(
        seg_start[:, None],
        legs["leg_dir"][first_leg][:, None],
        legs["leg_len"][first_leg][:, None],
        vport_xy[None],
        radius[None],
    ).reshape(len(seg_start), 2 * V)  # [U, 2V] in the order (vertiport, entry/exit)
    # every cut of every route: leg starts, then circle crossings; sorted and deduplicated
    cu, ck = np.nonzero(~np.isnan(cross))  # the crossings, by segment
    per_seg = np.bincount(cu, minlength=len(seg_start))
    offset = np.cumsum(per_seg) - per_seg
    count = per_seg[seg]  # crossings of each leg
    leg_of = np.repeat(np.arange(len(seg)), count)
    nth = np.arange(leg_of.size) - np.repeat(np.cumsum(count) - count, count)
    at = offset[seg[leg_of]] + nth
    cut_g = np.concatenate([np.arange(len(seg)), leg_of])
    cut_s = np.concatenate([legs["leg_s0"], legs["leg_s0"][leg_of] + cross[cu[at], ck[at]]])
    cut_r = legs["leg_route"][cut_g]
    order = np.lexsort((cut_s, cut_r))
    cut_r, cut_s = cut_r[order], cut_s[order]
    fresh = np.ones(cut_s.size, dtype=bool)
    fresh[1:] = (cut_r[1:] != cut_r[:-1]) | (cut_s[1:] != cut_s[:-1])
    cut_r, cut_s = cut_r[fresh], cut_s[fresh]
    # intervals [a, b): consecutive cuts of a route, the last one up to the route's end
    a_s = cut_s
    b_s = np.append(cut_s[1:], 0.0)
    last = np.append(cut_r[1:] != cut_r[:-1], True)
    b_s[last] = legs["route_length"][cut_r[last]]
    live = b_s > a_s
    iv_r, a_s, b_s = cut_r[live], a_s[live], b_s[live]
    mid = 0.5 * (a_s + b_s)
    first, n = legs["route_first"][iv_r], legs["route_n"][iv_r]
    # the leg holding the midpoint: legs of a route are contiguous, with ascending starts
    key = legs["leg_route"] * spacing + legs["leg_s0"]
    g = np.searchsorted(key, iv_r * spacing + mid, side="right") - 1
    g = np.clip(g, first, first + n - 1)
    s0 = legs["leg_s0"]
    g += (g + 1 < first + n) & (s0[np.minimum(g + 1, len(s0) - 1)] <= mid)  # key rounding
    g -= (g > first) & (s0[g] > mid)
    p = legs["leg_start"][g] + (mid - legs["leg_s0"][g])[:, None] * legs["leg_dir"][g]
    vp_all = np.full(mid.size, -1, dtype=np.int64)
    for lo in range(0, mid.size, 8192):  # [chunk, V] distances
        sl = slice(lo, lo + 8192)
        dx = vport_xy[None, :, 0] - p[sl, None, 0]
        dist = np.hypot(dx, vport_xy[None, :, 1] - p[sl, None, 1])
        inside = dist < radius[None]
        near = np.argmin(np.where(inside, dist, np.inf), axis=1)
        vp_all[sl] = np.where(inside.any(axis=1), near, -1)
    keys: list[float]
    vps: list[int]
    zones: list[int]
    lpaper: list[int]
    keys, vps, zones, lpaper = [], [], [], []
    leg_link = legs["leg_link"]
    start = np.flatnonzero(np.append(True, iv_r[1:] != iv_r[:-1]))
    stop = np.append(start[1:], iv_r.size)
    for i0, i1 in zip(start.tolist(), stop.tolist()):
        r = int(iv_r[i0])
        prev_inside, link_p, last_link = True, -1, -1
        for a, gi, vp in zip(a_s[i0:i1].tolist(), g[i0:i1].tolist(), vp_all[i0:i1].tolist()):
            link = int(leg_link[gi])
            if link >= 0:
                last_link = link
            if vp < 0 and (prev_inside or link_p < 0) and last_link >= 0:
                link_p = last_link
            zone = vp if vp >= 0 else (V + last_link if last_link >= 0 else -1)
            if zone < 0:  # a route starting on a connector outside all circles: use its first link
                zone = V + int(leg_link[gi + 1])
            prev_inside = vp >= 0
            if (
                vps
                and (vps[-1], zones[-1], lpaper[-1]) == (vp, zone, link_p)
                and keys[-1] // spacing == r
            ):
                continue
            keys.append(r * spacing + a)
            vps.append(vp)
            zones.append(zone)
            lpaper.append(link_p)
    return {
        "key": np.array(keys),
        "vport": np.array(vps, dtype=np.int64),
        "zone": np.array(zones, dtype=np.int64),
        "link_paper": np.array(lpaper, dtype=np.int64),
    }


def path_tables(legs: dict) -> dict:
    """Distinct segments, the padded per-route legs and the suffix hit bitsets of the
    reference filter (e) (:mod:`quietsky.segments`)."""
    first, n = legs["route_first"], legs["route_n"]
    R, kmax = len(n), int(n.max())
    k = np.arange(kmax)
    valid = k[None, :] < n[:, None]
    g = np.where(valid, first[:, None] + k[None, :], 0)
    padded = np.full((R, kmax, 2, 2), np.nan)
    padded[valid, 0] = legs["leg_start"][g[valid]]
    padded[valid, 1] = legs["leg_end"][g[valid]]
    leg_seg, seg_start, seg_end = legs["seg"], legs["seg_start"], legs["seg_end"]
    u, v = segment_pairs(seg_start, seg_end)
    bits = hit_bits(len(seg_start), u, v)
    return {
        "leg_seg": leg_seg,
        "leg_last": first[legs["leg_route"]] + n[legs["leg_route"]] - 1,
        "seg_start_xy_m": seg_start,
        "seg_end_xy_m": seg_end,
        "route_segs": route_segments(leg_seg, first, n),
        "suffix_hits": suffix_hits(bits, leg_seg, first, n),
        "route_legs_xy_m": padded,
    }
