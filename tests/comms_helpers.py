"""Shared helpers of the comms tests: free loopback ports, keys, assignments, a boat agent double.

The comms tests run the real agent (tests/real_agent.py). ``FakeAgent`` (an ``agent.comms.AgentLike``)
and ``start_boat_process`` (tests/agent/comms_boat.py) are no longer used by them; they stay only for
tests/agent/log_boat.py (the log server tests) and bench/bench_comms.py, which are not comms tests.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from common import assignment as am
from common import protocol as proto
from common import signing

REPO = Path(__file__).resolve().parents[1]
FLEET = "testfleet"
# A 200 m x 200 m box near Barcelona, lon/lat; routes below stay inside it.
BOX = [(2.0000, 41.0000), (2.0024, 41.0000), (2.0024, 41.0018), (2.0000, 41.0018)]
# Where the routes of ``make_assignment`` start: the home of the SITL boats (tests/real_agent.py).
START = (2.0002, 41.0002)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


def make_keys(d: Path) -> tuple[Any, Path]:
    """A shore key pair in ``d``; returns (private key, public key path)."""
    key = signing.generate()
    signing.save_private_key(key, d / "shore.key")
    signing.save_public_key(key.public_key(), d / "shore.pub")
    return key, d / "shore.pub"


def geofence_file(d: Path) -> Path:
    import json

    p = d / "fence.geojson"
    p.write_text(json.dumps({"type": "Polygon", "coordinates": [[*[list(c) for c in BOX], list(BOX[0])]]}))
    return p


def make_assignment(
    boat: str,
    version: int,
    *,
    fleet: str = FLEET,
    radius: float = 6.0,
    ttl_s: float = 600.0,
    route: list[tuple[float, float]] | None = None,
    issued_at: float | None = None,
) -> bytes:
    """Encoded valid ``Assignment`` JSON inside ``BOX``: a transit from ``START`` to two sweep passes
    joined by a turn (``route`` replaces the four pass points). The real agent sails it in ~6 s at
    SITL speed-up 30 (~3 s at 60)."""
    now = time.time() if issued_at is None else issued_at
    passes = route or [(2.0004, 41.0004), (2.0020, 41.0004), (2.0020, 41.0010), (2.0004, 41.0010)]
    route = [START, *passes]
    a = am.Assignment(
        am.SCHEMA,
        fleet,
        boat,
        version,
        now,
        now + ttl_s,
        10.0,
        radius,
        2.0,
        am.StartPose(route[0][0], route[0][1], 45.0),
        route,
        [
            am.RouteSegment("transit", 0, 1),
            am.RouteSegment("swath", 1, 2, 0),
            am.RouteSegment("turn", 2, 3),
            am.RouteSegment("swath", 3, 4, 1),
        ],
        [am.AssignedPass(0, 0, "sweep", route[1:3]), am.AssignedPass(1, 1, "sweep", route[3:5])],
        None,
    )
    return am.encode(a)


class FakeAgent:
    """The agent API comms needs (accept, command, snapshot, events), recording what it got."""

    def __init__(self, fleet: str = FLEET, boat: str = "boat1") -> None:
        self.fleet, self.boat = fleet, boat
        self.accepted: list[Any] = []
        self.commands: list[str] = []
        self._events: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self.mode = "idle"

    def accept(self, assignment: Any) -> proto.Ack:
        self.accepted.append(assignment)
        self.mode = "auto"
        self.raise_event("started", f"version {assignment.version}")
        return proto.Ack(fleet=self.fleet, boat=self.boat, version=assignment.version, accepted=True)

    def command(self, action: str) -> None:
        self.commands.append(action)
        self.mode = {"pause": "hold", "resume": "auto", "abort": "rtl"}[action]

    def snapshot(self) -> dict[str, Any]:
        return {
            "t": time.time(),
            "lat": 41.0005,
            "lon": 2.0005,
            "mode": self.mode,
            "speed_mps": 1.5,
            "passes_done": len(self.accepted),
            "passes_total": 2,
            "xte_m": 0.3,
            "turning_radius_m": 6.0,
            "sonar_fixes": 42,
        }

    def raise_event(self, kind: str, detail: str = "") -> None:
        with self._lock:
            self._events.append({"kind": kind, "detail": detail, "t": time.time()})

    def events(self) -> list[dict[str, Any]]:
        with self._lock:
            out, self._events = self._events, []
        return out


def wait_for(pred: Any, timeout: float = 5.0, step: float = 0.02) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def start_boat_process(
    boat: str,
    connect: str,
    pub: Path,
    state: Path,
    *,
    lease_ms: int = 3000,
    fleet: str = FLEET,
    tls: tuple[str, str, str] | None = None,
    min_radius: float = 0.0,
) -> subprocess.Popen[str]:
    """Run ``tests/agent/comms_boat.py`` (BoatComms + FakeAgent) as a real process."""
    cmd = [
        sys.executable,
        "-m",
        "tests.agent.comms_boat",
        "--fleet",
        fleet,
        "--boat",
        boat,
        "--connect",
        connect,
        "--key",
        str(pub),
        "--state",
        str(state),
        "--lease-ms",
        str(lease_ms),
    ]
    if tls:
        cmd += ["--tls", ",".join(tls)]
    if min_radius:
        cmd += ["--min-radius", str(min_radius)]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen[str], timeout: float = 5.0) -> int:
    """SIGTERM, wait; SIGKILL if it hangs. Returns the exit code (negative = killed by a signal)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return int(proc.returncode)
