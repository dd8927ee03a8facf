"""Departure-schedule rules.

``round-robin-by-first-link`` reproduces the reference scenario (spec section 1.6):

1. Sweep the routes in file order, repeatedly; on each sweep every route with demand left gets
   the next global aircraft index (0, 1, ...) and uses up one unit of demand.
2. The aircraft id is ``id_prefix + od + index`` (e.g. ``PAABC0``).
3. Group aircraft by their route's first link and sort each group by index: the k-th aircraft of
   a group departs at ``start_s + k * spacing_s``. Routes sharing a first link therefore alternate
   round-robin until their demand runs out.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

from quietsky.scenario.model import Departure, Route


def round_robin_by_first_link(
    routes: Sequence[Route], spacing_s: float, start_s: float = 0.0, id_prefix: str = "P"
) -> tuple[Departure, ...]:
    """Departures sorted by (time_s, index) for the given routes' demand."""
    # sweep k gives route r its (k+1)-th aircraft if its demand exceeds k, in file order:
    # aircraft indices follow the keys (k, position); one sort, linear in the aircraft count
    keys = sorted((k, i) for i, r in enumerate(routes) for k in range(r.demand))
    order: list[Route] = [routes[i] for _, i in keys]  # aircraft index -> route
    by_link: dict[str, int] = defaultdict(int)
    deps = []
    for index, r in enumerate(order):
        k = by_link[r.links[0]]
        by_link[r.links[0]] += 1
        deps.append(Departure(f"{id_prefix}{r.od}{index}", r.od, start_s + k * spacing_s, index))
    return tuple(sorted(deps, key=lambda d: (d.time_s, d.index)))
