"""A third-party MAVLink client: MAVSDK 4.x (native binding, MissionRaw with HOME at seq 0) uploads,
downloads and starts a mission on the SITL. Skipped when ``mavsdk`` is not installed."""

from __future__ import annotations

import time

import pytest
import sitl_gcs as g
from conftest import HOME

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw

pytestmark = pytest.mark.hil
POINTS = [(40.0, 0.0), (40.0, 40.0), (0.0, 40.0)]


def raw_item(seq: int, lat: float, lon: float, frame: int, current: int) -> MissionItem:
    """A MissionRaw item for NAV_WAYPOINT (16) at lat/lon degrees."""
    return MissionItem(
        seq=seq,
        frame=frame,
        command=16,
        current=current,
        autocontinue=1,
        param1=0.0,
        param2=0.0,
        param3=0.0,
        param4=0.0,
        x=round(lat * 1e7),
        y=round(lon * 1e7),
        z=0.0,
        mission_type=0,
    )


def test_mavsdk_mission_raw_upload_download_start(make_sim) -> None:
    """MissionRaw upload (HOME at seq 0), download identical, Action.arm, start_mission: the SITL runs
    the mission to its end."""
    sim = make_sim(speedup=40.0)
    port = sim.boats[0].mavlink.rsplit(":", 1)[1]
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = sdk.first_autopilot(5.0)
        assert system is not None
        mission = MissionRaw(system)
        items = [raw_item(0, HOME.lat, HOME.lon, frame=0, current=1)]
        for east, north in POINTS:
            items.append(raw_item(len(items), *g.offset(HOME.lat, HOME.lon, east, north), frame=3, current=0))
        mission.upload_mission(items)
        assert sim.vehicle(1).mission.count(0) == len(items)
        back = mission.download_mission()
        assert [(b.seq, b.command, b.frame, b.x, b.y) for b in back[1:]] == [
            (i.seq, i.command, i.frame, i.x, i.y) for i in items[1:]
        ]
        Action(system).arm()
        mission.start_mission()
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            v = sim.vehicle(1)
            if v.nav.complete:
                break
            time.sleep(0.05)
        state = sim.state(1)
        assert state["mode"] == "AUTO" and state["armed"] and sim.vehicle(1).nav.complete
        assert state["mission_seq"] == len(POINTS)
        assert sim.vehicle(1).received.get("MISSION_ITEM_INT", 0) >= len(items)
    finally:
        sdk.destroy()
