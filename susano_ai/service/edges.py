"""The daemon's edges as small interfaces, and the bundle the composition root injects.

A :class:`DatagramSource` is a supervised stream of ``(t_recv_ns, bytes)`` datagrams (vision,
referee): opened by a :data:`SourceOpener`, drained once per tick, ``run()`` until it is closed
(or raises when it fails, and the daemon opens it again). The live one is the multicast receiver
(:mod:`susano_ai.vision.multicast`); tests plug in fakes. The radio link, the recorder, the clock
and the tick waiter have their own small protocols; :class:`Edges` carries one of each.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import structlog

from ..clock import Clock
from ..radio.base import RadioLink
from ..recording.writer import TickRecorder
from ..vision.multicast import Datagram, DatagramReceiver
from .scheduler import Waiter

log = structlog.get_logger("daemon")


class DatagramSource(Protocol):
    @property
    def dropped(self) -> int:
        """Datagrams pushed out of the full queue since it opened."""
        ...

    def drain(self) -> list[Datagram]:
        """Every datagram queued since the last drain, oldest first."""
        ...

    async def run(self) -> None:
        """Serve until closed; raise when the source fails."""
        ...

    def close(self) -> None: ...


SourceOpener = Callable[[], Awaitable[DatagramSource]]


def multicast_source(
    name: str, group: str, port: int, interface: str, clock: Clock, queue_size: int
) -> SourceOpener:
    """An opener that joins ``group:port`` on ``interface`` and stamps with ``clock``."""

    async def open_source() -> DatagramSource:
        source = await DatagramReceiver.open(group, port, interface, clock, queue_size)
        log.info(f"{name} joined", group=group, port=port, interface=interface)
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
