"""MAVLink byte links: UDP (udpin), TCP server and pty endpoints, with baud pacing, a bounded transmit
queue, byte corruption and drop-out.

Endpoint grammar (pure, see ``parse_endpoint``)::

    udpin:HOST:PORT    the SITL binds HOST:PORT and answers the address of the latest datagram
    tcp:HOST:PORT      the SITL listens; the newest client replaces the previous one (ArduPilot's 5760)
    pty                a new pseudo-terminal; the agent opens its slave path with pyserial

Pacing models an 8N1 serial line or telemetry radio of N baud: each packet occupies the line for
len x 10 / N seconds and is delivered when its last byte would arrive, one packet after the other,
each way independently (full duplex). As in ArduPilot's GCS_MAVLINK, protocol replies (mission, command, param)
go out before stream messages, and a stream message is skipped when the transmit buffer has no room
for it, so telemetry only takes the bandwidth that is left over.
"""

from __future__ import annotations

import errno
import ipaddress
import logging
import os
import random
import socket
import termios
import tty
from collections import deque
from dataclasses import dataclass, replace
from typing import Literal, Protocol

from .exceptions import EndpointError, LinkError

log = logging.getLogger(__name__)

EndpointKind = Literal["udpin", "tcp", "pty"]
READ_CHUNK = 4096
HARD_QUEUE_LIMIT = 256 * 1024


@dataclass(frozen=True)
class Endpoint:
    """A parsed endpoint; ``host``/``port`` are unused for ``pty``."""

    kind: EndpointKind
    host: str = ""
    port: int = 0

    def for_boat(self, index: int) -> Endpoint:
        """Return the endpoint of boat ``index`` (0-based): the port increments per boat."""
        return self if self.kind == "pty" else replace(self, port=self.port + index)

    def __str__(self) -> str:
        return "pty" if self.kind == "pty" else f"{self.kind}:{self.host}:{self.port}"


def parse_endpoint(text: str) -> Endpoint:
    """Parse ``udpin:HOST:PORT``, ``tcp:HOST:PORT`` or ``pty``.

    Raises
    ------
    EndpointError
        On an unknown scheme, a host that is not a unicast IPv4 address, or a port outside 1-65535.
    """
    if text == "pty":
        return Endpoint("pty")
    parts = text.split(":")
    if len(parts) != 3 or parts[0] not in ("udpin", "tcp"):
        raise EndpointError(f"Expected udpin:HOST:PORT, tcp:HOST:PORT or pty, got {text!r}.")
    kind, host, port_text = parts
    try:
        address = ipaddress.IPv4Address(host)
    except ValueError:
        raise EndpointError(f"Expected an IPv4 address such as 127.0.0.1 in {text!r}.") from None
    if address.is_multicast or address == ipaddress.IPv4Address("255.255.255.255"):
        raise EndpointError(f"Refusing a broadcast or multicast MAVLink address in {text!r}.")
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise EndpointError(f"Expected a port in 1-65535 in {text!r}.")
    return Endpoint(kind, host, int(port_text))  # type: ignore[arg-type]  # kind checked above


class Transport(Protocol):
    """Non-blocking byte transport."""

    description: str

    def fileno(self) -> int: ...
    def read(self) -> bytes: ...
    def write(self, data: bytes) -> bool: ...
    def close(self) -> None: ...


class UdpTransport:
    """``udpin``: bound UDP socket that replies to the sender of the latest datagram."""

    def __init__(self, host: str, port: int) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as error:
            self._sock.close()
            raise LinkError(f"Cannot bind UDP {host}:{port}: {error.strerror}") from error
        self._sock.setblocking(False)
        self._peer: tuple[str, int] | None = None
        self.description = f"udpin:{host}:{port}"

    def fileno(self) -> int:
        """Return the socket's file descriptor."""
        return self._sock.fileno()

    def read(self) -> bytes:
        """Return the bytes of all waiting datagrams and learn the sender as the peer."""
        data = bytearray()
        while True:
            try:
                chunk, self._peer = self._sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return bytes(data)
            except ConnectionRefusedError:
                continue  # ICMP port unreachable from an earlier send to a peer that went away
            data += chunk

    def write(self, data: bytes) -> bool:
        """Send one datagram to the peer; True when it was taken (or there is no peer to send to)."""
        if self._peer is None:
            return True  # nobody has spoken to us yet: like ArduPilot, there is nobody to send to
        try:
            self._sock.sendto(data, self._peer)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError as error:
            log.debug("UDP send to %s failed: %s", self._peer, error)
        return True

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()


class TcpTransport:
    """``tcp``: listening socket; one client at a time, the newest wins."""

    def __init__(self, host: str, port: int) -> None:
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._server.bind((host, port))
            self._server.listen(4)
        except OSError as error:
            self._server.close()
            raise LinkError(f"Cannot listen on TCP {host}:{port}: {error.strerror}") from error
        self._server.setblocking(False)
        self._client: socket.socket | None = None
        self._pending_out = b""
        self.description = f"tcp:{host}:{port}"

    def fileno(self) -> int:
        """Return the listening socket's descriptor (the client's is polled in ``read``)."""
        return self._server.fileno()

    def client_fileno(self) -> int | None:
        """Return the connected client's descriptor, if any."""
        return self._client.fileno() if self._client else None

    def _accept(self) -> None:
        while True:
            try:
                conn, addr = self._server.accept()
            except (BlockingIOError, InterruptedError):
                return
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if self._client is not None:
                self._client.close()
            self._client, self._pending_out = conn, b""
            log.info("%s: client %s:%d connected", self.description, *addr)

    def read(self) -> bytes:
        """Accept new clients and return the bytes the current client sent."""
        self._accept()
        if self._client is None:
            return b""
        data = bytearray()
        while True:
            try:
                chunk = self._client.recv(READ_CHUNK)
            except (BlockingIOError, InterruptedError):
                return bytes(data)
            except OSError:
                chunk = b""
            if not chunk:
                log.info("%s: client disconnected", self.description)
                self._client.close()
                self._client = None
                return bytes(data)
            data += chunk

    def write(self, data: bytes) -> bool:
        """Send to the client; True when taken (or there is no client)."""
        if self._client is None:
            return True
        try:
            sent = self._client.send(self._pending_out + data)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:
            self._client.close()
            self._client = None
            return True
        # A partial send keeps the packet tail so a stream peer never sees half a packet spliced.
        self._pending_out = (self._pending_out + data)[sent:]
        return True

    def close(self) -> None:
        """Close client and server."""
        if self._client:
            self._client.close()
        self._server.close()


class PtyTransport:
    """``pty``: a raw pseudo-terminal; the SITL holds the master and keeps the slave open, so the
    agent can open and close the slave path without the master seeing EIO."""

    def __init__(self) -> None:
        try:
            self._master, self._slave = os.openpty()
        except OSError as error:
            raise LinkError(f"Cannot open a pty: {error.strerror}") from error
        # Raw mode: no echo, no CR/LF translation, no XON/XOFF; MAVLink is binary.
        tty.setraw(self._slave, termios.TCSANOW)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self.description = self.path
        self._pending_out = b""

    def fileno(self) -> int:
        """Return the master descriptor."""
        return self._master

    def read(self) -> bytes:
        """Return what the agent wrote to the slave."""
        try:
            return os.read(self._master, READ_CHUNK * 4)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError as error:
            if error.errno == errno.EIO:
                return b""
            raise

    def write(self, data: bytes) -> bool:
        """Write to the slave's input; False when its buffer is full (nobody reading)."""
        try:
            written = os.write(self._master, self._pending_out + data)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError as error:
            if error.errno == errno.EIO:
                return True
            raise
        # Keep a partly written packet's tail for the next write, so packets are never split.
        self._pending_out = (self._pending_out + data)[written:]
        return True

    def close(self) -> None:
        """Close both ends."""
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass  # already closed: closing is idempotent on shutdown


def open_transport(endpoint: Endpoint) -> Transport:
    """Open the transport for ``endpoint``; raises LinkError if it cannot be bound or created."""
    if endpoint.kind == "udpin":
        return UdpTransport(endpoint.host, endpoint.port)
    if endpoint.kind == "tcp":
        return TcpTransport(endpoint.host, endpoint.port)
    return PtyTransport()


class Link:
    """A transport plus pacing, a transmit queue, corruption and drop-out.

    Parameters
    ----------
    transport
        The byte transport.
    baud
        Line rate in baud (8N1, so baud/10 bytes per second each way); 0 for no pacing.
    now
        Current wall time in seconds.
    rng
        Random source for corruption.
    """

    def __init__(self, transport: Transport, baud: int, now: float, rng: random.Random) -> None:
        self.transport = transport
        self.baud = baud
        self._rate = baud / 10.0
        self._out: deque[bytes] = deque()  # protocol replies, sent first
        self._out_low: deque[bytes] = deque()  # stream (telemetry) messages
        self._out_bytes = 0
        self._in: deque[tuple[float, bytes]] = deque()  # (delivery time, bytes)
        self._rx_free = now  # when the inbound line finishes the last chunk queued on it
        self._tx_free = now  # when the outbound line finishes the packet in flight
        self._in_flight: bytes | None = None
        self._rng = rng
        self.corrupt_fraction = 0.0
        self.down = False
        self.bytes_sent = 0
        self.bytes_received = 0
        self.corrupted_bytes = 0
        self.dropped_packets = 0
        # Room for stream messages: about 20 ms of line time (at least one packet), like a small UART
        # transmit buffer; unpaced links get a generous buffer.
        self._soft_limit = max(64, int(self._rate * 0.02)) if baud else 16 * 1024

    def tx_delay_s(self) -> float:
        """Return the wall seconds until a packet queued now, plus ~100 bytes each way, gets through."""
        if not self.baud:
            return 0.0
        in_flight = len(self._in_flight) if self._in_flight else 0
        return (self._out_bytes + in_flight + 200) / self._rate

    def send(self, packet: bytes, droppable: bool) -> None:
        """Queue ``packet``; a droppable (telemetry) packet is skipped when the queue is full."""
        if self.down:
            return
        if (droppable and self._out_bytes > self._soft_limit) or self._out_bytes > HARD_QUEUE_LIMIT:
            self.dropped_packets += 1
            return
        (self._out_low if droppable else self._out).append(packet)
        self._out_bytes += len(packet)

    def _corrupt(self, packet: bytes) -> bytes:
        if self.corrupt_fraction <= 0:
            return packet
        data = bytearray(packet)
        for i in range(len(data)):
            if self._rng.random() < self.corrupt_fraction:
                data[i] ^= self._rng.randrange(1, 256)
                self.corrupted_bytes += 1
        return bytes(data)

    def pump(self, now: float) -> bytes:
        """Move bytes both ways as far as the line rate allows; return the received bytes now due."""
        incoming = self.transport.read()
        if incoming and not self.down:
            self.bytes_received += len(incoming)
            if self.baud:
                self._rx_free = max(now, self._rx_free) + len(incoming) / self._rate
                self._in.append((self._rx_free, incoming))
            else:
                self._in.append((now, incoming))
        received = bytearray()
        while self._in and self._in[0][0] <= now:
            received += self._in.popleft()[1]
        while True:
            if self._in_flight is None:
                if not (self._out or self._out_low):
                    break
                queue = self._out if self._out else self._out_low
                packet = queue.popleft()
                self._out_bytes -= len(packet)
                self._in_flight = self._corrupt(packet)
                if self.baud:
                    self._tx_free = max(now, self._tx_free) + len(self._in_flight) / self._rate
            if self.baud and now < self._tx_free:
                break  # the line is still busy with this packet
            if not self.transport.write(self._in_flight):
                break  # transport full (nobody reading a pty): retry on the next pump
            self.bytes_sent += len(self._in_flight)
            self._in_flight = None
        return bytes(received)

    def set_down(self, down: bool) -> None:
        """Cut (True) or restore the link; while down, bytes each way are lost."""
        self.down = down
        if down:
            self._out.clear()
            self._out_low.clear()
            self._in.clear()
            self._in_flight = None
            self._out_bytes = 0

    def close(self) -> None:
        """Close the transport."""
        self.transport.close()
