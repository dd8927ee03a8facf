"""Vectorised separation functions against slow loop references on random states."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from quietsky.geometry import segments_intersect
from quietsky.sim.separation import (
    close_pairs,
    grid_candidates,
    los_in_interval,
    pairs_with,
    paper_link_filter,
    remaining_paths_intersect,
)


def random_state(rng, E=4, W=30, spread=3000.0):
    x = rng.uniform(-spread, spread, (E, W))
    y = rng.uniform(-spread, spread, (E, W))
    z = rng.uniform(0, 1000, (E, W))
    mask = rng.random((E, W)) < 0.6
    return x, y, z, mask


def slow_close_pairs(x, y, z, mask, rh, rv):
    out = set()
    E, W = x.shape
    for e in range(E):
        for i in range(W):
            for j in range(i + 1, W):
                if mask[e, i] and mask[e, j]:
                    if (
                        np.hypot(x[e, i] - x[e, j], y[e, i] - y[e, j]) < rh
                        and abs(z[e, i] - z[e, j]) < rv
                    ):
                        out.add((e, i, j))
    return out


@pytest.mark.parametrize("rv", [200.0, np.inf])
def test_close_pairs_equals_loop(rng, rv):
    for _ in range(5):
        x, y, z, mask = random_state(rng)
        e, i, j = close_pairs(x, y, z, mask, 900.0, rv)
        got = set(zip(e.tolist(), i.tolist(), j.tolist()))
        assert len(got) == e.size  # no duplicates
        assert got == slow_close_pairs(x, y, z, mask, 900.0, rv)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
@example(seed=12345)  # the original case (the rng fixture's seed)
def test_close_pairs_permutation_and_inactive_garbage(seed):
    rng = np.random.default_rng(seed)
    x, y, z, mask = random_state(rng)
    e, i, j = close_pairs(x, y, z, mask, 900.0)
    ref = set(zip(e.tolist(), i.tolist(), j.tolist()))
    # garbage in inactive slots changes nothing
    g = rng.uniform(-1e4, 1e4, x.shape)
    e2, i2, j2 = close_pairs(np.where(mask, x, g), np.where(mask, y, g), z, mask, 900.0)
    assert set(zip(e2.tolist(), i2.tolist(), j2.tolist())) == ref
    # permuting slots permutes the pairs
    perm = rng.permutation(x.shape[1])  # new slot b holds old slot perm[b]
    e3, i3, j3 = close_pairs(x[:, perm], y[:, perm], z[:, perm], mask[:, perm], 900.0)
    back = {(a, min(perm[b], perm[c]), max(perm[b], perm[c])) for a, b, c in zip(e3, i3, j3)}
    assert {(int(a), int(b), int(c)) for a, b, c in back} == ref


def test_pairs_with_equals_loop(rng):
    x, y, z, mask = random_state(rng, E=3, W=20)
    new = np.zeros_like(mask)
    new[rng.random(mask.shape) < 0.2] = True
    new &= mask
    e_new, a_new = np.nonzero(new)
    e, i, j = pairs_with(x, y, z, mask, e_new, a_new, 1500.0)
    got = set(zip(e.tolist(), i.tolist(), j.tolist()))
    assert len(got) == e.size
    ref = {
        p
        for p in slow_close_pairs(x, y, z, mask, 1500.0, np.inf)
        if new[p[0], p[1]] or new[p[0], p[2]]
    }
    assert got == ref


@settings(max_examples=1000, deadline=None)
@given(st.lists(st.floats(-400, 400, allow_nan=False), min_size=6, max_size=6), st.floats(0.5, 4.0))
def test_los_in_interval_matches_dense_sampling(c, dt):
    r0 = np.array(c[:3])
    r1 = np.array(c[3:])
    d_min, t_los = los_in_interval(tuple(r0), tuple(r1), dt, 150.0)
    u = np.linspace(0.0, 1.0, 20001)
    pts = r0[None] + (r1 - r0)[None] * u[:, None]
    d = np.linalg.norm(pts, axis=1)
    grid = np.linalg.norm(r1 - r0) / 20000  # sampling resolution in metres
    assert float(d_min) == pytest.approx(d.min(), abs=grid + 1e-9)
    assert float(d_min) <= d.min() + 1e-9 * (1 + d.max())
    assert float(t_los) == pytest.approx((d < 150.0).mean() * dt, abs=dt * 2e-4)
    assert float(d_min) <= min(np.linalg.norm(r0), np.linalg.norm(r1)) + 1e-9


def slow_remaining_path(net, route, leg, x, y):
    pts = [(x, y), tuple(net.leg_end_xy_m[leg])]
    last = net.route_leg_first[route] + net.route_n_legs[route] - 1
    for g in range(leg + 1, last + 1):
        pts.append(tuple(net.leg_end_xy_m[g]))
    return pts


def slow_paths_intersect(a, b):
    for p, q in zip(a[:-1], a[1:]):
        for r, s in zip(b[:-1], b[1:]):
            if segments_intersect(np.array(p), np.array(q), np.array(r), np.array(s)):
                return True
    return False


def test_remaining_paths_intersect_equals_loop(sa_net, rng):
    net = sa_net
    n = 400
    ri = rng.integers(net.num_routes, size=n)
    rj = rng.integers(net.num_routes, size=n)
    si = rng.uniform(0, net.route_length_m[ri] - 500)
    sj = rng.uniform(0, net.route_length_m[rj] - 500)
    gi, xi, yi = net.locate(ri, si)
    gj, xj, yj = net.locate(rj, sj)
    got = remaining_paths_intersect(net, ri, gi, xi, yi, rj, gj, xj, yj)
    ref = np.array(
        [
            slow_paths_intersect(
                slow_remaining_path(net, ri[k], gi[k], xi[k], yi[k]),
                slow_remaining_path(net, rj[k], gj[k], xj[k], yj[k]),
            )
            for k in range(n)
        ]
    )
    assert np.array_equal(got, ref)
    assert 0.05 < ref.mean() < 0.95  # the sample exercises both outcomes


def test_paper_link_filter_equals_loop(sa_net, rng):
    rev = sa_net.link_reverse
    li = rng.integers(-1, len(rev), 300)
    lj = np.where(rng.random(300) < 0.3, li, rng.integers(-1, len(rev), 300))
    lj = np.where(rng.random(300) < 0.2, rev[np.maximum(li, 0)], lj)
    got = paper_link_filter(li, lj, rev)
    ref = [not (a >= 0 and b >= 0 and (a == b or rev[a] == b)) for a, b in zip(li, lj)]
    assert got.tolist() == ref


def sweep_close_pairs(x_m, y_m, alt_m, mask, radius_h_m, radius_v_m=np.inf):
    """The sort-and-sweep search the grid replaced (its output order is the contract)."""
    fe, fa = np.nonzero(mask)
    x = x_m[fe, fa]
    span = float(np.ptp(x)) + 2.0 * radius_h_m + 1.0
    key = fe * span + (x - x.min())
    order = np.argsort(key, kind="stable")
    key = key[order]
    upto = np.searchsorted(key, key + radius_h_m, side="left")
    counts = upto - np.arange(key.size) - 1
    first = np.repeat(np.arange(key.size), counts)
    second = (
        first + 1 + np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    )
    p, q = order[first], order[second]
    dx = x[p] - x[q]
    dy = y_m[fe[p], fa[p]] - y_m[fe[q], fa[q]]
    ok = dx * dx + dy * dy < radius_h_m * radius_h_m
    if np.isfinite(radius_v_m):
        ok &= np.abs(alt_m[fe[p], fa[p]] - alt_m[fe[q], fa[q]]) < radius_v_m
    p, q = p[ok], q[ok]
    i, j = fa[p], fa[q]
    return fe[p], np.minimum(i, j), np.maximum(i, j)


@pytest.mark.parametrize("layout", ["uniform", "clustered", "on-cell-edges"])
def test_grid_close_pairs_equal_the_sweep_in_order(rng, layout):
    """Same pairs in the same order as the sort-and-sweep search (bit-identical sums)."""
    for _ in range(10):
        x, y, z, mask = random_state(rng, E=3, W=200, spread=6000.0)
        if layout == "clustered":  # many aircraft in a few cells, some at one point
            x = np.round(x / 2000.0) * 2000.0 + rng.normal(0, 50, x.shape)
            y = np.round(y / 2000.0) * 2000.0 + rng.normal(0, 50, y.shape)
            x[:, :5] = x[:, :1]
            y[:, :5] = y[:, :1]
        elif layout == "on-cell-edges":  # coordinates on multiples of the radius
            x = np.round(x / 900.0) * 900.0
            y = np.round(y / 450.0) * 450.0
        for rv in (200.0, np.inf):
            got = close_pairs(x, y, z, mask, 900.0, rv)
            ref = sweep_close_pairs(x, y, z, mask, 900.0, rv)
            for a, b in zip(got, ref):
                np.testing.assert_array_equal(a, b)


def test_grid_candidates_cover_every_close_pair(rng):
    env = rng.integers(0, 3, 500)
    x, y = rng.uniform(-5e3, 5e3, 500), rng.uniform(-5e3, 5e3, 500)
    p, q = grid_candidates(env, x, y, 700.0)
    cand = {(min(a, b), max(a, b)) for a, b in zip(p.tolist(), q.tolist())}
    assert len(cand) == p.size and not (p == q).any()  # each pair once, never a point with itself
    near = {
        (a, b)
        for a in range(500)
        for b in range(a + 1, 500)
        if env[a] == env[b] and np.hypot(x[a] - x[b], y[a] - y[b]) < 700.0
    }
    assert near <= cand
    assert len(cand) < 0.2 * 500 * 499 / 2  # a neighbourhood, not all pairs
