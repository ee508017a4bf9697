"""The tour over passes, with every transition kept in the water.

Costs are Dubins lengths unless a transition's shortest Dubins path leaves the water; then its
cost is the length of the water route around the land (``transit.Roadmap``). Candidate
transitions (the neighbour lists the search uses) are checked before the search; after it, the
tour's own transitions are checked, any that leave the water get their true cost, and the search
runs again from the last tour, until the tour uses only transitions that stay in the water.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from .costs import Overrides, PassEnds, neighbour_lists
from .exceptions import PlanningError
from .tour import Tour, TourParams, solve_tour
from .transit import Roadmap, Water, best_word_inside
from .types import Area, Boat, Pass, Pose

if TYPE_CHECKING:
    from .plan import PlanParams

log = logging.getLogger(__name__)

_UNREACHABLE_M = 1.0e7  # cost of a transition no water route joins: the search avoids it
_MAX_ROUNDS = 20
_PRECHECK_NEIGHBOURS = 24  # more than the search's lists: kicks make edges beyond them


@dataclass
class WaterTour:
    """A tour and the water routes of the transitions that go round land."""

    tour: Tour
    ends: PassEnds
    routes: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)  # (u, v) → poses
    solver: str = "dcs-ils"

    def transition_poses(self, u: int, v: int) -> np.ndarray | None:
        """Pose chain of a routed transition u → v, or None for a plain Dubins transition."""
        if (u, v) in self.routes:
            return self.routes[(u, v)]
        if (v, u) in self.routes:
            back = self.routes[(v, u)][::-1].copy()
            back[:, 2] += math.pi
            return back
        return None


def pass_ends(passes: list[Pass], start: Pose, r: float) -> PassEnds:
    starts = np.array([p.points[0] for p in passes])
    ends = np.array([p.points[-1] for p in passes])
    h0 = np.array([p.start_heading for p in passes])
    h1 = np.array([p.end_heading for p in passes])
    lengths = np.array([p.length_m for p in passes])
    return PassEnds.build(starts, ends, h0, h1, lengths, start.as_tuple(), r)


class WaterCosts:
    """Checks transitions against the water and prices those that leave it."""

    def __init__(self, area: Area, boat: Boat, ends: PassEnds) -> None:
        self.water = Water(area.navigable, boat.turn_radius_m)
        self.footprint = boat.footprint_m
        self.ends = ends
        self.exit = ends.entry.copy()
        self.exit[:, 2] += math.pi
        self._roadmap: Roadmap | None = None
        self.checked: set[tuple[int, int]] = set()
        self.prices: dict[tuple[int, int], float] = {}
        self.routes: dict[tuple[int, int], np.ndarray] = {}

    @property
    def roadmap(self) -> Roadmap:
        if self._roadmap is None:
            self._roadmap = Roadmap.build(self.water, self.footprint)
        return self._roadmap

    def check(self, u: np.ndarray, v: np.ndarray) -> int:
        """Check transitions u[i] → v[i]; price the ones that leave the water. Returns how many did."""
        todo: dict[tuple[int, int], tuple[int, int]] = {}
        for a, b in zip(u.tolist(), v.tolist()):
            key = (min(a, b), max(a, b))
            if key not in self.checked:
                todo.setdefault(key, (a, b))  # costs are symmetric: check one direction only
        pairs = list(todo.values())
        if not pairs:
            return 0
        uu = np.array([p[0] for p in pairs])
        vv = np.array([p[1] for p in pairs])
        # both directions: where two words tie, the two directions may take different curves
        inside = self.water.paths_inside(self.exit[uu], self.ends.entry[vv]) & self.water.paths_inside(
            self.exit[vv], self.ends.entry[uu]
        )
        for a, b in pairs:
            self.checked.add((min(a, b), max(a, b)))
        bad = [(a, b) for (a, b), ok in zip(pairs, inside) if not ok]
        for a, b in bad:
            # a longer Dubins word often stays in the water; only then go round by the roadmap
            cost, poses = best_word_inside(self.water, self.exit[a], self.ends.entry[b])
            back, _ = best_word_inside(self.water, self.exit[b], self.ends.entry[a])
            if not math.isfinite(back):
                cost, poses = math.inf, None
            if not math.isfinite(cost):
                cost, poses = self.roadmap.route(self.exit[a], self.ends.entry[b])
            self.prices[(a, b)] = cost if math.isfinite(cost) else _UNREACHABLE_M
            if poses is not None:
                self.routes[(a, b)] = poses
        return len(bad)

    def overrides(self) -> Overrides:
        return Overrides.from_dict(self.prices)


class UnreachablePasses(PlanningError):
    """Passes that no water route joins to the start (a basin behind a channel narrower than a turn)."""

    def __init__(self, indices: list[int]) -> None:
        super().__init__(f"{len(indices)} passes cannot be reached by water from the start pose.")
        self.indices = indices


def _cut_off(ends: PassEnds, u: np.ndarray, v: np.ndarray, prices: dict[tuple[int, int], float]) -> list[int]:
    """Passes outside the start's component of the graph of water-feasible candidate transitions."""
    n = ends.n_passes
    ok = np.array([prices.get((a, b), prices.get((b, a), 0.0)) < _UNREACHABLE_M for a, b in zip(u.tolist(), v.tolist())])
    pairs = np.arange(0, ends.n_nodes, 2)
    rows = np.concatenate([u[ok], pairs])
    cols = np.concatenate([v[ok], pairs + 1])
    graph = sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(ends.n_nodes, ends.n_nodes))
    _, label = connected_components(graph, directed=False)
    home = label[2 * n]
    return [i for i in range(n) if label[2 * i] != home]


def solve_reachable(
    area: Area,
    boat: Boat,
    passes: list[Pass],
    start: Pose,
    params: PlanParams,
    say: Callable[[str], None],
    stage: dict[str, float],
) -> tuple[WaterTour, list[Pass], list[Pass]]:
    """``solve_in_water`` on the passes the start can reach by water; the others are returned apart.

    Returns the tour, the passes it covers (renumbered 0..m-1, as the tour indexes them) and the
    passes left out. Raises PlanningError when no pass at all can be reached.
    """
    try:
        return solve_in_water(area, boat, passes, start, params, say, stage), passes, []
    except UnreachablePasses as error:
        lost = set(error.indices)
        kept = [p for i, p in enumerate(passes) if i not in lost]
        dropped = [p for i, p in enumerate(passes) if i in lost]
        if not kept:
            raise PlanningError("no pass can be reached by water from the start pose.") from error
        log.warning("%d of %d passes cannot be reached by water from the start; planning the rest", len(dropped), len(passes))
        kept = [Pass(i, p.points, p.kind, p.cell) for i, p in enumerate(kept)]
        return solve_in_water(area, boat, kept, start, params, say, stage), kept, dropped


def solve_in_water(
    area: Area,
    boat: Boat,
    passes: list[Pass],
    start: Pose,
    params: PlanParams,
    say: Callable[[str], None],
    stage: dict[str, float],
) -> WaterTour:
    """Tour over ``passes`` from and back to ``start`` using only transitions that stay in the water."""
    r = boat.turn_radius_m
    t = time.perf_counter()
    ends = pass_ends(passes, start, r)
    costs = WaterCosts(area, boat, ends)
    tparams = TourParams(seed=params.seed, time_limit_s=params.time_limit_s)
    nb = neighbour_lists(ends, max(tparams.neighbours, _PRECHECK_NEIGHBOURS))
    u = np.repeat(np.arange(ends.n_nodes), nb.shape[1])
    costs.check(u, nb.ravel())
    stage["costs"] = time.perf_counter() - t
    lost = _cut_off(ends, u, nb.ravel(), costs.prices)
    if lost:
        raise UnreachablePasses(lost)

    say("tour")
    t = time.perf_counter()
    tour = solve_tour(ends, tparams, costs.overrides() or None)
    # a repair round starts from a good tour and only has to route round a few new crossings
    repair = replace(tparams, max_iterations=max(200, tparams.iterations_for(ends.n_passes) // 20))
    for _ in range(_MAX_ROUNDS):
        nodes = tour.nodes()
        if costs.check(nodes[0::2], nodes[1::2]) == 0:
            break
        tour = solve_tour(ends, repair, costs.overrides(), initial=tour)
    else:
        nodes = tour.nodes()
        costs.check(nodes[0::2], nodes[1::2])  # the last tour's land crossings get their water routes
    stage["tour"] = time.perf_counter() - t
    nodes = tour.nodes()
    for a, b in zip(nodes[0::2], nodes[1::2]):
        key = (int(a), int(b))
        if costs.prices.get(key, costs.prices.get(key[::-1], 0.0)) >= _UNREACHABLE_M:
            raise PlanningError("some passes cannot be reached by water from the start pose.")
    return WaterTour(tour, ends, costs.routes)
