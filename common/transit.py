"""Staying in the water: checking Dubins paths against the navigable area, and routing around land.

A straight Dubins transition that would cross an island or a headland is replaced by a path over a
*Dubins roadmap*: poses spaced along contours offset from every shore (both headings), joined by
the Dubins paths between nearby poses that stay in the water. A transition that crosses land is
then the shortest chain  exit pose → roadmap poses → entry pose, found with Dijkstra, and its cost
is that chain's true length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import sparse
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree
from shapely.geometry import MultiPolygon, Polygon

from . import dubins

_TOLERANCE_M = 0.1  # sampled points may sit this far outside the water (GPS-scale rounding)


class Water:
    """The navigable water, prepared for fast point-in-polygon tests."""

    def __init__(self, navigable: Polygon | MultiPolygon, turn_radius_m: float) -> None:
        self.polygon = navigable
        self.radius = turn_radius_m
        self._test = navigable.buffer(_TOLERANCE_M)
        shapely.prepare(self._test)
        self.step = turn_radius_m / 4.0  # sampling step: an arc bulges < 1 % of r between samples

    def contains(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return shapely.contains_xy(self._test, xy[:, 0], xy[:, 1])

    def paths_inside(self, q0s: np.ndarray, q1s: np.ndarray) -> np.ndarray:
        """For each pose pair, whether its shortest Dubins path stays in the water."""
        q0s = np.atleast_2d(q0s)
        if len(q0s) == 0:
            return np.zeros(0, dtype=bool)
        pts, off = dubins.sample_many(q0s, q1s, self.radius, self.step)
        inside = self.contains(pts)
        # a path is inside when none of its samples is outside
        bad = np.add.reduceat((~inside).astype(np.int64), off[:-1])
        return bad == 0


def _contour_poses(water: Water, offset: float, spacing: float) -> np.ndarray:
    region = water.polygon.buffer(-offset)
    rings = []
    for part in getattr(region, "geoms", [region]):
        if part.is_empty:
            continue
        rings.extend([part.exterior, *part.interiors])
    out = []
    for ring in rings:
        n = max(3, int(ring.length // spacing))
        d = np.linspace(0.0, ring.length, n, endpoint=False)
        pts = shapely.get_coordinates(shapely.line_interpolate_point(ring, d))
        ahead = shapely.get_coordinates(shapely.line_interpolate_point(ring, (d + 0.25 * spacing) % ring.length))
        h = np.arctan2(ahead[:, 1] - pts[:, 1], ahead[:, 0] - pts[:, 0])
        out.append(np.column_stack([pts, h]))
        out.append(np.column_stack([pts, h + math.pi]))
    return np.concatenate(out) if out else np.zeros((0, 3))


@dataclass
class Roadmap:
    """Poses in the water and the collision-free Dubins paths between nearby ones."""

    water: Water
    poses: np.ndarray  # (N, 3)
    graph: sparse.csr_matrix  # (N, N) metres
    reach_m: float  # how far a query pose is connected to roadmap poses

    @classmethod
    def build(cls, water: Water, footprint_m: float, max_positions: int = 3000) -> "Roadmap":
        r = water.radius
        perimeter = sum(
            ring.length
            for part in getattr(water.polygon, "geoms", [water.polygon])
            for ring in [part.exterior, *part.interiors]
        )
        spacing = max(1.5 * r, footprint_m, 2.0 * perimeter / max_positions)
        offsets = sorted({round(max(1.1 * r, footprint_m / 2), 3), round(2.5 * r, 3)})
        poses = np.concatenate([_contour_poses(water, c, spacing) for c in offsets])
        poses = poses[water.contains(poses[:, :2])]
        reach = 3.0 * spacing
        tree = cKDTree(poses[:, :2])
        pairs = tree.query_pairs(reach, output_type="ndarray")
        i = np.concatenate([pairs[:, 0], pairs[:, 1]])
        j = np.concatenate([pairs[:, 1], pairs[:, 0]])
        cost = dubins.path_lengths(poses[i], poses[j], r)
        keep = cost <= 2.0 * reach  # long loops are never the way round an island
        i, j, cost = i[keep], j[keep], cost[keep]
        ok = water.paths_inside(poses[i], poses[j])
        graph = sparse.csr_matrix((cost[ok], (i[ok], j[ok])), shape=(len(poses), len(poses)))
        return cls(water, poses, graph, 1.5 * reach)

    def _links(self, pose: np.ndarray, outgoing: bool) -> tuple[np.ndarray, np.ndarray]:
        tree_idx = np.flatnonzero(np.hypot(*(self.poses[:, :2] - pose[:2]).T) <= self.reach_m)
        if len(tree_idx) == 0:
            return tree_idx, np.zeros(0)
        near = self.poses[tree_idx]
        a, b = (np.broadcast_to(pose, near.shape), near) if outgoing else (near, np.broadcast_to(pose, near.shape))
        cost = dubins.path_lengths(a, b, self.water.radius)
        ok = self.water.paths_inside(a, b)
        return tree_idx[ok], cost[ok]

    def route(self, q0: np.ndarray, q1: np.ndarray) -> tuple[float, np.ndarray | None]:
        """Shortest water path from pose q0 to pose q1: (length in metres, poses incl. both ends).

        Returns (inf, None) when the roadmap does not connect them.
        """
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        src, c_src = self._links(q0, outgoing=True)
        dst, c_dst = self._links(q1, outgoing=False)
        if len(src) == 0 or len(dst) == 0:
            return math.inf, None
        n = len(self.poses)
        # one extra node, the source, joined to its reachable roadmap poses
        extra = sparse.csr_matrix((c_src, (np.zeros(len(src), dtype=int), src)), shape=(1, n + 1))
        g = sparse.vstack([sparse.hstack([self.graph, sparse.csr_matrix((n, 1))]), extra]).tocsr()
        dist, pred = dijkstra(g, indices=n, return_predecessors=True)
        total = dist[dst] + c_dst
        k = int(np.argmin(total))
        if not math.isfinite(total[k]):
            return math.inf, None
        chain = [int(dst[k])]
        while pred[chain[-1]] != n and pred[chain[-1]] >= 0:
            chain.append(int(pred[chain[-1]]))
        poses = np.vstack([q0, self.poses[chain[::-1]], q1])
        return float(total[k]), poses
