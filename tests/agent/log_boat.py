"""A boat process for the log tests: BoatComms (FakeAgent) serving a log dir; optional writer thread.

``--grow-lines N`` appends N sonar rows (every ``--grow-period`` s) to today's file, each written in
two halves so a torn last line is often on disk while the shore reads.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from pathlib import Path
from types import FrameType

from agent.comms import BoatComms, CommsConfig
from agent.log_server import LogServer
from tests.comms_helpers import FakeAgent


def _term(_s: int, _f: FrameType | None) -> None:
    raise KeyboardInterrupt


def _grow(path: Path, n: int, period: float) -> None:
    with path.open("ab") as f:
        for i in range(n):
            row = (
                f"2026-05-09T07:00:{i % 60:02d}.000Z,41.0000100,2.0000200,{5 + i % 7}.250,DPT,{i}\n".encode()
            )
            f.write(row[:20])
            f.flush()
            time.sleep(period / 2)
            f.write(row[20:])
            f.flush()
            time.sleep(period / 2)
    print("GROWN", flush=True)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--fleet", required=True)
    p.add_argument("--boat", required=True)
    p.add_argument("--connect", required=True)
    p.add_argument("--key", required=True)
    p.add_argument("--state", required=True)
    p.add_argument("--log-dir", required=True)
    p.add_argument("--grow-file", default=None)
    p.add_argument("--grow-lines", type=int, default=0)
    p.add_argument("--grow-period", type=float, default=0.01)
    a = p.parse_args()
    signal.signal(signal.SIGTERM, _term)
    cfg = CommsConfig(
        fleet=a.fleet,
        boat=a.boat,
        shore_public_key=a.key,
        state_dir=a.state,
        connect=[a.connect],
        lease_ms=3000,
    )
    server = LogServer(a.log_dir, a.fleet, a.boat)
    comms = BoatComms(cfg, FakeAgent(a.fleet, a.boat), services=[server.declare])
    comms.start()
    print("STARTED", flush=True)
    if a.grow_lines:
        path = Path(a.log_dir) / (a.grow_file or "sonar-20260509.csv")
        threading.Thread(target=_grow, args=(path, a.grow_lines, a.grow_period), daemon=True).start()
    try:
        while True:
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        comms.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
