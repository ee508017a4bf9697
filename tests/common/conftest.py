"""Shared fixtures of the common tests."""

from __future__ import annotations

import pytest

from common.costs import PassEnds
from tests.common.instances import parallel_passes


@pytest.fixture
def bulb_field() -> PassEnds:
    """20 parallel passes 100 m long, spacing s = 0.8 r (r = 10 m): adjacent passes need a bulb turn."""
    return parallel_passes(20, spacing_m=8.0, length_m=100.0, turn_radius_m=10.0)


@pytest.fixture
def wide_field() -> PassEnds:
    """30 parallel passes 80 m long, spacing s = 2.5 r (r = 10 m), ragged ends (jitter 10 m)."""
    return parallel_passes(30, spacing_m=25.0, length_m=80.0, turn_radius_m=10.0, jitter_m=10.0, seed=3)
