"""Rolling DCB: re-plan the flights not yet created from where the traffic actually is.

The static plan (:func:`quietsky.dcb.ground_delays`) predicts every passage from the schedule
at the cruise speed. In flight the schedule drifts: ground holds, climbs and turns make
flights late, and flights delayed for a queue that has since cleared wait longer than they
need to. A rolling re-plan, every ``dcb_replan_s`` of an episode, predicts the remaining node
passages of the flights already created from their progress now (same nominal speed), fixes
them, and gives the flights not yet created, first scheduled first served, the smallest delay
from their *original* schedule at which they keep every node's headway from the fixed passages
and from each other, never leaving before now. Pure functions, and :func:`replan_env`, which
the simulator calls per env and which updates that env's schedule in its state.
"""

from __future__ import annotations

import numpy as np

from quietsky.dcb.rbs import ration_by_schedule
from quietsky.units import KT_TO_MPS


def csr_rows(ptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sub_ptr, index)``: the CSR table of ``rows`` (in that order) as a new pointer array
    and the indices of their entries in the full table."""
    counts = ptr[rows + 1] - ptr[rows]
    sub_ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    index = np.arange(sub_ptr[-1]) - np.repeat(sub_ptr[:-1] - ptr[rows], counts)
    return sub_ptr, index


def predicted_passages(
    ptr: np.ndarray,
    node: np.ndarray,
    offset_s: np.ndarray,
    flights: np.ndarray,
    progress_m: np.ndarray,
    now_s: float,
    speed_mps: float,
    after_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``(node, t_s)`` of the passages of ``flights`` (with their route progress now) later
    than ``after_s``, predicted at ``speed_mps``: ``now + offset - progress / speed``."""
    sub_ptr, idx = csr_rows(ptr, flights)
    lag = np.repeat(np.asarray(progress_m, dtype=np.float64) / speed_mps, np.diff(sub_ptr))
    t = now_s + offset_s[idx] - lag
    keep = t > after_s
    return node[idx][keep], t[keep]


def replan(
    sched_s: np.ndarray,
    pending: np.ndarray,
    ptr: np.ndarray,
    node: np.ndarray,
    offset_s: np.ndarray,
    headway_s: np.ndarray,
    now_s: float,
    quantum_s: float,
    fixed_node: np.ndarray,
    fixed_t: np.ndarray,
) -> np.ndarray:
    """[P] ground delays of the ``pending`` flights (from their scheduled times ``sched_s``
    [N]) that keep the node headways from the ``fixed`` passages and from each other, none
    leaving before ``now_s``."""
    sub_ptr, idx = csr_rows(ptr, pending)
    return ration_by_schedule(
        sched_s[pending],
        sub_ptr,
        node[idx],
        offset_s[idx],
        headway_s,
        quantum_s,
        earliest_s=np.full(pending.size, float(now_s)),
        fixed_node=fixed_node,
        fixed_t=fixed_t,
    )


def replan_env(
    state,
    e: int,
    net,
    passages: tuple[np.ndarray, np.ndarray, np.ndarray],
    headway_s: np.ndarray,
    quantum_s: float,
    first_departure_s: float = 0.0,
) -> None:
    """Re-plan env ``e`` of the simulator state ``state`` in place at its current time: the
    flights it has not created yet (``state.dep_order[e, next_dep:]``) get new delays around the
    predicted passages of those it has (airborne, or held on the ground), and its schedule
    arrays (``dep_time_s``, ``dcb_delay_s``, ``dep_order``, ``dep_sorted_s``) are updated.
    ``passages``: :func:`quietsky.dcb.nodes.node_passages` of ``net``."""
    st = state
    now = float(st.t_s[e])
    k = int(st.next_dep[e])
    pending = st.dep_order[e, k:]
    if pending.size == 0:
        return
    slots = np.flatnonzero(st.used[e] & ~st.done_now[e])
    speed = net.scenario.performance.cruise_cas_kt * KT_TO_MPS
    ptr, node, offset = passages
    fixed = predicted_passages(
        ptr, node, offset, st.ac[e, slots], st.s_m[e, slots], now, speed,
        now - float(np.max(headway_s)),
    )  # fmt: skip
    sched = net.ac_dep_time_s
    delay = replan(sched, pending, ptr, node, offset, headway_s, now, quantum_s, *fixed)
    st.dcb_delay_s[e, pending] = delay
    t_dep = np.maximum(sched[pending] + delay, first_departure_s)
    st.dep_time_s[e, pending] = t_dep
    order = np.lexsort((pending, t_dep))
    st.dep_order[e, k:] = pending[order]
    st.dep_sorted_s[e, k:] = t_dep[order]
