import numpy as np
import pytest

from quietsky.geometry import haversine_m, segments_intersect
from quietsky.sim.separation import legs_meet
from tests.builders import build


def test_route_lengths_match_great_circle(south_austin, sa_net):
    sc = south_austin
    for r, route in enumerate(sc.routes):
        pts = []
        for lid in route.links:
            lk = sc.link(lid)
            pts += [(lk.start_lat_deg, lk.start_lon_deg), (lk.end_lat_deg, lk.end_lon_deg)]
        lat, lon = np.array(pts).T
        ref = haversine_m(lat[:-1], lon[:-1], lat[1:], lon[1:]).sum()
        assert sa_net.route_length_m[r] == pytest.approx(ref, rel=1e-5)
    assert sa_net.route_length_m.min() == pytest.approx(11_466, abs=2)
    assert sa_net.route_length_m.max() == pytest.approx(31_037, abs=2)  # AABC


def test_legs_alternate_links_and_connectors(south_austin, sa_net):
    net, sc = sa_net, south_austin
    r = sc.route_index["AABC"]
    g0, n = net.route_leg_first[r], net.route_n_legs[r]
    assert n == 5
    names = [sc.links[k].id if k >= 0 else "-" for k in net.leg_link[g0 : g0 + n]]
    assert names == ["AASA", "-", "SAPP", "-", "PPBC"]
    assert np.all(np.diff(net.leg_key_m) >= 0)
    # consecutive legs share their endpoints
    assert np.allclose(net.leg_end_xy_m[g0 : g0 + n - 1], net.leg_start_xy_m[g0 + 1 : g0 + n])


def slow_zone(net, r, s):
    """Reference: zone membership by geometry, and the paper link by walking the route."""
    leg, x, y = net.locate(np.array([r]), np.array([s]))
    d = np.hypot(net.vport_xy_m[:, 0] - x[0], net.vport_xy_m[:, 1] - y[0])
    inside = np.flatnonzero(d < net.vport_radius_m)
    vp = int(inside[np.argmin(d[inside])]) if inside.size else -1
    link = int(net.leg_link[leg[0]])
    last = link
    if link < 0:  # connector: the previous leg's link
        last = int(net.leg_link[leg[0] - 1])
    clean = vp if vp >= 0 else net.num_vertiports + last
    # paper: walk in 1 m steps, set the link when leaving a circle
    paper, was_inside = -1, True
    for t in np.arange(0.0, s + 0.5, 1.0):
        lg, px, py = net.locate(np.array([r]), np.array([min(t, s)]))
        din = np.hypot(net.vport_xy_m[:, 0] - px[0], net.vport_xy_m[:, 1] - py[0])
        ins = bool((din < net.vport_radius_m).any())
        lk = int(net.leg_link[lg[0]])
        if not ins and was_inside and lk >= 0:
            paper = lk
        was_inside = ins
    return vp, clean, paper


@pytest.mark.slow
def test_zone_tables_match_slow_reference(sa_net, rng):
    net = sa_net
    for _ in range(25):
        r = int(rng.integers(net.num_routes))
        s = float(rng.uniform(0, net.route_length_m[r]))
        iv = net.zone_interval(np.array([r]), np.array([s]))[0]
        vp, clean, paper = slow_zone(net, r, s)
        assert net.zb_vport[iv] == vp
        assert net.zb_zone[iv] == clean
        assert net.zb_link_paper[iv] == paper, (r, s)


def test_destination_zone_never_reached_before_goal(south_austin, sa_net):
    """Aircraft are done 500 m before the end, outside the destination circle (spec 2.5)."""
    net = sa_net
    for r in range(net.num_routes):
        s = net.route_length_m[r] - south_austin.separation.goal_distance_m
        iv = net.zone_interval(np.array([r]), np.array([s]))[0]
        assert net.zb_vport[iv] == -1


def test_rest_intersection_tables_match_brute_force(sa_net):
    net = sa_net
    G = len(net.leg_len_m)
    last = net.route_leg_first[net.leg_route] + net.route_n_legs[net.leg_route] - 1
    for g in range(0, G, 7):
        for h in range(0, G, 5):
            a = range(g + 1, last[g] + 1)
            b = range(h + 1, last[h] + 1)
            hit = any(
                segments_intersect(
                    net.leg_start_xy_m[p],
                    net.leg_end_xy_m[p],
                    net.leg_start_xy_m[q],
                    net.leg_end_xy_m[q],
                )
                for p in a
                for q in b
            )
            gg, rh, hh = np.array([g]), net.leg_route[[h]], np.array([h])
            assert legs_meet(net, gg, rh, hh, include_current=False)[0] == hit
            hit_incl = hit or any(
                segments_intersect(
                    net.leg_start_xy_m[p],
                    net.leg_end_xy_m[p],
                    net.leg_start_xy_m[q],
                    net.leg_end_xy_m[q],
                )
                for p in range(g, last[g] + 1)
                for q in range(h, last[h] + 1)
            )
            assert legs_meet(net, gg, rh, hh, include_current=True)[0] == hit_incl


def test_reverse_links(south_austin, sa_net):
    li = south_austin.link_index
    assert sa_net.link_reverse[li["AADT"]] == li["DTAA"]
    assert (sa_net.link_reverse >= 0).all()


def test_hand_built_geometry():
    sc, net, _ = build(
        {"A": (0.0, 0.0), "B": (5000.0, 0.0)},
        {"AB": ("A", "B", (0.0, 0.0), (5000.0, 0.0))},
        {"AB": ["AB"]},
        [("AB", 0.0)],
    )
    assert net.route_length_m[0] == pytest.approx(5000.0, rel=1e-4)
    assert net.num_zones == 3 and net.zone_names == ("A", "B", "AB")
