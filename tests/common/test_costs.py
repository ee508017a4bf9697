"""Transition costs between pass ends, overrides and neighbour lists (common/costs.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common import dubins
from common.costs import Overrides, PassEnds, neighbour_candidates, neighbour_lists, transition_costs
from tests.common.instances import random_passes


def _flip(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], q[1], q[2] + math.pi])


def test_build_follows_the_node_model() -> None:
    """Entry of 2i is the start with the pass heading, of 2i+1 the end with heading + pi; depot last."""
    ends = PassEnds.build(
        np.array([[0.0, 0.0], [10.0, 0.0]]),
        np.array([[0.0, 50.0], [10.0, 50.0]]),
        None,
        None,
        None,
        (5.0, -20.0, 0.3),
        4.0,
    )
    assert ends.n_passes == 2 and ends.n_nodes == 6
    np.testing.assert_allclose(ends.entry[0], [0.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(ends.entry[1], [0.0, 50.0, 3 * math.pi / 2])
    np.testing.assert_allclose(ends.entry[4], [5.0, -20.0, 0.3])
    np.testing.assert_allclose(ends.entry[5], [5.0, -20.0, 0.3 + math.pi])
    np.testing.assert_allclose(ends.pass_length_m, [50.0, 50.0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"turn_radius_m": 0.0}, "turn_radius_m > 0"),
        ({"pass_length_m": np.ones(2)}, "pass_length_m of shape"),
        ({"entry": np.zeros((3, 3))}, "entry of shape"),
    ],
)
def test_pass_ends_rejects_bad_input(kwargs: dict[str, object], message: str) -> None:
    """PassEnds names the offending field."""
    base: dict[str, object] = {"entry": np.zeros((4, 3)), "pass_length_m": np.ones(1), "turn_radius_m": 1.0}
    base.update(kwargs)
    with pytest.raises(ValueError, match=message):
        PassEnds(**base)  # type: ignore[arg-type]


def test_transition_cost_is_symmetric() -> None:
    """Dubins exit(u) -> entry(v) equals exit(v) -> entry(u) (reversal symmetry), for raw lengths too."""
    ends = random_passes(15, seed=1)
    m = ends.n_nodes
    u, v = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    mask = u != v
    u, v = u[mask], v[mask]
    exits = ends.entry.copy()
    exits[:, 2] += math.pi
    forward = dubins.path_lengths(exits[u], ends.entry[v], ends.turn_radius_m)
    backward = dubins.path_lengths(exits[v], ends.entry[u], ends.turn_radius_m)
    np.testing.assert_allclose(forward, backward, rtol=1e-9, atol=1e-9)
    c = transition_costs(ends, u, v)
    assert np.array_equal(c, transition_costs(ends, v, u))
    np.testing.assert_allclose(c, forward, rtol=1e-12, atol=1e-9)


def test_transition_cost_matches_dubins_path_length() -> None:
    """c(u, v) is the shortest Dubins length from the exit pose of u to the entry pose of v."""
    ends = random_passes(5, seed=2)
    for u, v in [(0, 3), (2, 11), (10, 1), (7, 4)]:
        lo, hi = min(u, v), max(u, v)
        want = dubins.path_length(tuple(_flip(ends.entry[lo])), tuple(ends.entry[hi]), ends.turn_radius_m)
        assert transition_costs(ends, np.array([u]), np.array([v]))[0] == pytest.approx(want, rel=1e-12)


def test_overrides_replace_dubins_cost_both_ways() -> None:
    """An override applies to (u, v) and (v, u); other pairs keep their Dubins cost."""
    ends = random_passes(4, seed=3)
    plain = transition_costs(ends, np.array([1, 2]), np.array([6, 5]))
    o = Overrides.from_dict({(6, 1): 999.0})
    got = transition_costs(ends, np.array([1, 6, 2]), np.array([6, 1, 5]), o)
    np.testing.assert_allclose(got, [999.0, 999.0, plain[1]])


def test_overrides_update_wins_and_round_trips() -> None:
    """update() adds pairs and replaces shared ones; to_dict() gives (min, max) keys."""
    o = Overrides.from_dict({(3, 1): 5.0, (2, 7): 1.0}).update({(1, 3): 8.0, (0, 9): 2.0})
    assert o.to_dict() == {(1, 3): 8.0, (2, 7): 1.0, (0, 9): 2.0}
    assert len(o) == 3
    assert len(Overrides()) == 0


@pytest.mark.parametrize(
    ("pairs", "message"),
    [
        ({(1, 1): 2.0}, "two different nodes"),
        ({(-1, 2): 2.0}, "two different nodes"),
        ({(1, 2): -1.0}, "cost >= 0"),
        ({(1, 2): math.inf}, "cost >= 0"),
        ({(1, 2): 1.0, (2, 1): 3.0}, "given twice"),
    ],
)
def test_overrides_reject_bad_pairs(pairs: dict[tuple[int, int], float], message: str) -> None:
    """Bad override pairs raise ValueError naming the problem."""
    with pytest.raises(ValueError, match=message):
        Overrides.from_dict(pairs)


def test_neighbour_lists_are_the_cheapest_partners() -> None:
    """On a small instance (k-d prefilter covers every node) the lists are the k cheapest partners."""
    ends = random_passes(6, seed=4)
    m, k = ends.n_nodes, 4
    nb, nc = neighbour_candidates(ends, k)
    assert nb.shape == (m, k) and nb.dtype == np.int64
    for u in range(m):
        others = np.array([v for v in range(m) if v != u and v != u ^ 1])
        c = transition_costs(ends, np.full(others.shape, u), others)
        np.testing.assert_allclose(nc[u], np.sort(c)[:k])
        assert u not in nb[u] and (u ^ 1) not in nb[u]
    assert np.array_equal(neighbour_lists(ends, k), nb)


def test_neighbour_lists_use_overrides_and_clamp_k() -> None:
    """An expensive override drops a pair from the lists; k is clamped to the 2n other nodes."""
    ends = random_passes(3, seed=5)
    nb = neighbour_lists(ends, 50)
    assert nb.shape == (8, 6)
    u, v = 0, int(neighbour_lists(ends, 1)[0, 0])
    nb1 = neighbour_lists(ends, 1, Overrides.from_dict({(u, v): 1e6}))
    assert nb1[0, 0] != v
    with pytest.raises(ValueError, match="k >= 1"):
        neighbour_lists(ends, 0)
