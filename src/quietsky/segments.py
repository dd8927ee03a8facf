"""Route segments: the distinct straight pieces routes are made of, and which of them meet.

Routes share their pieces: every route over a link flies the same segment, and every route
that goes from link A to link B flies the same connector. A network of R routes with G legs
in all has only U distinct segments (South Austin: 183 legs, 73 segments; a generated
200-vertiport city: 88,524 legs, 2,734 segments), so every pairwise geometric question is
asked of the U segments, never of the G legs, and never densely: segments whose bounding boxes
(grown by the distance asked about) do not overlap are never tested.

The reference intruder filter (e) of spec 3.3 asks whether the remaining paths of two aircraft
cross. :func:`suffix_hits` stores, per leg, a bitset over the segments hit by any leg from it to
the end of its route; a query for a pair of legs ``(g, h)`` then tests the bits of the
segments of h's route from h on (:func:`paths_meet`): ``G x ceil(U / 64)`` words instead of
``G x G`` booleans, and no ``G^3`` product to fill them.
"""

from __future__ import annotations

import numpy as np

from quietsky.geometry import segment_distance_m, segments_intersect


def unique_segments(start_xy_m: np.ndarray, end_xy_m: np.ndarray):
    """Distinct segments of ``[G, 2]`` start and end points (metres, compared exactly).

    Returns ``(seg_of, seg_start, seg_end)``: ``[G]`` segment index of each input, ``[U, 2]``
    endpoints, in order of first appearance.
    """
    both = np.ascontiguousarray(np.concatenate([start_xy_m, end_xy_m], axis=1), dtype=np.float64)
    rows = both.view(np.dtype((np.void, both.dtype.itemsize * 4))).ravel()
    _, first, seg_of = np.unique(rows, return_index=True, return_inverse=True)
    # renumber by first appearance (np.unique numbers by byte order)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    seg_of = rank[seg_of.ravel()]
    keep = first[order]
    return seg_of.astype(np.int64), start_xy_m[keep], end_xy_m[keep]


def _box_pairs(lo: np.ndarray, hi: np.ndarray, grow_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(u, v)``, u <= v, of boxes ``[U, 2]`` that overlap once grown by
    ``grow_m`` on every side. Sort and sweep on the box's lower x: the work grows with the
    pairs whose x ranges overlap."""
    lo = lo - grow_m
    hi = hi + grow_m
    order = np.argsort(lo[:, 0], kind="stable")
    lo_x = lo[order, 0]
    # every box starting at or before this one's upper x, from this one on
    stop = np.searchsorted(lo_x, hi[order, 0], side="right")
    start = np.arange(order.size)
    counts = np.maximum(stop - start, 0)
    p = np.repeat(start, counts)
    q = p + np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    u, v = order[p], order[q]
    ok = (lo[u, 1] <= hi[v, 1]) & (lo[v, 1] <= hi[u, 1]) & (lo[v, 0] <= hi[u, 0])
    u, v = u[ok], v[ok]
    return np.minimum(u, v), np.maximum(u, v)


def segment_pairs(
    seg_start: np.ndarray, seg_end: np.ndarray, distance_m: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(u, v)``, u <= v (a segment with itself included), of segments that meet.

    ``distance_m=None``: they intersect, touch or overlap (:func:`segments_intersect`);
    otherwise their minimum distance is below ``distance_m`` (metres).
    """
    lo = np.minimum(seg_start, seg_end)
    hi = np.maximum(seg_start, seg_end)
    grow = 2e-3 if distance_m is None else float(distance_m) + 1e-3
    u, v = _box_pairs(lo, hi, grow)
    if distance_m is None:
        ok = segments_intersect(seg_start[u], seg_end[u], seg_start[v], seg_end[v])
    else:
        ok = segment_distance_m(seg_start[u], seg_end[u], seg_start[v], seg_end[v]) < distance_m
    return u[ok], v[ok]


def hit_bits(num_segments: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``[U, ceil(U / 64)]`` uint64 rows: bit v of row u set when segments u and v meet (the
    symmetric closure of the pairs)."""
    words = max(1, -(-num_segments // 64))
    bits = np.zeros((num_segments, words), dtype=np.uint64)
    a = np.concatenate([u, v])
    b = np.concatenate([v, u])
    np.bitwise_or.at(bits, (a, b >> 6), np.left_shift(np.uint64(1), (b & 63).astype(np.uint64)))
    return bits


def suffix_hits(
    seg_bits: np.ndarray, leg_seg: np.ndarray, route_first: np.ndarray, route_n: np.ndarray
) -> np.ndarray:
    """``[G + 1, W]`` uint64: row g is the OR of the hit rows of the segments of legs g to the
    end of g's route; row G (past every route's end) is empty."""
    G = leg_seg.size
    out = np.zeros((G + 1, seg_bits.shape[1]), dtype=np.uint64)
    for k in range(int(route_n.max(initial=0)) - 1, -1, -1):
        has = route_n > k
        g = route_first[has] + k
        after = np.where(k + 1 < route_n[has], g + 1, G)
        out[g] = seg_bits[leg_seg[g]] | out[after]
    return out


def route_segments(leg_seg: np.ndarray, route_first: np.ndarray, route_n: np.ndarray) -> np.ndarray:
    """``[R, K]`` segment index of each route's legs in order, padded with -1."""
    K = int(route_n.max(initial=0))
    k = np.arange(K)
    g = route_first[:, None] + k[None, :]
    valid = k[None, :] < route_n[:, None]
    return np.where(valid, leg_seg[np.where(valid, g, 0)], -1)


def paths_meet(
    suffix: np.ndarray,
    route_segs: np.ndarray,
    route_first: np.ndarray,
    leg_last: np.ndarray,
    leg_g: np.ndarray,
    route_h: np.ndarray,
    leg_h: np.ndarray,
    include_current: bool,
) -> np.ndarray:
    """[P] bool: does any leg of g's route after g meet any leg of h's route after h?

    ``include_current``: legs g and h themselves count too. ``leg_g``, ``route_h``, ``leg_h``
    are [P] global leg and route indices; ``leg_last`` [G] the last leg of each leg's route.
    """
    G = suffix.shape[0] - 1
    if include_current:
        row = leg_g
        k0 = leg_h - route_first[route_h]
    else:
        row = np.where(leg_g < leg_last[leg_g], leg_g + 1, G)
        k0 = leg_h - route_first[route_h] + 1
    segs = route_segs[route_h]  # [P, K]
    k = np.arange(segs.shape[1])
    use = (k[None, :] >= k0[:, None]) & (segs >= 0)
    v = np.where(use, segs, 0)
    words = suffix[row[:, None], v >> 6]
    bit = (words >> (v & 63).astype(np.uint64)) & np.uint64(1)
    return ((bit > 0) & use).any(axis=1)
