"""The daemon's edges as small interfaces, and the bundle the composition root injects.

A :class:`DatagramSource` is a supervised stream of ``(t_recv_ns, data, sender)`` datagrams
(vision, referee): opened by a :data:`SourceOpener`, drained once per tick, ``run()`` until it is
closed (or raises when it fails, and the daemon opens it again), with running counters the daemon
puts in every tick record. The live one is the multicast receiver
(:mod:`susano_ai.vision.multicast`); tests plug in fakes. The radio link, the recorder, the clock
and the tick waiter have their own small protocols; :class:`Edges` carries one of each.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import structlog

from ..clock import Clock
from ..radio.base import RadioLink
from ..recording.writer import TickRecorder
from ..vision.multicast import Datagram, DatagramReceiver, ReceiveCounters
from .scheduler import Waiter

log = structlog.get_logger("daemon")


# The counters every datagram source reports (ReceiveCounters; docs/recording.md). The daemon
# puts them in each tick record as ``EDGE.NAME`` (``vision.kernel_dropped``), zeros before the
# first open.
SOURCE_COUNTERS: tuple[str, ...] = tuple(ReceiveCounters().as_dict())


class DatagramSource(Protocol):
    def counters(self) -> Mapping[str, int]:
        """Running counters (:data:`SOURCE_COUNTERS`): received, kernel_dropped, queue_dropped..."""
        ...

    def drain(self, up_to_ns: int) -> list[Datagram]:
        """Every datagram received at or before ``up_to_ns`` (the tick's time) and not drained
        before, oldest first: what replay gives that tick from the recorded receive times."""
        ...

    async def run(self) -> None:
        """Serve until closed; raise when the source fails."""
        ...

    def close(self) -> None: ...


SourceOpener = Callable[[], Awaitable[DatagramSource]]


def multicast_source(
    name: str,
    group: str,
    port: int,
    interface: str,
    clock: Clock,
    queue_size: int,
    *,
    sources: Sequence[str] = (),
    rcvbuf: int = 0,
) -> SourceOpener:
    """An opener that joins ``group:port`` on ``interface``, stamps on ``clock``'s time base and
    keeps only datagrams from ``sources`` (empty: any). Every source it opens adds to the same
    counters, so they run on across reopens. ``rcvbuf`` > 0 sets the socket's receive buffer."""
    counters = ReceiveCounters()

    async def open_source() -> DatagramSource:
        source = await DatagramReceiver.open(
            group,
            port,
            interface,
            clock,
            queue_size,
            sources=sources,
            counters=counters,
            rcvbuf=rcvbuf,
        )
        log.info(
            f"{name} joined",
            group=group,
            port=port,
            interface=interface,
            sources=list(sources) or "any",
            kernel_timestamps=source.kernel_timestamps,
        )
        return source

    return open_source


@dataclass(frozen=True)
class Edges:
    """Everything the daemon talks to, built by the composition root
    (:func:`susano_ai.service.app.build_edges`) or by a test."""

    clock: Clock
    waiter: Waiter
    link: RadioLink
    recorder: TickRecorder
    vision: SourceOpener
    referee: SourceOpener | None = None  # None: no referee (referee.enabled = false)
    control_path: Path | None = None  # None: no control socket
    restart_delay_s: float = 0.5  # how long a failed edge waits before it is opened again
