"""--link-baud pacing: a mission upload takes as long as the line rate says, in both directions."""

from __future__ import annotations

import time

import pytest
import sitl_gcs as g
from conftest import HOME, client_device

mavlink = g.mavlink
pytestmark = pytest.mark.hil
N_ITEMS = 60


def timed_upload(sim) -> tuple[float, int]:
    """Upload N_ITEMS waypoints; return (wall seconds, bytes the vehicle received meanwhile)."""
    m = g.connect(client_device(sim))
    items = g.mission(HOME.lat, HOME.lon, [(2.0 * i, 0.0) for i in range(1, N_ITEMS)])
    rx0 = sim.vehicle(1).link.bytes_received
    start = time.monotonic()
    result, requests = g.upload(m, items, timeout_s=30)
    elapsed = time.monotonic() - start
    rx = sim.vehicle(1).link.bytes_received - rx0
    m.close()
    assert result == mavlink.MAV_MISSION_ACCEPTED
    assert max(requests.values()) == 1  # pacing must not cause spurious re-requests
    return elapsed, rx


@pytest.mark.parametrize("kind", ["udpin", "pty"])
def test_link_baud_slows_upload(make_sim, kind: str) -> None:
    """At 19200 baud each item round trip costs its request and item bytes at 1920 B/s: the upload
    takes at least that long and many times longer than unpaced."""
    fast, _ = timed_upload(make_sim(kind))
    slow, rx = timed_upload(make_sim(kind, link_baud=19200))
    request_bytes = N_ITEMS * 22  # a MISSION_REQUEST_INT frame (MAVLink 2, trailing zeros trimmed)
    line_time = (rx + request_bytes) / 1920.0
    assert slow >= 0.9 * line_time
    assert slow > 5 * fast
    assert slow < 3 * line_time + 1.0
