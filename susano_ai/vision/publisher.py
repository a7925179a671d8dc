"""The embedded vision source's edge: sends :class:`~.camera.FrameBuilder` packets on multicast.

:class:`VisionPublisher` sends the packets for a scripted source such as
:func:`~.camera.demo_scene` at a rate, stamped with the injected clock's time. What the cameras
see and the packets themselves are built in ``susano_ai.vision.camera`` (pure).
"""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Callable

from ..clock import Clock
from .camera import FrameBuilder, Scene
from .multicast import open_multicast_sender


class VisionPublisher:
    """Sends :class:`FrameBuilder` packets for ``source(t_seconds)`` on multicast at ``rate_hz``.

    Capture times are the injected clock's time. :meth:`run` opens the socket, sends until
    cancelled, and closes the socket.
    """

    def __init__(
        self,
        builder: FrameBuilder,
        source: Callable[[float], Scene],
        clock: Clock,
        *,
        group: str,
        port: int,
        interface: str = "127.0.0.1",
        rate_hz: float = 60.0,
        ttl: int = 1,
    ) -> None:
        if not rate_hz > 0.0:
            raise ValueError("rate_hz must be positive")
        self.builder = builder
        self.source = source
        self.clock = clock
        self.address = (group, port)
        self.interface = interface
        self.period_ns = round(1e9 / rate_hz)
        self.ttl = ttl
        self.sent = 0
        self.send_errors = 0
        self.frames = 0

    async def run(self) -> None:
        sock = open_multicast_sender(self.interface, ttl=self.ttl, loop=True)
        try:
            t0 = self.clock.now_ns()
            deadline = t0
            while True:
                now = self.clock.now_ns()
                self.send(sock, now, self.source((now - t0) * 1e-9))
                deadline += self.period_ns
                now = self.clock.now_ns()
                if deadline < now - 10 * self.period_ns:  # far behind (suspended): catch up
                    deadline = now
                await asyncio.sleep(max(0, deadline - now) * 1e-9)
        finally:
            sock.close()

    def send(self, sock: socket.socket, t_ns: int, scene: Scene) -> None:
        self.frames += 1
        for packet in self.builder.build(t_ns, scene):
            try:
                sock.sendto(packet, self.address)
                self.sent += 1
            except OSError:  # a full send buffer or a vanished interface: count, keep going
                self.send_errors += 1
