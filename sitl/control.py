"""Runtime control of a SITL subprocess: one JSON object per line on stdin, one reply line on stdout.

Requests::

    {"cmd": "fault", "spec": "2:steering=2.0"}    schedule a fault (grammar of sitl.faults)
    {"cmd": "state"}                              truth and autopilot state of every boat
    {"cmd": "state", "boat": 2}                   ... of one boat
    {"cmd": "stop"}                               stop the simulator (like SIGTERM)

Replies are ``{"ok": true, ...}`` or ``{"ok": false, "error": "..."}``.
"""

from __future__ import annotations

import json
import logging
import threading
from typing import Any, TextIO

from .exceptions import SpecError
from .simulator import Simulator

log = logging.getLogger(__name__)


def handle_request(sim: Simulator, line: str) -> dict[str, Any]:
    """Execute one request line and return the reply (never raises for bad requests)."""
    try:
        request = json.loads(line)
        if not isinstance(request, dict):
            raise TypeError("expected a JSON object")
        cmd = request.get("cmd")
        if cmd == "fault":
            sim.inject(str(request["spec"]))
            return {"ok": True}
        if cmd == "state":
            boats = [int(request["boat"])] if "boat" in request else range(1, len(sim.boats) + 1)
            return {"ok": True, "boats": [sim.state(b) for b in boats]}
        if cmd == "stop":
            sim.request_stop()
            return {"ok": True}
        return {"ok": False, "error": f"unknown cmd {cmd!r}; expected fault, state or stop"}
    except (SpecError, ValueError, KeyError, IndexError, TypeError) as error:
        return {"ok": False, "error": f"{type(error).__name__}: {error}"}


def serve(sim: Simulator, stream_in: TextIO, stream_out: TextIO) -> threading.Thread:
    """Answer requests from ``stream_in`` on a daemon thread until EOF; returns the thread."""

    def loop() -> None:
        for line in stream_in:
            if not line.strip():
                continue
            reply = handle_request(sim, line)
            try:
                stream_out.write(json.dumps(reply) + "\n")
                stream_out.flush()
            except (OSError, ValueError) as error:
                log.warning("control reply lost: %s", error)
                return

    thread = threading.Thread(target=loop, name="sitl-control", daemon=True)
    thread.start()
    return thread
