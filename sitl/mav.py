"""The MAVLink 2 ArduPilot dialect (loaded with MAVLINK20 set, so ``mission_type`` exists) and typed
MAV_RESULT codes (pymavlink itself is untyped)."""

from __future__ import annotations

import os
from typing import Final

# Must precede the pymavlink import: without it pymavlink loads MAVLink 1 and drops mission_type.
os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["Result", "mavlink"]


class Result:
    """MAV_RESULT values as plain ints."""

    ACCEPTED: Final[int] = int(mavlink.MAV_RESULT_ACCEPTED)
    DENIED: Final[int] = int(mavlink.MAV_RESULT_DENIED)
    FAILED: Final[int] = int(mavlink.MAV_RESULT_FAILED)
    UNSUPPORTED: Final[int] = int(mavlink.MAV_RESULT_UNSUPPORTED)
