"""DCAC's pass graph and BFS clustering on hand-built passes."""

from __future__ import annotations

import numpy as np

from common.cluster import bfs_clusters, pass_graph
from common.types import Pass, PassKind, Pose


def strips(n: int, s: float = 10.0, length: float = 100.0) -> list[Pass]:
    """``n`` adjacent sweep passes ``s`` apart (x = 0, s, 2s, ...), each ``length`` long along +y."""
    return [Pass(i, np.array([[i * s, 0.0], [i * s, length]]), PassKind.SWEEP, 0) for i in range(n)]


def test_graph_links_adjacent_strips_only() -> None:
    """Strips s apart share a side (edge cost = s between midpoints); strips 2s apart do not."""
    adj = pass_graph(strips(4), 10.0)
    assert adj[0] == {1: 10.0}
    assert adj[1] == {0: 10.0, 2: 10.0}
    assert 3 not in adj[1]


def test_clusters_partition_and_balance() -> None:
    """One shared start: 12 equal strips split into 3 clusters of 4, every pass in exactly one."""
    passes = strips(12)
    clusters = bfs_clusters(passes, pass_graph(passes, 10.0), [Pose(-20.0, 0.0, 0.0)] * 3)
    assert sorted(i for c in clusters for i in c) == list(range(12))
    assert sorted(len(c) for c in clusters) == [4, 4, 4]


def test_farther_boat_gets_fewer_passes() -> None:
    """A boat 500 m away gets fewer passes than a boat next to the strips."""
    passes = strips(20)
    near, far = Pose(-20.0, 0.0, 0.0), Pose(700.0, 0.0, 0.0)
    clusters = bfs_clusters(passes, pass_graph(passes, 10.0), [near, far])
    assert sorted(i for c in clusters for i in c) == list(range(20))
    assert len(clusters[1]) < len(clusters[0])
    assert all(clusters)
