"""Simulated time running ``speedup`` times faster than the wall clock."""

from __future__ import annotations

import time
from collections.abc import Callable


class SimClock:
    """Simulation time derived from a monotonic wall clock.

    Everything the simulated vehicle does (physics, telemetry rates, the sonar, fault times) runs on
    this clock. Link-level behaviour (baud pacing, mission re-request timers) stays on the wall clock,
    because the peer's own timeouts are in wall time.

    Parameters
    ----------
    speedup
        Simulated seconds per wall second, > 0. Default 1 (real time).
    wall
        Monotonic wall clock in seconds; injectable for tests.
    epoch_unix_s
        UNIX time, in seconds, that corresponds to simulation time 0 (the GPS time base).
        Default: the wall time of construction.
    """

    def __init__(
        self,
        speedup: float = 1.0,
        wall: Callable[[], float] = time.monotonic,
        epoch_unix_s: float | None = None,
    ) -> None:
        if not speedup > 0:
            raise ValueError(f"Expected speedup > 0, got {speedup!r}.")
        self.speedup = float(speedup)
        self._wall = wall
        self._t0 = wall()
        self.epoch_unix_s = time.time() if epoch_unix_s is None else float(epoch_unix_s)

    def wall(self) -> float:
        """Return the monotonic wall time in seconds."""
        return self._wall()

    def now(self) -> float:
        """Return the simulation time in seconds since the clock started."""
        return (self._wall() - self._t0) * self.speedup

    def unix_time(self, sim_s: float) -> float:
        """Return the simulated UNIX (GPS) time, in seconds, at simulation time ``sim_s``."""
        return self.epoch_unix_s + sim_s

    def to_wall(self, sim_s: float) -> float:
        """Return how many wall seconds ``sim_s`` simulated seconds take."""
        return sim_s / self.speedup
