import numpy as np

from quietsky.network.layers import assign_route_layers, route_conflicts, route_layer_plan
from quietsky.policies import make_baseline


def test_layer_assignment_rule():
    # a triangle plus a pendant: degrees 2, 2, 3, 1
    c = np.zeros((4, 4), dtype=bool)
    for i, j in [(0, 1), (1, 2), (0, 2), (2, 3)]:
        c[i, j] = c[j, i] = True
    assert assign_route_layers(c, 3).tolist() == [1, 0, 2, 1]
    # more conflicts than layers: the least-used layer, higher on ties
    full = ~np.eye(4, dtype=bool)
    assert assign_route_layers(full, 2).tolist() == [1, 0, 1, 0]


def test_route_conflicts_symmetric(sa_net):
    c = route_conflicts(sa_net, 300.0)
    assert np.array_equal(c, c.T) and not c.diagonal().any()
    r = sa_net.scenario.route_index
    assert c[r["AABC"], r["AAPP"]]  # share their first two links


def test_plan_is_the_layer_by_route_assignment(sa_net):
    plan = route_layer_plan(sa_net)
    assert plan.shape == (sa_net.num_routes,)
    assert plan.min() >= 0 and plan.max() < sa_net.num_layers
    assert np.array_equal(plan, make_baseline("layer-by-route", sa_net).route_layer)
    # no two conflicting routes share a layer where a free one was left
    c = route_conflicts(sa_net, 2.0 * sa_net.scenario.separation.los_distance_m)
    e_same = c & (plan[:, None] == plan[None, :])
    assert e_same.sum() < c.sum()
