"""The boat's Zenoh link (agent.comms.BoatComms) against a real shore router on loopback.

The agent is ``tests.comms_helpers.FakeAgent``, a stand-in for ``agent.runner.Agent`` until it lands.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from agent.comms import BoatComms, CommsConfig, Outbox
from common import protocol as proto
from common import signing
from shore.fleet_comms import ShoreComms
from tests.comms_helpers import (
    FLEET,
    FakeAgent,
    endpoint,
    geofence_file,
    make_assignment,
    make_keys,
    start_boat_process,
    stop,
    wait_for,
)

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def link(tmp_path: Path) -> Iterator[dict[str, Any]]:
    """A shore router and boat1 (BoatComms + FakeAgent, geofence BOX, radius 5 m), connected."""
    key, pub = make_keys(tmp_path)
    ep = endpoint()
    shore = ShoreComms(FLEET, private_key=key, listen=[ep], lease_ms=2000)
    agent = FakeAgent()
    cfg = CommsConfig(
        fleet=FLEET,
        boat="boat1",
        shore_public_key=str(pub),
        state_dir=str(tmp_path / "boat"),
        connect=[ep],
        geofence=str(geofence_file(tmp_path)),
        min_turning_radius_m=5.0,
        telemetry_hz=10.0,
        lease_ms=2000,
    )
    comms = BoatComms(cfg, agent)
    comms.start()
    assert wait_for(
        lambda: comms.online and shore.boats.get("boat1") is not None and shore.boats["boat1"].alive, 5.0
    )
    try:
        yield {
            "shore": shore,
            "agent": agent,
            "comms": comms,
            "key": key,
            "ep": ep,
            "pub": pub,
            "tmp": tmp_path,
        }
    finally:
        comms.close()
        shore.close()


def _ack_for(shore: ShoreComms, version: int, timeout: float = 3.0) -> proto.Ack:
    assert wait_for(lambda: (a := shore.boats["boat1"].ack) is not None and a.version == version, timeout), (
        f"no ack for version {version}: {shore.boats['boat1'].ack}"
    )
    ack = shore.boats["boat1"].ack
    assert ack is not None
    return ack


def test_valid_assignment_accepted_and_acked(link: dict[str, Any]) -> None:
    """A signed, current assignment reaches Agent.accept and is acked accepted; telemetry flows."""
    shore, agent = link["shore"], link["agent"]
    [res] = shore.assign({"boat1": (10, make_assignment("boat1", 10))}, timeout_s=5)
    assert res.accepted is True, res
    assert [a.version for a in agent.accepted] == [10]
    assert wait_for(lambda: (t := shore.boats["boat1"].telemetry) is not None and t.mode == "auto")
    tm = shore.boats["boat1"].telemetry
    assert tm is not None and tm.sonar_fixes == 42 and tm.link.online
    assert wait_for(lambda: any(e.kind == "started" for e in shore.boats["boat1"].events))


def _bad_cases(key: Any) -> list[tuple[str, bytes, str]]:
    other = signing.generate()
    outside = [(2.0004, 41.0004), (2.0100, 41.0004), (2.0100, 41.0010), (2.0004, 41.0010)]
    return [
        ("forged", signing.sign(other, make_assignment("boat1", 30)), "bad signature"),
        (
            "tampered",
            json.dumps(
                {
                    **json.loads(signing.sign(key, make_assignment("boat1", 31))),
                    "payload": make_assignment("boat1", 32).decode(),
                }
            ).encode(),
            "bad signature",
        ),
        ("replayed", signing.sign(key, make_assignment("boat1", 5)), "replay"),
        ("other fleet", signing.sign(key, make_assignment("boat1", 33, fleet="otherfleet")), "foreign fleet"),
        ("other boat", signing.sign(key, make_assignment("boat2", 34)), "foreign boat"),
        ("malformed", signing.sign(key, b'{"fleet":"testfleet","boat":"boat1"}'), "malformed"),
        (
            "bad schema",
            signing.sign(key, make_assignment("boat1", 35).replace(b'"schema":1', b'"schema":9')),
            "malformed",
        ),
        (
            "expired",
            signing.sign(key, make_assignment("boat1", 36, issued_at=time.time() - 100, ttl_s=50)),
            "expired",
        ),
        ("outside fence", signing.sign(key, make_assignment("boat1", 37, route=outside)), "geofence"),
        ("tight radius", signing.sign(key, make_assignment("boat1", 38, radius=3.0)), "turning radius"),
        ("not an envelope", b"\x00garbage", "bad signature: malformed"),
    ]


def test_bad_assignments_rejected_with_reason_boat_carries_on(link: dict[str, Any]) -> None:
    """Forged, tampered, replayed, foreign, malformed, expired, out-of-fence and too-tight assignments are
    each acked rejected with the right reason; the running assignment and telemetry go on."""
    shore, agent, key = link["shore"], link["agent"], link["key"]
    assert shore.assign({"boat1": (20, make_assignment("boat1", 20))}, timeout_s=5)[0].accepted
    pub = shore._publisher("boat1", "assignment")
    for name, env, reason in _bad_cases(key):
        shore.boats["boat1"].ack = None
        pub.put(env)
        assert wait_for(lambda: shore.boats["boat1"].ack is not None, 3.0), name
        ack = shore.boats["boat1"].ack
        assert ack is not None and ack.accepted is False, name
        assert ack.reason.startswith(reason), (name, ack.reason)
        count = shore.boats["boat1"].telemetry_count
        assert wait_for(lambda: shore.boats["boat1"].telemetry_count > count, 2.0), (
            f"telemetry stopped after {name}"
        )
    assert [a.version for a in agent.accepted] == [20]
    assert link["comms"]._state.version == 20
    # and a newer valid one is still taken
    assert shore.assign({"boat1": (40, make_assignment("boat1", 40))}, timeout_s=5)[0].accepted


def test_duplicate_of_running_assignment_is_reacked(link: dict[str, Any]) -> None:
    """The same signed assignment again (a resend) is not run twice, and the boat re-sends its ack."""
    shore, agent = link["shore"], link["agent"]
    env = shore.publish_assignment("boat1", make_assignment("boat1", 50))
    assert _ack_for(shore, 50).accepted
    shore.boats["boat1"].ack = None
    shore._publisher("boat1", "assignment").put(env)
    assert _ack_for(shore, 50).accepted
    assert len(agent.accepted) == 1


def test_commands_signed_and_replay_refused(link: dict[str, Any]) -> None:
    """A signed pause reaches Agent.command; the same command replayed is refused (an event says why)."""
    shore, agent = link["shore"], link["agent"]
    cmd = shore.command("boat1", "pause")
    assert wait_for(lambda: agent.commands == ["pause"])
    shore._publisher("boat1", "command").put(signing.sign(link["key"], proto.encode(cmd)))
    assert wait_for(
        lambda: any(e.kind == "rejected" and "replay" in e.detail for e in shore.boats["boat1"].events)
    )
    forged = signing.sign(
        signing.generate(),
        proto.encode(
            proto.Command(
                fleet=FLEET,
                boat="boat1",
                action="abort",
                seq=time.time_ns(),
                issued_at=time.time(),
                expires_at=time.time() + 30,
            )
        ),
    )
    shore._publisher("boat1", "command").put(forged)
    assert wait_for(lambda: any("bad signature" in e.detail for e in shore.boats["boat1"].events))
    assert agent.commands == ["pause"]


def test_late_boat_fetches_current_assignment(tmp_path: Path) -> None:
    """A boat that starts after the shore published its assignment gets it from the shore queryable."""
    key, pub = make_keys(tmp_path)
    ep = endpoint()
    with ShoreComms(FLEET, private_key=key, listen=[ep]) as shore:
        shore.publish_assignment("boat1", make_assignment("boat1", 7))  # nobody listening yet
        agent = FakeAgent()
        comms = BoatComms(
            CommsConfig(
                fleet=FLEET,
                boat="boat1",
                shore_public_key=str(pub),
                state_dir=str(tmp_path / "b"),
                connect=[ep],
            ),
            agent,
        )
        comms.start()
        try:
            assert wait_for(lambda: [a.version for a in agent.accepted] == [7], 5.0)
            assert _ack_for(shore, 7).accepted
        finally:
            comms.close()


def test_offline_start_events_kept_on_disk_and_sent_on_reconnect(tmp_path: Path) -> None:
    """With no shore at start the boat keeps working; events raised offline are queued on disk and
    delivered, with the boat's state and current assignment fetch, once the shore appears."""
    key, pub = make_keys(tmp_path)
    ep = endpoint()
    agent = FakeAgent()
    state = tmp_path / "b"
    comms = BoatComms(
        CommsConfig(
            fleet=FLEET,
            boat="boat1",
            shore_public_key=str(pub),
            state_dir=str(state),
            connect=[ep],
            telemetry_hz=10.0,
        ),
        agent,
    )
    comms.start()
    try:
        agent.raise_event("pass_done", "pass 1")
        agent.raise_event("fault", "sonar timeout")
        assert wait_for(lambda: len(comms.outbox) == 2, 3.0)
        assert len((state / "outbox.jsonl").read_text().splitlines()) == 2
        assert not comms.online
        with ShoreComms(FLEET, private_key=key, listen=[ep]) as shore:
            shore.publish_assignment("boat1", make_assignment("boat1", 3))
            assert wait_for(
                lambda: len(shore.boats.get("boat1", None) and shore.boats["boat1"].events or []) >= 2, 8.0
            )
            assert [e.kind for e in shore.boats["boat1"].events][:2] == ["pass_done", "fault"]
            assert wait_for(lambda: len(comms.outbox) == 0)
            assert wait_for(lambda: [a.version for a in agent.accepted] == [3], 5.0)
    finally:
        comms.close()


def test_outbox_bounded_and_persistent(tmp_path: Path) -> None:
    """The offline event queue keeps the newest `limit` items and survives a restart."""
    box = Outbox(tmp_path / "o.jsonl", 3)
    box.push([b"1", b"2", b"3", b"4", b"5"])
    assert box.peek() == [b"3", b"4", b"5"] and box.dropped == 2
    again = Outbox(tmp_path / "o.jsonl", 3)
    assert again.peek() == [b"3", b"4", b"5"]


def test_shore_restart_learns_fleet_state(tmp_path: Path) -> None:
    """A new shore process (session) learns each boat's telemetry and last ack back from the boat."""
    key, pub = make_keys(tmp_path)
    ep = endpoint()
    agent = FakeAgent()
    comms = BoatComms(
        CommsConfig(
            fleet=FLEET, boat="boat1", shore_public_key=str(pub), state_dir=str(tmp_path / "b"), connect=[ep]
        ),
        agent,
    )
    comms.start()
    try:
        with ShoreComms(FLEET, private_key=key, listen=[ep]) as shore:
            assert shore.assign({"boat1": (9, make_assignment("boat1", 9))}, timeout_s=8)[0].accepted
        # shore gone: the boat carries on
        time.sleep(0.5)
        with ShoreComms(FLEET, private_key=None, listen=[ep]) as shore2:
            assert wait_for(
                lambda: (
                    (b := shore2.boats.get("boat1")) is not None
                    and b.ack is not None
                    and b.telemetry is not None
                ),
                5.0,
            )
            st = shore2.boats["boat1"]
            assert st.ack is not None and st.ack.version == 9 and st.ack.accepted
            assert st.telemetry is not None and st.telemetry.mode == "auto"
    finally:
        comms.close()


def test_killed_boat_seen_gone_within_5s(tmp_path: Path) -> None:
    """A boat process killed with SIGKILL loses its liveliness token at the shore within 5 s."""
    key, pub = make_keys(tmp_path)
    ep = endpoint()
    with ShoreComms(FLEET, private_key=key, listen=[ep], lease_ms=2000) as shore:
        proc = start_boat_process("boat1", ep, pub, tmp_path / "b", lease_ms=2000)
        try:
            assert shore.wait(lambda b: "boat1" in b and b["boat1"].alive, 15.0), proc.stderr
            os.kill(proc.pid, signal.SIGKILL)
            t0 = time.monotonic()
            assert shore.wait(lambda b: not b["boat1"].alive, 5.0)
            assert time.monotonic() - t0 < 5.0
        finally:
            stop(proc)


def test_frozen_boat_seen_gone_within_lease(tmp_path: Path) -> None:
    """A SIGSTOP'd boat (no FIN, like a radio partition) is seen gone after about one lease (2 s)."""
    key, pub = make_keys(tmp_path)
    ep = endpoint()
    with ShoreComms(FLEET, private_key=key, listen=[ep], lease_ms=2000) as shore:
        proc = start_boat_process("boat1", ep, pub, tmp_path / "b", lease_ms=2000)
        try:
            assert shore.wait(lambda b: "boat1" in b and b["boat1"].alive, 15.0)
            os.kill(proc.pid, signal.SIGSTOP)
            t0 = time.monotonic()
            assert shore.wait(lambda b: not b["boat1"].alive, 4.5)
            gone = time.monotonic() - t0
            assert gone < 4.5, gone
        finally:
            os.kill(proc.pid, signal.SIGCONT)
            stop(proc)


def test_sigterm_exits_cleanly(tmp_path: Path) -> None:
    """SIGTERM closes the boat's session in finally: the process exits 0 without hanging."""
    key, pub = make_keys(tmp_path)
    ep = endpoint()
    with ShoreComms(FLEET, private_key=key, listen=[ep]) as shore:
        proc = start_boat_process("boat1", ep, pub, tmp_path / "b")
        assert shore.wait(lambda b: "boat1" in b and b["boat1"].alive, 15.0)
        proc.terminate()
        assert proc.wait(5.0) == 0
