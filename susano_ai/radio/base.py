"""The one radio interface every backend implements, and the backend that sends nothing.

The tick calls ``link.send(commands, frames, now_ns)`` once per tick with both the commands and
the radio payloads that carry them (:func:`susano_ai.radio.payload.encode_frames`, done once by
the tick so that the tick record holds the exact bytes): the XBee link transmits the payloads,
the simulator links translate the commands into their own protocols. ``send`` never blocks and
never raises. ``run()`` is the supervised I/O task (it returns only after ``close()``;
cancellation ends it), ``status()`` a snapshot for the tick record.

This module imports no backend, so every backend can import it.
"""

from __future__ import annotations

import asyncio
from collections import Counter
from collections.abc import Sequence
from typing import Protocol

from susano_ai.radio.types import LinkStatus, RobotCommand


class RadioLink(Protocol):
    def send(self, commands: Sequence[RobotCommand], frames: Sequence[bytes], now_ns: int) -> None:
        """Hand over this tick's commands and RF payloads; never blocks, never raises."""
        ...

    def status(self) -> LinkStatus: ...

    async def run(self) -> None:
        """The link's I/O task: opens, serves, reopens; returns after ``close()``."""
        ...

    async def close(self) -> None: ...


class NullLink:
    """Backend "none": counts ``sent`` and sends nothing; state ``disabled``."""

    backend = "none"

    def __init__(self) -> None:
        self._counters: Counter[str] = Counter()
        self._closed = asyncio.Event()

    def send(self, commands: Sequence[RobotCommand], frames: Sequence[bytes], now_ns: int) -> None:
        self._counters["sent"] += 1

    def status(self) -> LinkStatus:
        return LinkStatus(self.backend, "disabled", dict(self._counters))

    async def run(self) -> None:
        await self._closed.wait()

    async def close(self) -> None:
        self._closed.set()


__all__ = ["LinkStatus", "NullLink", "RadioLink"]
