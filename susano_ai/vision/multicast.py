"""UDP multicast sockets and a thin asyncio receiver that stamps every datagram.

The receiver joins ``group`` on the local interface whose address is ``interface`` (``0.0.0.0``
lets the kernel choose; on one machine use ``127.0.0.1`` for both sides, see PROTOCOLS.md). Every
datagram is stamped with the injected clock's ``now_ns()`` on arrival and put, as
``(t_recv_ns, bytes)``, into a bounded queue that drops the OLDEST entry when full (and counts it),
so a slow consumer always sees the newest data.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import struct
import sys
from collections import deque
from types import TracebackType

from ..clock import Clock

Datagram = tuple[int, bytes]


def _aton(address: str, what: str) -> bytes:
    try:
        return socket.inet_aton(address)
    except OSError:
        raise OSError(f"{what} '{address}' is not an IPv4 address") from None


def open_multicast_receiver(group: str, port: int, interface: str = "0.0.0.0") -> socket.socket:
    """A non-blocking UDP socket bound to ``port`` and joined to ``group`` on ``interface``.

    Several receivers may share the port (SO_REUSEADDR, and SO_REUSEPORT where it exists).
    Raises OSError naming group, port and interface when binding or joining fails.
    """
    where = f"multicast {group}:{port} on interface {interface}"
    group_b = _aton(group, "multicast group")
    iface_b = _aton(interface, "interface address")
    if not 224 <= group_b[0] <= 239:
        raise OSError(f"{where}: {group} is not a multicast group address (224.0.0.0/4)")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if hasattr(socket, "SO_REUSEPORT"):
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        # Binding to the group address (Linux) delivers only that group's traffic on the port;
        # other systems need the wildcard address.
        try:
            if sys.platform.startswith("linux"):
                sock.bind((group, port))
            else:
                sock.bind(("", port))
        except OSError as exc:
            raise OSError(exc.errno, f"{where}: cannot bind port {port}: {exc.strerror}") from None
        mreq = struct.pack("4s4s", group_b, iface_b)
        try:
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        except OSError as exc:
            raise OSError(
                exc.errno,
                f"{where}: cannot join the group: {exc.strerror} "
                "(is the interface address one of this machine's?)",
            ) from None
        sock.setblocking(False)
    except BaseException:
        sock.close()
        raise
    return sock


def open_multicast_sender(
    interface: str = "0.0.0.0", ttl: int = 1, loop: bool = True
) -> socket.socket:
    """A non-blocking UDP socket that sends multicast out of ``interface`` (IP_MULTICAST_IF)."""
    iface_b = _aton(interface, "interface address")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        try:
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, iface_b)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, ttl)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1 if loop else 0)
        except OSError as exc:
            raise OSError(
                exc.errno, f"multicast sender on interface {interface}: {exc.strerror}"
            ) from None
        sock.setblocking(False)
    except BaseException:
        sock.close()
        raise
    return sock


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, owner: DatagramReceiver) -> None:
        self._owner = owner

    def datagram_received(self, data: bytes, addr: tuple[str | object, int]) -> None:
        self._owner._put(data)

    def error_received(self, exc: Exception) -> None:
        self._owner.errors += 1

    def connection_lost(self, exc: Exception | None) -> None:
        self._owner._lost(exc)


class DatagramReceiver:
    """Datagrams from a socket, each stamped with ``clock.now_ns()`` on arrival.

    Create it with :meth:`open` (joins a multicast group) or :meth:`from_socket`; close it with
    :meth:`close` or ``async with``. ``dropped`` counts datagrams pushed out of the full queue.
    """

    def __init__(self, clock: Clock, queue_size: int = 256) -> None:
        if queue_size < 1:
            raise ValueError("queue_size must be at least 1")
        self._clock = clock
        self._queue: deque[Datagram] = deque()
        self._size = queue_size
        self._ready = asyncio.Event()
        self._arrived = asyncio.Event()
        self._transport: asyncio.DatagramTransport | None = None
        self._closed = asyncio.Event()
        self._error: Exception | None = None
        self.received = 0
        self.dropped = 0
        self.errors = 0

    @classmethod
    async def open(
        cls,
        group: str,
        port: int,
        interface: str,
        clock: Clock,
        queue_size: int = 256,
    ) -> DatagramReceiver:
        sock = open_multicast_receiver(group, port, interface)
        return await cls.from_socket(sock, clock, queue_size)

    @classmethod
    async def from_socket(
        cls, sock: socket.socket, clock: Clock, queue_size: int = 256
    ) -> DatagramReceiver:
        receiver = cls(clock, queue_size)
        loop = asyncio.get_running_loop()
        try:
            transport, _ = await loop.create_datagram_endpoint(
                lambda: _Protocol(receiver), sock=sock
            )
        except BaseException:
            sock.close()
            raise
        receiver._transport = transport
        return receiver

    def _put(self, data: bytes) -> None:
        self.received += 1
        if len(self._queue) >= self._size:
            self._queue.popleft()
            self.dropped += 1
        self._queue.append((self._clock.now_ns(), data))
        self._ready.set()
        self._arrived.set()

    async def get(self) -> Datagram:
        """The oldest queued datagram, waiting for one if the queue is empty."""
        while not self._queue:
            self._ready.clear()
            await self._ready.wait()
        return self._queue.popleft()

    async def wait_received(self, count: int) -> None:
        """Wait until ``received`` (datagrams since opening, dropped ones included) >= count."""
        while self.received < count:
            self._arrived.clear()
            await self._arrived.wait()

    def _lost(self, exc: Exception | None) -> None:
        self._error = exc
        self._transport = None
        self._closed.set()

    async def run(self) -> None:
        """Wait while the socket serves (the loop's callbacks fill the queue); return when it is
        closed, raise the error that ended it if it failed."""
        await self._closed.wait()
        if self._error is not None:
            raise OSError(f"datagram socket lost: {self._error}") from self._error

    def get_nowait(self) -> Datagram | None:
        return self._queue.popleft() if self._queue else None

    def drain(self) -> list[Datagram]:
        """Every queued datagram, oldest first, emptying the queue."""
        items = list(self._queue)
        self._queue.clear()
        return items

    def __len__(self) -> int:
        return len(self._queue)

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        self._closed.set()

    async def __aenter__(self) -> DatagramReceiver:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that was free a moment ago (for tests and demos on loopback)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((host, 0))
        port: int = sock.getsockname()[1]
        return port
