"""A depth sounder on a pty: NMEA 0183 $SDDBT/$SDDPT from the depth under the boat, with faults."""

from __future__ import annotations

import logging
import random
from collections.abc import Callable

from . import nmea
from .bathymetry import Bathymetry
from .faults import SonarMode
from .guidance import Point
from .link import PtyTransport

log = logging.getLogger(__name__)

MAX_RATE_HZ = 10.0


class Sonar:
    """One sounder writing to its own pty.

    Parameters
    ----------
    bathymetry
        The lake bed.
    position
        Returns the boat's true (east, north) metres from the bathymetry origin.
    rate_hz
        Pings per simulated second, in (0, 10].
    draft_m
        Transducer depth below the waterline, metres: DBT reports depth - draft, DPT reports that with
        offset +draft.
    rng
        Random source for the faults.
    now_s
        Current simulated time, seconds.
    """

    def __init__(
        self,
        bathymetry: Bathymetry,
        position: Callable[[], Point],
        rate_hz: float,
        draft_m: float,
        rng: random.Random,
        now_s: float,
    ) -> None:
        if not 0 < rate_hz <= MAX_RATE_HZ:
            raise ValueError(f"Expected sonar rate in (0, {MAX_RATE_HZ}] Hz, got {rate_hz!r}.")
        if draft_m < 0:
            raise ValueError(f"Expected sonar draft >= 0 m, got {draft_m!r}.")
        self._bathymetry = bathymetry
        self._position = position
        self._period = 1.0 / rate_hz
        self.draft_m = draft_m
        self._rng = rng
        self._next = now_s
        self._pty = PtyTransport()
        self.path = self._pty.path
        self.mode: SonarMode = "ok"
        self.fraction = 1.0
        self.pings = 0
        self.faulty_pings = 0

    def set_fault(self, mode: SonarMode, fraction: float = 1.0) -> None:
        """Misbehave in ``mode`` on a ``fraction`` of pings (``ok`` restores normal output)."""
        self.mode, self.fraction = mode, fraction

    def lines(self, depth_m: float) -> list[bytes]:
        """Return what one ping writes for a water depth of ``depth_m``, faults applied."""
        below = depth_m - self.draft_m
        good = [nmea.dbt(below), nmea.dpt(below, self.draft_m)]
        if self.mode == "ok" or self._rng.random() >= self.fraction:
            return [line.encode("ascii") for line in good]
        self.faulty_pings += 1
        if self.mode == "silence":
            return []
        if self.mode == "bad-checksum":
            out = []
            for line in good:
                body, _, tail = line.rpartition("*")
                wrong = (int(tail[:2], 16) ^ self._rng.randrange(1, 256)) & 0xFF
                out.append(f"{body}*{wrong:02X}\r\n".encode("ascii"))
            return out
        if self.mode == "truncated":
            return [
                line[: self._rng.randrange(3, line.index("*"))].encode("ascii") + b"\r\n" for line in good
            ]
        if self.mode == "garbage":
            return [bytes(self._rng.randrange(256) for _ in range(self._rng.randrange(8, 64)))]
        return [nmea.mtw(14.0 + self._rng.random()).encode("ascii")]  # "unused": a sentence we do not read

    def update(self, now_s: float) -> None:
        """Write the pings due by ``now_s``."""
        while self._next <= now_s:
            self._next += self._period
            east, north = self._position()
            data = b"".join(self.lines(self._bathymetry.depth(east, north)))
            self.pings += 1
            if data and not self._pty.write(data):
                log.debug("sonar %s: nobody reading, ping dropped", self.path)
            self._pty.read()  # discard anything written to the sounder (it has no input)

    def close(self) -> None:
        """Close the pty."""
        self._pty.close()
