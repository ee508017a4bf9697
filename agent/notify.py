"""sd_notify over the Unix datagram socket systemd gives a Type=notify service (no package needed).

systemd passes ``NOTIFY_SOCKET`` (a path, or ``@name`` for an abstract socket) and, with
``WatchdogSec=``, ``WATCHDOG_USEC`` (and ``WATCHDOG_PID``). Outside systemd both are unset and every
method is a cheap no-op, so the agent runs the same from a shell.

Protocol used by the agent: ``READY=1`` (with ``STATUS=``) once the autopilot link is up, ``STATUS=``
on changes, ``WATCHDOG=1`` at half the watchdog period **only from the healthy main loop** (so a hung
loop or a dead link gets the service restarted), ``STOPPING=1`` when shutting down.

References
----------
sd_notify(3), systemd.service(5) ``WatchdogSec=``; field notes section 4.1.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from collections.abc import Callable, Mapping

log = logging.getLogger(__name__)


def watchdog_period_s(environ: Mapping[str, str] | None = None) -> float | None:
    """Return how often to send WATCHDOG=1 (half of WATCHDOG_USEC), in seconds, or None if no watchdog
    is requested of this process."""
    env = os.environ if environ is None else environ
    usec, pid = env.get("WATCHDOG_USEC"), env.get("WATCHDOG_PID")
    try:
        if not usec or int(usec) <= 0 or (pid and int(pid) != os.getpid()):
            return None
        return int(usec) / 2e6
    except ValueError:
        log.warning("ignoring bad WATCHDOG_USEC=%r / WATCHDOG_PID=%r", usec, pid)
        return None


class Notifier:
    """Sends sd_notify messages; does nothing when ``NOTIFY_SOCKET`` is unset.

    Parameters
    ----------
    address
        The socket address (``NOTIFY_SOCKET``), ``@`` meaning the abstract namespace; None: disabled.
    watchdog_s
        Seconds between WATCHDOG=1 pings (half of WatchdogSec), or None for no watchdog.
    clock
        Monotonic clock in seconds (injectable for tests).
    """

    def __init__(
        self,
        address: str | None,
        watchdog_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.address = address or None
        self.watchdog_s = watchdog_s
        self._clock = clock
        self._last_ping: float | None = None
        self._socket: socket.socket | None = None

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Notifier:
        """Build from ``NOTIFY_SOCKET``, ``WATCHDOG_USEC`` and ``WATCHDOG_PID``."""
        env = os.environ if environ is None else environ
        return cls(env.get("NOTIFY_SOCKET"), watchdog_period_s(env))

    @property
    def enabled(self) -> bool:
        """True when running under a Type=notify service (NOTIFY_SOCKET set)."""
        return self.address is not None

    def send(self, *lines: str) -> bool:
        """Send one datagram of ``KEY=VALUE`` lines; False if disabled or the send failed (logged)."""
        if self.address is None:
            return False
        address = "\0" + self.address[1:] if self.address.startswith("@") else self.address
        try:
            if self._socket is None:
                self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
            self._socket.sendto("\n".join(lines).encode("utf-8"), address)
        except OSError as error:
            # Never fatal: a missed notification is better than a crashed agent (the watchdog decides).
            log.warning("sd_notify to %s failed: %s", self.address, error)
            return False
        return True

    def ready(self, status: str = "") -> bool:
        """READY=1 (plus STATUS= when given): the autopilot link is up."""
        return self.send("READY=1", *([f"STATUS={status}"] if status else []))

    def status(self, text: str) -> bool:
        """STATUS=text, shown by ``systemctl status``."""
        return self.send(f"STATUS={text}")

    def watchdog(self) -> bool:
        """Send WATCHDOG=1 if half the watchdog period has passed since the last ping.

        Call it on every iteration of the main loop, and only when the loop is healthy (the last
        autopilot heartbeat is fresh). Returns True if a ping was sent.
        """
        if self.watchdog_s is None or self.address is None:
            return False
        now = self._clock()
        if self._last_ping is not None and now - self._last_ping < self.watchdog_s:
            return False
        self._last_ping = now
        return self.send("WATCHDOG=1")

    def stopping(self, status: str = "") -> bool:
        """STOPPING=1: shutting down on request."""
        return self.send("STOPPING=1", *([f"STATUS={status}"] if status else []))

    def close(self) -> None:
        """Close the socket (idempotent)."""
        if self._socket is not None:
            self._socket.close()
            self._socket = None
