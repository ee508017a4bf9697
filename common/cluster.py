"""DCAC, area clustering: split the passes into ``k`` clusters first, then one DCS tour per cluster.

The paper's Algorithm 2 [1]_: a graph of passes (an edge where two passes share a side, cost = the
distance between their midpoints), BFS clustering into ``k`` balanced clusters, DCS per cluster.

*Share a side*: the swaths of two passes (each buffered by s/2 + 1 % of s) touch: adjacent strips
of one cell or of two cells, a headland ring and the next, a ring and the sweep ends along it.

*Balanced*, as in CAC [2]_ which the paper follows: a boat farther from the area gets fewer passes.
The work of a cluster is its size ``c(C)`` (the BFS edge costs, the paper's definition) plus its
pass lengths (so long and short passes weigh as they sail); boat ``b``'s target work is
``(W + 2 Σ d) / k - 2 d_b``, with ``W`` the total work and ``d_b`` the distance from boat ``b``'s
start to its nearest pass midpoint, so work plus the trip out and back is the same for all boats.
Boats are served nearest first; each cluster grows by BFS from the unassigned pass nearest its
boat's start, jumping to the nearest unassigned pass when its component runs out; the last cluster
takes what is left. A pass joins a cluster only if that leaves its work nearer the target.

References
----------
.. [1] N. Karapetyan et al., "Multi-robot Dubins Coverage with Autonomous Surface Vehicles",
       ICRA 2018, Section IV-C, Algorithm 2.
.. [2] N. Karapetyan, K. Benson, C. McKinney, P. Taslakian, I. Rekleitis, "Efficient multi-robot
       coverage of a known environment", IROS 2017.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString

from .fleet_costs import FleetCosts, Visit
from .tour import TourParams
from .types import Pass, Pose

_TOUCH_FRAC = 0.01  # swaths buffered by s/2 + 1 % of s touch when the passes are neighbours


def pass_graph(passes: Sequence[Pass], footprint_m: float) -> list[dict[int, float]]:
    """Adjacency of passes sharing a side, with the midpoint distance as edge cost (metres)."""
    lines = [LineString(p.points) for p in passes]
    half = footprint_m / 2 + _TOUCH_FRAC * footprint_m
    swaths = shapely.buffer(np.array(lines, dtype=object), half, cap_style="flat")
    tree = shapely.STRtree(swaths)
    left, right = tree.query(swaths, predicate="intersects")
    mid = np.array(
        [shapely.get_coordinates(shapely.line_interpolate_point(g, 0.5, normalized=True))[0] for g in lines]
    )
    adj: list[dict[int, float]] = [{} for _ in passes]
    for i, j in zip(left.tolist(), right.tolist()):
        if i != j:
            adj[i][j] = float(np.hypot(*(mid[i] - mid[j])))
    return adj


def bfs_clusters(
    passes: Sequence[Pass], adj: list[dict[int, float]], starts: Sequence[Pose]
) -> list[list[int]]:
    """``len(starts)`` clusters of pass indices, balanced as the module docstring says (boat order)."""
    n, k = len(passes), len(starts)
    mid = np.array(
        [p.points[len(p.points) // 2] if len(p.points) > 2 else p.points.mean(axis=0) for p in passes]
    )
    length = np.array([p.length_m for p in passes])
    edge_mean = float(np.mean([c for a in adj for c in a.values()])) if any(adj) else 0.0
    work_total = float(length.sum()) + edge_mean * max(n - 1, 0)
    dist = np.array([float(np.hypot(*(mid - [s.x, s.y]).T).min()) for s in starts])
    target = np.maximum((work_total + 2 * dist.sum()) / k - 2 * dist, 0.0)
    free = np.ones(n, dtype=bool)
    clusters: list[list[int]] = [[] for _ in range(k)]
    served = np.argsort(dist, kind="stable")
    for rank, b in enumerate(served.tolist()):
        if rank == k - 1:
            clusters[b] = np.flatnonzero(free).tolist()
            break
        s = starts[b]
        work = 0.0
        queue: deque[tuple[int, float]] = deque()
        # leave at least one pass for every boat still to serve
        while free.sum() > k - 1 - rank and (work < target[b] or not clusters[b]):
            if not queue:
                cand = np.flatnonzero(free)
                seed = int(cand[np.argmin(np.hypot(*(mid[cand] - [s.x, s.y]).T))])
                queue.append((seed, 0.0))
            i, edge = queue.popleft()
            if not free[i]:
                continue
            if clusters[b] and work + 0.5 * (length[i] + edge) > target[b]:
                break  # nearer the target without this pass than with it
            free[i] = False
            clusters[b].append(i)
            work += length[i] + edge  # c(C): the BFS edge that reached the pass, plus its length
            for j, c in sorted(adj[i].items()):
                if free[j]:
                    queue.append((j, c))
    return clusters


def dcac(fc: FleetCosts, params: object, say: Callable[[str], None]) -> list[list[Visit]]:
    """Algorithm 2: cluster the passes (BFS), then a water-checked DCS tour per cluster."""
    adj = pass_graph(fc.passes, fc.boat.footprint_m)
    clusters = bfs_clusters(fc.passes, adj, fc.starts)
    say("tour")
    tparams = TourParams(
        seed=int(getattr(params, "seed", 0)), time_limit_s=getattr(params, "time_limit_s", None)
    )
    return [fc.solve(b, ids, tparams) for b, ids in enumerate(clusters)]
