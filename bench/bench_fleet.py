"""Fleet benchmark: dcrc, dcrc-fhk and dcac against OR-Tools (min-max VRP) and, for k = 1, LKH (elkai)
and a lawnmower "snake" order, on real lakes.

Protocol: seed 0; dcrc's time includes the layout and the single tour (the peers get the passes free); every boat starts at one fixed interior point (``representative_point`` of the
area shrunk by 3 r), heading east; the same passes and the same Dubins costs with the same water
checks for every method; every route is re-priced at true costs (transitions that leave the water
get their water route) before its length is reported, so a peer that used a land-crossing
transition pays for it. OR-Tools gets dcrc's wall time as its limit, then 10× it (capped at
``--cap`` seconds). Peers are optional (``pip install -e .[bench]``); missing ones show as "—".
Usage: ``python -m bench.bench_fleet [--maps NAME ...] [--ks 1 2 3 5 10] [--out bench/out/fleet.md]``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LAKES = ROOT.parent / "shared" / "lakes"
MAPS = {
    "estany": (ROOT / "shore/data/estany_de_lilla.geojson", 10.0, 6.0),
    "ns_clip": (LAKES / "ns_unnamed_lake_clip_200m.geojson", 5.0, 3.0),
    "long_clip": (LAKES / "long_lake_ns_clip_200m.geojson", 5.0, 3.0),
    "sissabagama_1km": (LAKES / "sissabagama_clip_1km.geojson", 10.0, 6.0),
}
SCALE_M = 1000.0  # OR-Tools / LKH take integer costs: millimetres


def _setup(path: Path, s: float, r: float, k: int) -> tuple[Any, Any, Any, list[tuple[int, bool]], float]:
    """Area, boat, fleet costs, the single DCS tour and the seconds layout + tour took."""
    from common import layout, tour_water
    from common.area import load_area
    from common.fleet_costs import FleetCosts
    from common.plan import PlanParams
    from common.types import Boat, Pose

    area = load_area(path)
    boat = Boat(s, r)
    p = area.cover.buffer(-3 * r).representative_point()
    start = Pose(p.x, p.y, 0.0)
    t = time.perf_counter()
    lay = layout.lay_out(area, boat)
    single = tour_water.solve_in_water(area, boat, lay.passes, start, PlanParams(), lambda _: None, {})
    tour = [(int(i), bool(rv)) for i, rv in zip(single.tour.order, single.tour.reversed)]
    fc = FleetCosts(area, boat, lay.passes, [start] * k)
    fc.seed_hubs()
    fc.settle(0, tour)
    return area, boat, fc, tour, time.perf_counter() - t


def _arc_matrix(fc: Any) -> np.ndarray:
    """Costs between *visits*: node 0 = depot, node 1 + 2p + d = pass p sailed in direction d.
    arc[a, b] = length of a's pass + transition from its exit to b's entry (known costs)."""
    n = fc.n
    first = np.arange(2 * n, dtype=np.int64)  # entry node of visit (p, d) is 2p + d
    ext = np.concatenate([[2 * n + 1], first ^ 1])
    arr = np.concatenate([[2 * n], first])  # arriving at the depot: 2n
    m = 2 * n + 1
    u = np.repeat(ext, m)
    v = np.tile(arr, m)
    valid = (u != v) & ((u >> 1) != (v >> 1)) | (u >= 2 * n) | (v >= 2 * n)
    c = np.zeros(m * m)
    c[valid] = fc.cost(0, u[valid], v[valid])
    arc = c.reshape(m, m)
    lengths = np.concatenate([[0.0], np.repeat([p.length_m for p in fc.passes], 2)])
    arc += lengths[:, None]
    np.fill_diagonal(arc, 0.0)
    return arc


def _visits_true_max(fc: Any, routes: list[list[tuple[int, bool]]]) -> float:
    return max(fc.settle(b, r) for b, r in enumerate(routes))


def ortools_minmax(fc: Any, k: int, seconds: float) -> float | None:
    """Min-max VRP: a disjunction per pass over its two directions, global span cost on distance."""
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        return None
    arc = np.rint(_arc_matrix(fc) * SCALE_M).astype(np.int64)
    m = arc.shape[0]
    manager = pywrapcp.RoutingIndexManager(m, k, 0)
    routing = pywrapcp.RoutingModel(manager)
    rows = arc.tolist()

    def dist(i: int, j: int) -> int:
        return rows[manager.IndexToNode(i)][manager.IndexToNode(j)]

    cb = routing.RegisterTransitCallback(dist)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    routing.AddDimension(cb, 0, int(arc.sum(axis=1).max() * 4 + 1), True, "distance")
    routing.GetDimensionOrDie("distance").SetGlobalSpanCostCoefficient(100)
    for p in range(fc.n):
        routing.AddDisjunction([manager.NodeToIndex(1 + 2 * p), manager.NodeToIndex(2 + 2 * p)])
    sp = pywrapcp.DefaultRoutingSearchParameters()
    sp.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    sp.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    sp.time_limit.FromMilliseconds(max(1, int(seconds * 1000)))
    sol = routing.SolveWithParameters(sp)
    if sol is None:
        return math.nan
    routes = []
    for b in range(k):
        idx, visits = routing.Start(b), []
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if node:
                visits.append(((node - 1) // 2, bool((node - 1) % 2)))
            idx = sol.Value(routing.NextVar(idx))
        routes.append(visits)
    return _visits_true_max(fc, routes)


def lkh_tour(fc: Any) -> float | None:
    """k = 1: the generalized TSP (one visit per pass) by the Noon–Bean transform to an ATSP, LKH-3 (elkai)."""
    try:
        import elkai
    except ImportError:
        return None
    arc = _arc_matrix(fc)
    m = arc.shape[0]
    big = float(math.ceil(arc.max()) + 1)  # keep (n + 1)·big·100 (LKH's precision) well under 2**31
    partner = np.arange(m)
    partner[1::2], partner[2::2] = np.arange(2, m, 2), np.arange(1, m, 2)  # 1<->2, 3<->4, depot alone
    # entered at x, the tour steps x -> partner(x) for free and leaves from partner(x) paying x's arcs
    d = big + arc[partner, :]
    d[np.arange(m), partner] = 0.0
    np.fill_diagonal(d, 0.0)
    dm = elkai.DistanceMatrix(np.rint(d).astype(np.int64).tolist())  # metres
    seq = dm.solve_tsp(runs=5)
    seq = seq[:-1] if seq[-1] == seq[0] else seq
    i0 = seq.index(0)
    seq = seq[i0:] + seq[:i0]
    visits, seen = [], set()
    for x in seq[1:]:
        p = (x - 1) // 2
        if p not in seen:
            seen.add(p)
            visits.append((p, bool((x - 1) % 2)))
    if len(visits) != fc.n:
        return math.nan
    return fc.settle(0, visits)


def snake(fc: Any, sweep_angle_deg: float) -> float:
    """k = 1: every pass in sweep order (across the sweep direction), alternating direction."""
    a = math.radians(sweep_angle_deg)
    normal = np.array([-math.sin(a), math.cos(a)])
    along = np.array([math.cos(a), math.sin(a)])
    mid = np.array([p.points.mean(axis=0) for p in fc.passes])
    order = np.lexsort((mid @ along, np.round(mid @ normal, 1)))
    visits = []
    for j, p in enumerate(order.tolist()):
        pts = fc.passes[p].points
        forward = float((pts[-1] - pts[0]) @ along) >= 0
        visits.append((p, forward == bool(j % 2)))
    return fc.settle(0, visits)


def run_map(name: str, ks: list[int], cap: float, search_s: float) -> list[dict[str, Any]]:
    from common.cluster import dcac
    from common.fleet import fleet_lower_bound
    from common.layout import lay_out
    from common.minmax import MinMaxParams, minmax_search
    from common.plan import PlanParams
    from common.split import fhk_split, optimal_split

    path, s, r = MAPS[name]
    rows = []
    for k in ks:
        area, boat, fc, tour, t_tour = _setup(path, s, r, k)
        single = fc.settle(0, tour)
        ideal = single / k
        lb = fleet_lower_bound(fc, k)
        row: dict[str, Any] = {"map": name, "passes": fc.n, "k": k, "ideal": ideal, "lb": lb}
        t = time.perf_counter()
        routes = optimal_split(fc, tour)
        routes = minmax_search(fc, routes, MinMaxParams(time_limit_s=search_s))
        row["dcrc"], row["dcrc_s"] = _visits_true_max(fc, routes), time.perf_counter() - t + t_tour
        t = time.perf_counter()
        row["fhk"], row["fhk_s"] = (
            _visits_true_max(fc, [v for v in fhk_split(fc, tour) if v] or [[]]),
            time.perf_counter() - t,
        )
        t = time.perf_counter()
        row["dcac"], row["dcac_s"] = (
            _visits_true_max(fc, dcac(fc, PlanParams(), lambda _: None)),
            time.perf_counter() - t,
        )
        budget = max(1.0, row["dcrc_s"])
        row["ort_1x"] = ortools_minmax(fc, k, budget)
        row["ort_10x"] = ortools_minmax(fc, k, min(cap, 10 * budget))
        row["ort_s"] = budget
        if k == 1:
            row["lkh"] = lkh_tour(fc)
            row["snake"] = snake(fc, lay_out(area, boat).sweep_angle_deg)
        rows.append(row)
        print(name, k, {a: (round(b, 1) if isinstance(b, float) else b) for a, b in row.items()}, flush=True)
    return rows


def _f(x: Any, ref: float) -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return "fail"
    if x >= 1e7:  # a transition no water route joins (common.tour_water's unreachable price)
        return "no water route"
    return f"{x / 1000:.2f} ({x / ref:.3f})"


def table(rows: list[dict[str, Any]]) -> str:
    head = (
        f"Machine: {platform.machine()}, Python {platform.python_version()}, 2 cores; seed 0; one shared start.\n"
        "Cells: max route km (ratio to the paper's ideal = single DCS tour / k). OR-Tools: min-max VRP with "
        "GLS, given dcrc's time (1×) and 10× it. LB = fleet_lower_bound.\n\n"
        "| map | passes | k | ideal km | dcrc | dcrc/LB | dcrc s | dcrc-fhk | dcac | OR-Tools 1× | OR-Tools 10× | "
        "LKH (k=1) | snake (k=1) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        ideal = r["ideal"]
        lines.append(
            f"| {r['map']} | {r['passes']} | {r['k']} | {ideal / 1000:.2f} | {_f(r['dcrc'], ideal)} | "
            f"{r['dcrc'] / r['lb']:.3f} | {r['dcrc_s']:.1f} | {_f(r['fhk'], ideal)} | {_f(r['dcac'], ideal)} | "
            f"{_f(r['ort_1x'], ideal)} | {_f(r['ort_10x'], ideal)} | {_f(r.get('lkh'), ideal) if r['k'] == 1 else ''} | "
            f"{_f(r.get('snake'), ideal) if r['k'] == 1 else ''} |"
        )
    return head + "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", nargs="*", default=list(MAPS))
    ap.add_argument("--ks", nargs="*", type=int, default=[1, 2, 3, 5, 10])
    ap.add_argument("--cap", type=float, default=60.0, help="cap on OR-Tools' 10× budget, seconds")
    ap.add_argument("--search", type=float, default=5.0, help="dcrc MinMax search limit, seconds")
    ap.add_argument("--out", default=str(ROOT / "bench/out/fleet.md"))
    args = ap.parse_args()
    rows = [row for name in args.maps for row in run_map(name, args.ks, args.cap, args.search)]
    Path(args.out).write_text(table(rows), encoding="utf-8")
    Path(args.out).with_suffix(".json").write_text(json.dumps(rows, indent=1), encoding="utf-8")
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
