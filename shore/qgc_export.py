"""Export a plan as QGroundControl ``.plan`` files (one per boat) and a KML of all routes.

The ``.plan`` layout follows QGroundControl's documented Plan File Format (dev guide,
``file_formats/plan``): ``fileType "Plan"``, ``version 1``, a ``mission`` (version 2) of
``SimpleItem`` waypoints (``MAV_CMD_NAV_WAYPOINT`` 16, frame 3 = global, relative altitude,
``params[4:6]`` = lat, lon), ``firmwareType`` 3 (ArduPilot) and ``vehicleType`` 10
(``MAV_TYPE_SURFACE_BOAT``), and a ``geoFence`` (version 2) inclusion polygon in lat/lon.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

from .plan_file import BoatRoute

MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_SURFACE_BOAT = 10


def _item(seq: int, lon: float, lat: float) -> dict[str, Any]:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": 0,
        "AltitudeMode": 1,
        "autoContinue": True,
        "command": MAV_CMD_NAV_WAYPOINT,
        "doJumpId": seq,
        "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
        "params": [0, 0, 0, None, round(lat, 8), round(lon, 8), 0],
        "type": "SimpleItem",
    }


def qgc_plan(
    br: BoatRoute, speed_mps: float, fence: Sequence[Sequence[tuple[float, float]]] = ()
) -> dict[str, Any]:
    """The QGC ``.plan`` document of one boat (route vertices as waypoints, fence polygons)."""
    home = br.route[0]
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "Flotilla",
        "mission": {
            "version": 2,
            "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA,
            "vehicleType": MAV_TYPE_SURFACE_BOAT,
            "globalPlanAltitudeMode": 1,
            "cruiseSpeed": speed_mps,
            "hoverSpeed": speed_mps,
            "plannedHomePosition": [round(home[1], 8), round(home[0], 8), 0],
            "items": [_item(i + 1, lon, lat) for i, (lon, lat) in enumerate(br.route[1:])],
        },
        "geoFence": {
            "version": 2,
            "circles": [],
            "polygons": [
                {
                    "inclusion": True,
                    "version": 1,
                    "polygon": [[round(la, 8), round(lo, 8)] for lo, la in ring],
                }
                for ring in fence
            ],
        },
        "rallyPoints": {"version": 2, "points": []},
    }


def kml(routes: Sequence[BoatRoute], name: str = "Flotilla plan") -> str:
    """A KML document with one LineString Placemark per boat (lon,lat,0)."""
    colours = ["ff0000ff", "ff00ff00", "ffff0000", "ff00ffff", "ffff00ff", "ffffff00"]
    marks = []
    for i, br in enumerate(routes):
        coords = " ".join(f"{lon:.8f},{lat:.8f},0" for lon, lat in br.route)
        marks.append(
            f"<Placemark><name>{escape(br.boat)}</name><Style><LineStyle><color>{colours[i % len(colours)]}"
            f"</color><width>2</width></LineStyle></Style><LineString><tessellate>1</tessellate>"
            f"<coordinates>{coords}</coordinates></LineString></Placemark>"
        )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        f"<name>{escape(name)}</name>{''.join(marks)}</Document></kml>\n"
    )


def area_fence(plan_path: str | Path) -> list[list[tuple[float, float]]]:
    """Exterior rings of the plan's route envelope: a fallback fence when none is given."""
    from shapely.geometry import MultiPoint

    from .plan_file import read_plan

    pts = [p for br in read_plan(plan_path).routes for p in br.route]
    hull = MultiPoint(pts).convex_hull.buffer(0.0002)
    return [[(float(x), float(y)) for x, y in hull.exterior.coords[:-1]]]


__all__ = ["area_fence", "kml", "qgc_plan"]
