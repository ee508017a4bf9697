"""Test instances for the tour solver: parallel boustrophedon passes in a rectangle."""

from __future__ import annotations

import math

import numpy as np

from common.costs import PassEnds


def parallel_passes(
    n: int,
    spacing_m: float,
    length_m: float,
    turn_radius_m: float,
    depot: tuple[float, float, float] | None = None,
    jitter_m: float = 0.0,
    seed: int = 0,
) -> PassEnds:
    """``n`` parallel passes along +y, ``spacing_m`` apart in x, all defined start (y = 0) to end.

    Parameters
    ----------
    n
        Number of passes.
    spacing_m
        Distance between neighbouring passes (the sonar footprint s), metres.
    length_m
        Length of every pass, metres.
    turn_radius_m
        Minimum turning radius r, metres.
    depot
        Boat start pose; default 3 r below the first pass, heading +y.
    jitter_m
        Uniform random shift of every pass end along the pass (ragged field edges), metres.
    seed
        Seed of the jitter.
    """
    rng = np.random.default_rng(seed)
    x = np.arange(n) * spacing_m
    y0 = rng.uniform(-jitter_m, jitter_m, n) if jitter_m else np.zeros(n)
    y1 = length_m + (rng.uniform(-jitter_m, jitter_m, n) if jitter_m else np.zeros(n))
    starts, ends = np.column_stack([x, y0]), np.column_stack([x, y1])
    heading = np.full(n, math.pi / 2)
    home = depot if depot is not None else (0.0, -3.0 * turn_radius_m, math.pi / 2)
    return PassEnds.build(starts, ends, heading, heading, y1 - y0, home, turn_radius_m)


def random_passes(n: int, seed: int, box_m: float = 100.0, turn_radius_m: float = 10.0) -> PassEnds:
    """``n`` straight passes with random end points in a ``box_m`` square; depot at a random pose."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(0.0, box_m, (n, 2))
    ends = rng.uniform(0.0, box_m, (n, 2))
    depot = (*rng.uniform(0.0, box_m, 2), rng.uniform(-math.pi, math.pi))
    return PassEnds.build(starts, ends, None, None, None, depot, turn_radius_m)
