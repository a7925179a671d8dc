"""UDP multicast sockets and a thin asyncio receiver that stamps every datagram.

The receiver joins ``group`` on the local interface whose address is ``interface`` (``0.0.0.0``
lets the kernel choose; on one machine use ``127.0.0.1`` for both sides, see PROTOCOLS.md). A
reader callback on the loop reads every datagram waiting (at most :data:`READ_BATCH` per call)
and puts it, as a :class:`~susano_ai.datagram.Datagram` ``(t_recv_ns, data, sender)``, into a
bounded queue that drops the OLDEST entry when full (and counts it), so a slow consumer always
sees the newest data.

Receive times: on Linux each datagram carries the kernel's receive time (``SO_TIMESTAMPNS``,
CLOCK_REALTIME), converted to the injected clock by an offset measured at open and again at most
every :data:`REMEASURE_NS`; so a backlog read after a stall keeps its real arrival times.
Elsewhere (or when the kernel gives no stamp) the time the datagram was read is used; which one
is in use is counted. The kernel's count of datagrams it dropped for the socket
(``SO_RXQ_OVFL``), datagrams from senders not in ``sources`` (dropped) and queue drops are
counted too (:class:`ReceiveCounters`).
"""

from __future__ import annotations

import asyncio
import contextlib
import platform
import socket
import struct
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import TracebackType

from ..clock import Clock
from ..datagram import Datagram

__all__ = [
    "Datagram",
    "DatagramReceiver",
    "KernelClock",
    "ReceiveCounters",
    "free_udp_port",
    "kernel_stamps_available",
    "open_multicast_receiver",
    "open_multicast_sender",
    "wait_for_arrival_stamps",
]

READ_BATCH = 64  # datagrams read per reader callback at most: the loop runs other work between
MAX_DATAGRAM = 65536
REMEASURE_NS = 1_000_000_000  # the kernel-clock offset is measured again after this long
FAIL_AFTER_ERRORS = 100  # receive errors in a row that end the receiver (the daemon reopens it)

# Linux socket options the socket module does not name, with the values of asm-generic/socket.h
# (alpha, mips, parisc, sparc and powerpc differ, so kernel stamps are used only on these).
_SO_TIMESTAMPNS = 35  # SO_TIMESTAMPNS_OLD; its control message type SCM_TIMESTAMPNS is the same
_SO_RXQ_OVFL = 40
_GENERIC_MACHINES = frozenset(
    {"x86_64", "amd64", "i386", "i686", "aarch64", "arm64", "armv7l", "armv6l", "riscv64"}
)
_TIMESPEC = struct.Struct("@ll")  # struct timespec: tv_sec, tv_nsec (native long)
_OVFL = struct.Struct("=I")  # the kernel's drop counter for the socket: u32, wraps
_ANCILLARY = socket.CMSG_SPACE(_TIMESPEC.size) + socket.CMSG_SPACE(_OVFL.size)


def kernel_stamps_available() -> bool:
    """Whether this system gives receive times and drop counts in ancillary data (Linux)."""
    return sys.platform.startswith("linux") and platform.machine().lower() in _GENERIC_MACHINES


async def wait_for_arrival_stamps(timeout_s: float = 0.1) -> bool:
    """Wait until the kernel stamps datagrams on arrival; False if it did not within ``timeout_s``.

    Linux switches arrival stamping on (a system-wide static key) from a work queue a moment
    after the first socket asks for receive times; until then a datagram is stamped when it is
    read. A probe socket on loopback sends itself a datagram until one comes stamped no later
    than the send returned (the loopback delivers it inside the send; a stamp taken at the read
    is always later). When stamping is on already this takes one round trip (microseconds).
    """
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        probe.bind(("127.0.0.1", 0))
        probe.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        probe.setblocking(False)
        here = probe.getsockname()
        deadline = time.monotonic() + timeout_s
        while True:
            probe.sendto(b"\0", here)
            sent_ns = time.time_ns()
            with contextlib.suppress(BlockingIOError, InterruptedError):
                while True:  # every probe waiting, the one just sent last
                    _, ancillary, _, _ = probe.recvmsg(16, _ANCILLARY)
                    stamp = _kernel_stamp(ancillary)
                    if stamp is not None and stamp <= sent_ns:
                        return True
            if time.monotonic() >= deadline:
                return False
            await asyncio.sleep(0.001)  # let the kernel's worker run
    except OSError:
        return False
    finally:
        probe.close()


def _kernel_stamp(ancillary: list[tuple[int, int, bytes]]) -> int | None:
    for level, kind, payload in ancillary:
        if (
            level == socket.SOL_SOCKET
            and kind == _SO_TIMESTAMPNS
            and len(payload) >= _TIMESPEC.size
        ):
            sec, nsec = _TIMESPEC.unpack_from(payload)
            return int(sec) * 1_000_000_000 + int(nsec)
    return None


def _aton(address: str, what: str) -> bytes:
    try:
        return socket.inet_aton(address)
    except OSError:
        raise OSError(f"{what} '{address}' is not an IPv4 address") from None


def open_multicast_receiver(
    group: str, port: int, interface: str = "0.0.0.0", *, rcvbuf: int = 0
) -> socket.socket:
    """A non-blocking UDP socket bound to ``port`` and joined to ``group`` on ``interface``.

    Several receivers may share the port (SO_REUSEADDR, and SO_REUSEPORT where it exists).
    ``rcvbuf`` > 0 sets the kernel's receive buffer (SO_RCVBUF; Linux doubles it). Raises
    OSError naming group, port and interface when binding or joining fails.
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
        if rcvbuf > 0:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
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


@dataclass
class ReceiveCounters:
    """Running counters of one datagram edge; a source reopened by the daemon keeps adding to
    the same counters (:func:`susano_ai.service.edges.multicast_source` shares them).

    Every datagram sent to the socket is either ``received`` (read from the socket) or
    ``kernel_dropped`` (the kernel's receive buffer was full; reported by the kernel with the
    next datagram it queues). Of the received ones, ``rejected_sender`` came from a sender not
    allowed and ``queue_dropped`` were pushed out of the full queue; the rest reach the tick.
    """

    received: int = 0
    kernel_dropped: int = 0
    rejected_sender: int = 0
    queue_dropped: int = 0
    read_stamped: int = 0  # datagrams stamped with the read time (no kernel time)
    receive_errors: int = 0
    kernel_timestamps: int = 0  # 1: receive times are the kernel's; 0: the read time

    def as_dict(self) -> dict[str, int]:
        return {
            "received": self.received,
            "kernel_dropped": self.kernel_dropped,
            "rejected_sender": self.rejected_sender,
            "queue_dropped": self.queue_dropped,
            "read_stamped": self.read_stamped,
            "receive_errors": self.receive_errors,
            "kernel_timestamps": self.kernel_timestamps,
        }


class KernelClock:
    """The kernel's receive stamps (CLOCK_REALTIME ns) on the injected clock's time base.

    ``offset_ns`` is ``clock - realtime``, read as realtime, clock, realtime, three times, keeping
    the tightest pair; ``error_ns`` bounds the reading error (half that pair's span, usually well
    under a microsecond). Between measurements CLOCK_REALTIME may be slewed by NTP (at most 500
    ppm: 0.5 ms over the :data:`REMEASURE_NS` second) or stepped (then the times are off by the
    step until the next measurement; :meth:`stamp` never returns a time after the read time).
    """

    def __init__(self, clock: Clock, realtime_ns: Callable[[], int] = time.time_ns) -> None:
        self._clock = clock
        self._realtime = realtime_ns
        self.offset_ns = 0
        self.error_ns = 0
        self.measured_ns = 0
        self.measurements = 0
        self.measure()

    def measure(self) -> None:
        best: tuple[int, int] | None = None
        for _ in range(3):
            r0 = self._realtime()
            c = self._clock.now_ns()
            r1 = self._realtime()
            span = r1 - r0
            if best is None or span < best[1]:
                best = (c - (r0 + r1) // 2, span)
        assert best is not None
        self.offset_ns, span = best
        self.error_ns = span // 2 + 1
        self.measured_ns = self._clock.now_ns()
        self.measurements += 1

    def maybe_measure(self, now_ns: int) -> None:
        if now_ns - self.measured_ns >= REMEASURE_NS:
            self.measure()

    def stamp(self, kernel_realtime_ns: int, read_ns: int) -> int:
        """A kernel stamp on the injected clock, never later than when it was read."""
        return min(kernel_realtime_ns + self.offset_ns, read_ns)


class DatagramReceiver:
    """Datagrams from a socket with their receive times and senders, in a bounded queue.

    Create it with :meth:`open` (joins a multicast group) or :meth:`from_socket`; close it with
    :meth:`close` or ``async with``. ``sources``: the sender IPv4 addresses allowed (empty: any);
    a datagram from another sender is dropped and counted. ``kernel_time``: use the kernel's
    receive times where the system gives them (else the read time on ``clock``).
    """

    def __init__(
        self,
        clock: Clock,
        queue_size: int = 256,
        *,
        sources: Iterable[str] = (),
        counters: ReceiveCounters | None = None,
    ) -> None:
        if queue_size < 1:
            raise ValueError("queue_size must be at least 1")
        self._clock = clock
        self._queue: deque[Datagram] = deque()
        self._size = queue_size
        self._sources = frozenset(sources)
        self.stats = counters if counters is not None else ReceiveCounters()
        self._ready = asyncio.Event()
        self._arrived = asyncio.Event()
        self._closed = asyncio.Event()
        self._error: Exception | None = None
        self._sock: socket.socket | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._kernel: KernelClock | None = None
        self._ovfl_last = 0
        self._last_t = -(2**62)
        self._errors_in_row = 0

    @classmethod
    async def open(
        cls,
        group: str,
        port: int,
        interface: str,
        clock: Clock,
        queue_size: int = 256,
        *,
        sources: Iterable[str] = (),
        counters: ReceiveCounters | None = None,
        kernel_time: bool = True,
        rcvbuf: int = 0,
    ) -> DatagramReceiver:
        sock = open_multicast_receiver(group, port, interface, rcvbuf=rcvbuf)
        return await cls.from_socket(
            sock, clock, queue_size, sources=sources, counters=counters, kernel_time=kernel_time
        )

    @classmethod
    async def from_socket(
        cls,
        sock: socket.socket,
        clock: Clock,
        queue_size: int = 256,
        *,
        sources: Iterable[str] = (),
        counters: ReceiveCounters | None = None,
        kernel_time: bool = True,
    ) -> DatagramReceiver:
        """Serve ``sock`` (non-blocking) on the running loop; it is closed with the receiver."""
        receiver: DatagramReceiver | None = None
        try:
            receiver = cls(clock, queue_size, sources=sources, counters=counters)
            receiver._attach(sock, asyncio.get_running_loop(), kernel_time)
            if receiver.kernel_timestamps:
                await wait_for_arrival_stamps()
        except BaseException:
            if receiver is not None:
                receiver.close()  # the reader callback off the loop, then the socket closed
            sock.close()
            raise
        return receiver

    def _attach(self, sock: socket.socket, loop: asyncio.AbstractEventLoop, kernel: bool) -> None:
        sock.setblocking(False)
        self.stats.kernel_timestamps = 0
        if kernel and kernel_stamps_available():
            try:
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                sock.setsockopt(socket.SOL_SOCKET, _SO_RXQ_OVFL, 1)
            except OSError:
                pass  # an older or unusual kernel: the read time, no drop count
            else:
                self._kernel = KernelClock(self._clock)
                self.stats.kernel_timestamps = 1
        loop.add_reader(sock.fileno(), self._on_readable)
        self._sock, self._loop = sock, loop

    # -- the reader callback ----------------------------------------------------------------------

    def _on_readable(self) -> None:
        self._read(READ_BATCH)

    def _read(self, limit: int) -> None:
        """Read up to ``limit`` datagrams waiting in the socket into the queue."""
        sock = self._sock
        if sock is None:
            return
        kernel = self._kernel
        if kernel is not None:
            kernel.maybe_measure(self._clock.now_ns())
        for _ in range(limit):
            try:
                if kernel is not None:
                    data, ancillary, _flags, addr = sock.recvmsg(MAX_DATAGRAM, _ANCILLARY)
                else:
                    data, addr = sock.recvfrom(MAX_DATAGRAM)
                    ancillary = []
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                self.stats.receive_errors += 1
                self._errors_in_row += 1
                if self._errors_in_row >= FAIL_AFTER_ERRORS:
                    self._fail(exc)
                return
            self._errors_in_row = 0
            self._accept(data, ancillary, addr)

    def _accept(
        self, data: bytes, ancillary: list[tuple[int, int, bytes]], addr: tuple[str, int]
    ) -> None:
        self.stats.received += 1
        kernel_ns: int | None = None
        for level, kind, payload in ancillary:
            if level != socket.SOL_SOCKET:
                continue
            if kind == _SO_TIMESTAMPNS and len(payload) >= _TIMESPEC.size:
                sec, nsec = _TIMESPEC.unpack_from(payload)
                kernel_ns = int(sec) * 1_000_000_000 + int(nsec)
            elif kind == _SO_RXQ_OVFL and len(payload) >= _OVFL.size:
                (total,) = _OVFL.unpack_from(payload)
                self.stats.kernel_dropped += (total - self._ovfl_last) & 0xFFFFFFFF
                self._ovfl_last = total
        if self._sources and addr[0] not in self._sources:
            self.stats.rejected_sender += 1
            return
        read_ns = self._clock.now_ns()
        if kernel_ns is not None and self._kernel is not None:
            t = self._kernel.stamp(kernel_ns, read_ns)
        else:
            t = read_ns
            self.stats.read_stamped += 1
        # Receive times never go back within one socket (a re-measured offset could nudge them),
        # nor into a tick that has drained already (see drain).
        t = max(t, self._last_t)
        self._last_t = t
        if len(self._queue) >= self._size:
            self._queue.popleft()
            self.stats.queue_dropped += 1
        self._queue.append(Datagram(t, data, f"{addr[0]}:{addr[1]}"))
        self._ready.set()
        self._arrived.set()

    def _fail(self, exc: Exception) -> None:
        self._error = exc
        self.close()

    # -- the consumer's side ----------------------------------------------------------------------

    @property
    def received(self) -> int:
        """Datagrams read from the socket (rejected and queue-dropped ones included)."""
        return self.stats.received

    @property
    def dropped(self) -> int:
        """Datagrams pushed out of the full queue."""
        return self.stats.queue_dropped

    @property
    def kernel_timestamps(self) -> bool:
        return self._kernel is not None

    def counters(self) -> dict[str, int]:
        return self.stats.as_dict()

    async def get(self) -> Datagram:
        """The oldest queued datagram, waiting for one if the queue is empty."""
        while not self._queue:
            if self._closed.is_set():
                raise OSError("datagram receiver closed")
            self._ready.clear()
            await self._ready.wait()
        return self._queue.popleft()

    async def wait_received(self, count: int) -> None:
        """Wait until ``received`` (datagrams since opening, dropped ones included) >= count."""
        while self.stats.received < count:
            self._arrived.clear()
            await self._arrived.wait()

    async def run(self) -> None:
        """Wait while the socket serves (the loop's reader fills the queue); return when it is
        closed, raise the error that ended it if it failed."""
        await self._closed.wait()
        if self._error is not None:
            raise OSError(f"datagram socket lost: {self._error}") from self._error

    def get_nowait(self) -> Datagram | None:
        return self._queue.popleft() if self._queue else None

    def drain(self, up_to_ns: int | None = None) -> list[Datagram]:
        """Every datagram received at or before ``up_to_ns`` (None: every one queued), oldest
        first; later ones stay queued.

        The socket is read first, so a tick that drains with its own time gets exactly the
        datagrams that arrived up to that time, what replay gives it from the recorded receive
        times; a datagram read after that (the kernel's stamp and the clock disagree by a
        microsecond) is stamped just after ``up_to_ns``, never into a tick that has run.
        """
        if up_to_ns is None:
            items = list(self._queue)
            self._queue.clear()
            return items
        self._read(max(READ_BATCH, self._size))
        queue, items = self._queue, []
        while queue and queue[0].t_recv_ns <= up_to_ns:
            items.append(queue.popleft())
        self._last_t = max(self._last_t, up_to_ns + 1)
        return items

    def __len__(self) -> int:
        return len(self._queue)

    def close(self) -> None:
        sock, loop = self._sock, self._loop
        self._sock = self._loop = None
        if sock is not None:
            if loop is not None and not loop.is_closed():
                loop.remove_reader(sock.fileno())
            sock.close()
        self._closed.set()
        self._ready.set()  # a get() waiting sees the close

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
