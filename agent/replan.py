"""Replan the rest of a boat's survey with a larger turning radius, on the boat, with the shore's planner.

The passes left are those not yet sailed, plus sailed passes whose swath left a gap (|xte| > s/2 over
at least ``gap_min_m``). They are toured from the boat's current (or predicted) pose with a ``Boat`` of
the new radius by the same stages as ``common.plan.plan_coverage``: ``tour_water.solve_in_water``
(``pass_ends`` + ``WaterCosts``: every transition Dubins at the new radius and inside the navigable
water, or routed round land) and ``assemble.build_route``. The route starts and ends at that pose,
like a shore route at its start pose. ``check_contract`` then verifies the plan contract of
``/work/shared/tools/verify_plan.py``: inside the navigable water (``max_outside_m``) and no curve
tighter than ``min_radius_frac`` x the new radius. No network is needed, so it works with the shore
unreachable.

References
----------
.. [1] N. Karapetyan et al., "Multi-robot Dubins Coverage with Autonomous Surface Vehicles", ICRA 2018,
       Section V (field trials: a boat whose controller drifted could not hold the planned turns).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from shapely.geometry import LineString, MultiPolygon, Polygon

from common import assemble, tour_water
from common.exceptions import FlotillaError
from common.frame import LocalFrame
from common.plan import PlanParams
from common.route import Route, SegmentKind
from common.types import Area, Boat, Pass, PassKind, Pose

from .drift import DriftConfig, ReplanFailed, ReplanRefused, replan_radius
from .tracking import PassReport


def passes_from_assignment(assignment: Any, frame: LocalFrame) -> list[Pass]:
    """The assignment's passes as ``common.types.Pass`` in ``frame``, in the assigned sailing direction."""
    out = []
    for p in assignment.ordered_passes():
        ll = np.asarray(p.points, dtype=float)
        x, y = frame.to_local_xy(ll[:, 0], ll[:, 1])
        out.append(Pass(p.id, np.column_stack([x, y]), PassKind(p.kind)))
    return out


def area_from_navigable(navigable_lonlat: Polygon | MultiPolygon, frame: LocalFrame) -> Area:
    """An ``Area`` for replanning when the boat knows only the navigable water (lon/lat), e.g. its geofence."""
    nav = frame.to_local(navigable_lonlat)
    return Area(nav, nav, frame, shore_mode=False)


def passes_to_replan(
    pass_ids: Sequence[int], sailed: Iterable[int], reports: Sequence[PassReport], gap_min_m: float
) -> list[int]:
    """Ids (in ``pass_ids`` order) of the passes to sail again: not sailed, or sailed with a gap >= ``gap_min_m``."""
    done = set(sailed)
    gappy = {r.pass_id for r in reports if r.done and any(b - a >= gap_min_m for a, b in r.gaps())}
    return [pid for pid in pass_ids if pid not in done or pid in gappy]


def _resample(xy: np.ndarray, step: float) -> np.ndarray:
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return xy[:1]
    t = np.arange(0.0, s[-1], step)
    return np.column_stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])])


def min_radius(xy: np.ndarray, r: float, k: int = 3) -> float:
    """Smallest circumradius of resampled triplets (i-k, i, i+k), spacing r/10 (verify_plan.py's rule)."""
    p = _resample(np.asarray(xy, dtype=float), r / 10.0)
    if len(p) < 2 * k + 1:
        return math.inf
    a, b, c = p[: -2 * k], p[k:-k], p[2 * k :]
    ab, bc, ca = np.hypot(*(b - a).T), np.hypot(*(c - b).T), np.hypot(*(a - c).T)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        rad = ab * bc * ca / (2 * cross)
    rad = rad[np.isfinite(rad)]
    return float(rad.min()) if len(rad) else math.inf


def check_contract(
    route: Route, area: Area, radius_m: float, max_outside_m: float = 0.5, min_radius_frac: float = 0.9
) -> tuple[float, float]:
    """Check the plan contract; return ``(outside_m, min_radius_m)``.

    The whole route is checked for curvature as ``verify_plan.py`` does, except curved (headland)
    passes, which follow the shore as laid out for the old radius; those are checked at their joints.

    Raises
    ------
    ReplanFailed
        If the route leaves the navigable water by more than ``max_outside_m`` or turns tighter than
        ``min_radius_frac`` x ``radius_m``.
    """
    line = LineString(route.polyline())
    outside = float(line.difference(area.navigable).length) if not area.navigable.contains(line) else 0.0
    far = 0.0
    if outside > 0:
        far = float(line.difference(area.navigable.buffer(max_outside_m)).length)
    if far > 0:
        raise ReplanFailed(
            f"the replanned route leaves the navigable water by more than {max_outside_m} m ({far:.1f} m of it)."
        )
    curved = any(s.kind == SegmentKind.SWATH and len(s.points) > 2 for s in route.segments)
    runs: list[np.ndarray] = []
    if not curved:
        runs = [route.polyline()]
    else:
        for s in route.segments:
            if s.kind != SegmentKind.SWATH:
                runs.append(s.points)
    rmin = min((min_radius(p, radius_m) for p in runs), default=math.inf)
    if rmin < min_radius_frac * radius_m:
        raise ReplanFailed(
            f"the replanned route turns at {rmin:.2f} m, tighter than {min_radius_frac} x {radius_m:.2f} m."
        )
    return outside, rmin


def replan_route(
    area: Area, passes: Sequence[Pass], boat: Boat, start: Pose, params: PlanParams | None = None
) -> Route:
    """Tour ``passes`` from and back to ``start`` with ``boat``'s radius (the shore planner's stages).

    Raises
    ------
    ReplanFailed
        If there is no pass left, or the planner cannot reach the passes by water.
    """
    if not passes:
        raise ReplanFailed("no pass left to replan.")
    stage: dict[str, float] = {}
    try:
        result = tour_water.solve_in_water(
            area, boat, list(passes), start, params or PlanParams(), lambda _s: None, stage
        )
    except FlotillaError as error:
        raise ReplanFailed(f"the planner found no route: {error}") from error
    route = assemble.build_route("replan", start, list(passes), result, boat.turn_radius_m)
    # the tour's visits index ``passes``; the route names passes by id, as a shore route does
    visits = tuple((passes[i].id, rev) for i, rev in route.visits)
    return Route(route.boat, route.start, visits, route.segments)


@dataclass(frozen=True)
class ReplanResult:
    """A replanned route, the pass ids it sails in order, and the ``replanned`` event payload."""

    route: Route
    pass_ids: tuple[int, ...]
    old_radius_m: float
    new_radius_m: float
    runtime_s: float
    min_radius_m: float
    event: dict[str, Any] = field(default_factory=dict)


class Replanner:
    """Replans with the guard rail of at most one replan per ``config.replan_interval_s``.

    Parameters
    ----------
    config
        Safety factor, maximum radius and replan interval.
    area
        Navigable water (and cover) in the route's local frame.
    passes
        All the boat's passes (``passes_from_assignment``), in the assigned order.
    boat
        The boat as planned (footprint, radius, speed).
    params
        Planner parameters (seed, ``time_limit_s`` caps the tour search on a Pi).
    gap_min_m
        A sailed pass is sailed again when a gap (|xte| > s/2) is at least this long, metres.
    """

    def __init__(
        self,
        config: DriftConfig,
        area: Area,
        passes: Sequence[Pass],
        boat: Boat,
        params: PlanParams | None = None,
        gap_min_m: float | None = None,
    ) -> None:
        self.config = config
        self.area = area
        self.passes = {p.id: p for p in passes}
        self.order = [p.id for p in passes]
        self.boat = boat
        self.params = params or PlanParams()
        self.gap_min_m = gap_min_m if gap_min_m is not None else boat.footprint_m
        self.last_t: float | None = None

    def replan(
        self,
        t: float,
        pose: Pose,
        estimate_radius_m: float,
        sailed: Iterable[int],
        reports: Sequence[PassReport],
    ) -> ReplanResult:
        """Replan the passes left from ``pose`` with the radius ``replan_radius`` gives for the estimate.

        Raises
        ------
        ReplanRefused
            Within ``replan_interval_s`` of the previous replan.
        RadiusBeyondLimit
            The radius needed exceeds ``max_radius_m``: raise a fault and return home.
        ReplanFailed
            Nothing left, or no route obeys the plan contract.
        """
        c = self.config
        if self.last_t is not None and t - self.last_t < c.replan_interval_s:
            raise ReplanRefused(
                f"last replan {t - self.last_t:.0f} s ago; at most one per {c.replan_interval_s:.0f} s."
            )
        old = self.boat.turn_radius_m
        new = replan_radius(estimate_radius_m, old, c.safety_factor, c.max_radius_m)
        t0 = time.perf_counter()
        ids = passes_to_replan(self.order, sailed, reports, self.gap_min_m)
        boat = Boat(self.boat.footprint_m, new, self.boat.speed_mps)
        route = replan_route(self.area, [self.passes[i] for i in ids], boat, pose, self.params)
        _, rmin = check_contract(route, self.area, new)
        runtime = time.perf_counter() - t0
        self.last_t = t
        self.boat = boat
        order = tuple(pid for pid, _ in route.visits)
        event = {
            "event": "replanned",
            "old_radius_m": round(old, 2),
            "new_radius_m": round(new, 2),
            "estimate_radius_m": round(estimate_radius_m, 2),
            "passes_left": len(order),
            "pass_ids": list(order),
            "route_length_m": round(route.length_m, 1),
            "runtime_s": round(runtime, 3),
        }
        return ReplanResult(route, order, old, new, runtime, rmin, event)


def route_lonlat(route: Route, frame: LocalFrame) -> list[tuple[str, list[tuple[float, float]], int]]:
    """The route's segments as ``(kind, [(lon, lat), ...], pass_id)`` (for upload and for ``legs_from_lonlat``)."""
    out = []
    for s in route.segments:
        lon, lat = frame.to_lonlat_xy(s.points[:, 0], s.points[:, 1])
        out.append(
            (
                s.kind.value,
                [(float(a), float(b)) for a, b in zip(np.atleast_1d(lon), np.atleast_1d(lat))],
                s.pass_id,
            )
        )
    return out
