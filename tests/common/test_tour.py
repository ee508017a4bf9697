"""The single-boat tour solver over passes (common/tour.py)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from common import dubins
from common.costs import Overrides, PassEnds, transition_costs
from common.tour import Tour, TourParams, solve_tour, tour_cost
from tests.common.instances import parallel_passes, random_passes


def _brute_force(ends: PassEnds) -> float:
    """Optimum over all orders x all 2^n directions, from a dense cost matrix."""
    n, m = ends.n_passes, ends.n_nodes
    u, v = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    c = transition_costs(ends, u, v)
    perms = np.array(list(itertools.permutations(range(n))))  # (P, n)
    dirs = (np.arange(2**n)[:, None] >> np.arange(n)) & 1  # (D, n)
    entry = 2 * perms[:, None, :] + dirs[None, :, :]  # (P, D, n)
    exit_ = entry ^ 1
    total = c[2 * n + 1, entry[..., 0]] + c[exit_[..., -1], 2 * n]
    total = total + c[exit_[..., :-1], entry[..., 1:]].sum(axis=-1)
    return float(total.min() + ends.pass_length_m.sum())


def _assert_valid(tour: Tour, ends: PassEnds) -> None:
    """Every pass once; nodes() runs 2n+1, (entry, exit) per pass, 2n; cost_m matches tour_cost."""
    n = ends.n_passes
    assert np.array_equal(np.sort(tour.order), np.arange(n))
    assert tour.reversed.shape == (n,) and tour.reversed.dtype == bool
    nodes = tour.nodes()
    assert nodes[0] == 2 * n + 1 and nodes[-1] == 2 * n
    assert np.array_equal(nodes[1:-1:2] ^ 1, nodes[2:-1:2])
    assert tour.cost_m == pytest.approx(tour_cost(ends, tour.order, tour.reversed), rel=1e-12)


@pytest.mark.parametrize(("n", "seed"), [(1, 0), (2, 1), (3, 2), (4, 3), (5, 4), (6, 5), (6, 6), (6, 7)])
def test_matches_brute_force_on_small_instances(n: int, seed: int) -> None:
    """Random passes, n <= 6: the solver finds the optimum of all permutations x directions."""
    ends = random_passes(n, seed=seed, box_m=60.0, turn_radius_m=8.0)
    tour = solve_tour(ends, TourParams(seed=0, max_iterations=3000))
    _assert_valid(tour, ends)
    assert tour.cost_m == pytest.approx(_brute_force(ends), rel=1e-9)


def test_tour_cost_equals_sampled_path_length() -> None:
    """tour_cost = length of the sampled Dubins transitions (fine polyline) + the pass lengths."""
    ends = random_passes(5, seed=9)
    tour = solve_tour(ends, TourParams(max_iterations=200))
    nodes = tour.nodes()
    r = ends.turn_radius_m
    sampled = 0.0
    for u, v in zip(nodes[0::2], nodes[1::2]):
        q0 = ends.entry[u] + np.array([0.0, 0.0, math.pi])
        pts = dubins.sample(dubins.shortest_path(tuple(q0), tuple(ends.entry[v]), r), r / 200.0)
        sampled += float(np.hypot(*np.diff(pts[:, :2], axis=0).T).sum())
    want = sampled + float(ends.pass_length_m.sum())
    assert tour_cost(ends, tour.order, tour.reversed) == pytest.approx(want, rel=1e-4)


def test_same_seed_gives_the_same_tour(wide_field: PassEnds) -> None:
    """Stopped by the iteration cap, two runs with one seed give identical tours."""
    params = TourParams(seed=7, max_iterations=1500, time_limit_s=300.0)
    a, b = solve_tour(wide_field, params), solve_tour(wide_field, params)
    assert np.array_equal(a.order, b.order) and np.array_equal(a.reversed, b.reversed)
    assert a.cost_m == b.cost_m and a.iterations == b.iterations == 1500


def test_override_makes_the_tour_avoid_a_transition(wide_field: PassEnds) -> None:
    """A transition made very expensive (it crosses land) leaves the re-solved (warm-started) tour."""
    first = solve_tour(wide_field, TourParams(max_iterations=1000))
    nodes = first.nodes()
    u, v = int(nodes[4]), int(nodes[5])  # a transition the first tour uses
    o = Overrides.from_dict({(u, v): 1e5})
    second = solve_tour(wide_field, TourParams(max_iterations=1000), overrides=o, initial=first)
    _assert_valid(
        Tour(second.order, second.reversed, tour_cost(wide_field, second.order, second.reversed)), wide_field
    )
    used = {frozenset(p) for p in zip(second.nodes()[0::2].tolist(), second.nodes()[1::2].tolist())}
    assert frozenset((u, v)) not in used
    assert second.cost_m == pytest.approx(tour_cost(wide_field, second.order, second.reversed, o))
    assert second.cost_m < 1e5


def test_bulb_field_skips_passes_and_beats_the_snake(bulb_field: PassEnds) -> None:
    """Spacing 0.8 r: the tour beats the naive snake order and does not sail neighbours in sequence."""
    n = bulb_field.n_passes
    tour = solve_tour(bulb_field, TourParams(seed=1))
    _assert_valid(tour, bulb_field)
    snake = tour_cost(bulb_field, np.arange(n), np.arange(n) % 2 == 1)
    assert tour.cost_m < 0.95 * snake
    steps = np.abs(np.diff(tour.order))
    assert np.mean(steps >= 2) > 0.5


def test_warm_start_is_never_worse(wide_field: PassEnds) -> None:
    """Re-solving from a tour never returns a longer one."""
    n = wide_field.n_passes
    snake = Tour(np.arange(n), np.arange(n) % 2 == 1, 0.0)
    tour = solve_tour(wide_field, TourParams(max_iterations=0), initial=snake)
    assert tour.cost_m <= tour_cost(wide_field, snake.order, snake.reversed) + 1e-9


@pytest.mark.parametrize("n", [0, 1, 2])
def test_tiny_instances(n: int) -> None:
    """No pass, one pass and two passes give valid tours."""
    ends = parallel_passes(n, 30.0, 50.0, 10.0)
    tour = solve_tour(ends)
    if n:
        _assert_valid(tour, ends)
    else:
        assert tour.order.size == 0 and tour.cost_m == 0.0


def test_time_limit_stops_the_search() -> None:
    """A tiny time limit returns a valid tour after fewer kicks than the cap."""
    ends = parallel_passes(300, 8.0, 100.0, 10.0)
    tour = solve_tour(ends, TourParams(time_limit_s=1e-3, max_iterations=10**7))
    _assert_valid(tour, ends)
    assert tour.iterations < 10**7


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"time_limit_s": 0.0}, "time_limit_s > 0"),
        ({"max_iterations": -1}, "max_iterations"),
        ({"neighbours": 0}, "neighbours"),
        ({"seed": -3}, "seed"),
    ],
)
def test_params_check_themselves(kwargs: dict[str, object], message: str) -> None:
    """TourParams rejects out-of-range fields, naming them."""
    with pytest.raises(ValueError, match=message):
        TourParams(**kwargs)  # type: ignore[arg-type]


def test_tour_cost_rejects_a_non_permutation(wide_field: PassEnds) -> None:
    """tour_cost refuses an order that repeats a pass."""
    n = wide_field.n_passes
    with pytest.raises(ValueError, match="permutation"):
        tour_cost(wide_field, np.zeros(n, dtype=int), np.zeros(n, dtype=bool))
