"""A boat process for the comms tests: BoatComms around the FakeAgent, SIGTERM closes the session."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from types import FrameType

from agent.comms import BoatComms, CommsConfig
from common.zenoh_config import TlsOptions
from tests.comms_helpers import FakeAgent


def _term(_s: int, _f: FrameType | None) -> None:
    raise KeyboardInterrupt


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--fleet", required=True)
    p.add_argument("--boat", required=True)
    p.add_argument("--connect", required=True)
    p.add_argument("--key", required=True)
    p.add_argument("--state", required=True)
    p.add_argument("--lease-ms", type=int, default=3000)
    p.add_argument("--tls", default=None, help="ca,cert,key")
    p.add_argument("--min-radius", type=float, default=0.0)
    a = p.parse_args()
    signal.signal(signal.SIGTERM, _term)
    tls = TlsOptions(*a.tls.split(",")) if a.tls else None
    cfg = CommsConfig(
        fleet=a.fleet,
        boat=a.boat,
        shore_public_key=a.key,
        state_dir=a.state,
        connect=[a.connect],
        lease_ms=a.lease_ms,
        tls=tls,
        telemetry_hz=5.0,
        min_turning_radius_m=a.min_radius,
    )
    agent = FakeAgent(a.fleet, a.boat)
    comms = BoatComms(cfg, agent)
    comms.start()
    print("STARTED", flush=True)
    said = False
    try:
        while True:
            if comms.online and not said:
                print("ONLINE", flush=True)
                said = True
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        comms.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
