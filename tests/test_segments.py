import numpy as np

from quietsky.geometry import segment_distance_m, segments_intersect
from quietsky.segments import (
    hit_bits,
    paths_meet,
    route_segments,
    segment_pairs,
    suffix_hits,
    unique_segments,
)


def random_segments(rng, n=120, spread=5000.0):
    a = rng.uniform(-spread, spread, (n, 2))
    b = a + rng.normal(0, 1500.0, (n, 2))
    b[:5] = a[:5]  # points
    b[5:10] = a[10:15]  # segments touching others at an end
    return a, b


def test_unique_segments_keep_first_appearance_order():
    s = np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [2.0, 2.0], [1.0, 1.0]])
    e = np.array([[1.0, 0.0], [2.0, 2.0], [1.0, 0.0], [3.0, 3.0], [2.0, 2.0]])
    seg, ss, se = unique_segments(s, e)
    assert seg.tolist() == [0, 1, 0, 2, 1]
    np.testing.assert_array_equal(ss[seg], s)
    np.testing.assert_array_equal(se[seg], e)


def test_segment_pairs_equal_brute_force(rng):
    a, b = random_segments(rng)
    n = len(a)
    for distance in (None, 300.0):
        u, v = segment_pairs(a, b, distance)
        got = set(zip(u.tolist(), v.tolist()))
        assert len(got) == u.size and (u <= v).all()
        if distance is None:
            m = segments_intersect(a[:, None], b[:, None], a[None], b[None])
        else:
            m = segment_distance_m(a[:, None], b[:, None], a[None], b[None]) < distance
        ref = {(i, j) for i in range(n) for j in range(i, n) if m[i, j]}
        assert got == ref


def test_paths_meet_equals_brute_force(rng):
    a, b = random_segments(rng, n=40)
    # 12 routes of 1 to 6 segments drawn from the 40, some shared
    n = rng.integers(1, 7, 12)
    first = np.cumsum(n) - n
    leg_seg = rng.integers(0, 40, int(n.sum()))
    route_of = np.repeat(np.arange(12), n)
    last = first[route_of] + n[route_of] - 1
    u, v = segment_pairs(a, b)
    bits = hit_bits(40, u, v)
    suffix = suffix_hits(bits, leg_seg, first, n)
    segs = route_segments(leg_seg, first, n)
    hit = segments_intersect(a[:, None], b[:, None], a[None], b[None])
    G = leg_seg.size
    g, h = np.meshgrid(np.arange(G), np.arange(G), indexing="ij")
    g, h = g.ravel(), h.ravel()
    for incl in (False, True):
        got = paths_meet(suffix, segs, first, last, g, route_of[h], h, incl)
        lo = 0 if incl else 1
        ref = [
            any(
                hit[leg_seg[p], leg_seg[q]]
                for p in range(gg + lo, last[gg] + 1)
                for q in range(hh + lo, last[hh] + 1)
            )
            for gg, hh in zip(g.tolist(), h.tolist())
        ]
        assert got.tolist() == ref
