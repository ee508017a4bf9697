"""Constructive start of the pass tour: greedy matching of pass ends (numba).

Candidate transitions are taken cheapest first; one is kept when both of its nodes are still free
and it joins two different fragments (union-find over passes, so no premature cycle). The
fragments are then chained by nearest free ends (Euclidean), starting from the depot's fragment.

References
----------
.. [1] J. L. Bentley, "Fast algorithms for geometric traveling salesman problems", ORSA Journal on
       Computing 4 (1992), Section 2 (greedy matching).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _find(parent: np.ndarray, i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@numba.njit(cache=True)
def _match(m: int, us: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """Transition mate of every node after greedy matching of the sorted edges (-1 = free)."""
    link = np.full(m, -1, dtype=np.int64)
    parent = np.arange(m // 2)
    for e in range(us.shape[0]):
        u, v = us[e], vs[e]
        if link[u] >= 0 or link[v] >= 0:
            continue
        ru, rv = _find(parent, u >> 1), _find(parent, v >> 1)
        if ru == rv:
            continue
        parent[ru] = rv
        link[u], link[v] = v, u
    return link


@numba.njit(cache=True)
def _chain(link: np.ndarray, xy: np.ndarray, depot: int) -> np.ndarray:
    """Walk the fragments into one cycle, jumping to the nearest free end of an unvisited fragment."""
    m = link.shape[0]
    done = np.zeros(m // 2, dtype=np.bool_)
    free = np.array([u for u in range(m) if link[u] < 0], dtype=np.int64)
    n_free = free.shape[0]
    cur = depot  # find a free end of the depot's fragment
    while link[cur ^ 1] >= 0 and link[cur ^ 1] != depot:
        cur = link[cur ^ 1]
    cur = cur ^ 1  # the free end (its mate is -1)
    t = np.empty(m, dtype=np.int64)
    k = 0
    while k < m:
        t[k], t[k + 1] = cur, cur ^ 1
        done[cur >> 1] = True
        k += 2
        nxt = link[cur ^ 1]
        if nxt < 0 and k < m:
            x, y = xy[cur ^ 1, 0], xy[cur ^ 1, 1]
            best, j_best = np.inf, -1
            for j in range(n_free):
                w = free[j]
                if done[w >> 1]:
                    continue
                d = (xy[w, 0] - x) ** 2 + (xy[w, 1] - y) ** 2
                if d < best:
                    best, j_best = d, j
            nxt = free[j_best]
        cur = nxt
    return t


def greedy_tour(m: int, nb: np.ndarray, nc: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """A cycle of all ``m`` nodes (pass ends adjacent) from greedy matching of candidate edges.

    Parameters
    ----------
    m
        Number of nodes ``2n + 2``; node ``m - 2`` is the depot.
    nb, nc
        Candidate partners (shape (m, k)) and their costs in metres.
    xy
        Node positions in metres, shape (m, 2), for chaining the fragments.
    """
    us = np.repeat(np.arange(m, dtype=np.int64), nb.shape[1])
    vs = nb.ravel().astype(np.int64)
    order = np.argsort(nc.ravel(), kind="stable")
    link = _match(m, us[order], vs[order])
    return _chain(link, np.ascontiguousarray(xy, dtype=np.float64), m - 2)
