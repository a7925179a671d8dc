"""Fakes for the daemon's edges, shared by the tests that build a daemon in-process with a
manual clock (tests/test_daemon_inprocess.py and the fault suite): a datagram source the test
fills and can make fail, an opener of such sources, and a recorder that keeps what it is given.
Import them with ``from conftest import FakeSource, ...`` (pytest puts tests/ on the path)."""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Iterator
from typing import Any

import pytest
import structlog

from susano_ai.datagram import Datagram
from susano_ai.recording.writer import RecorderStats
from susano_ai.service.edges import SOURCE_COUNTERS, DatagramSource
from susano_ai.tick.record import TOPIC_CONTROL, TickRecord


class FakeSource:
    """A datagram source the test fills (``push``) and can make fail (``fail``)."""

    def __init__(self) -> None:
        self.queue: list[Datagram] = []
        self.received = 0
        self.closed = False
        self._end: asyncio.Future[None] = asyncio.get_running_loop().create_future()

    def push(self, t_ns: int, data: bytes, sender: str = "127.0.0.1:10006") -> None:
        self.received += 1
        self.queue.append(Datagram(t_ns, data, sender))

    def counters(self) -> dict[str, int]:
        return {**dict.fromkeys(SOURCE_COUNTERS, 0), "received": self.received}

    def drain(self, up_to_ns: int | None = None) -> list[Datagram]:
        out, self.queue = self.queue, []
        return out

    async def run(self) -> None:
        await self._end

    def fail(self, exc: Exception) -> None:
        if not self._end.done():
            self._end.set_exception(exc)

    def close(self) -> None:
        self.closed = True
        if not self._end.done():
            self._end.set_result(None)


class FakeOpener:
    """Opens fake sources; the opens listed in ``refuse`` raise instead (1 = the first). With
    ``gated``, every open after the first waits for ``reopen`` (set by the test when an outage
    should end)."""

    def __init__(self, refuse: tuple[int, ...] = (), *, gated: bool = False) -> None:
        self.opens = 0
        self.refuse = refuse
        self.sources: list[FakeSource] = []
        self.reopen = asyncio.Event()
        if not gated:
            self.reopen.set()

    @property
    def current(self) -> FakeSource | None:
        return self.sources[-1] if self.sources else None

    async def __call__(self) -> DatagramSource:
        self.opens += 1
        if self.opens > 1:
            await self.reopen.wait()
        if self.opens in self.refuse:
            raise OSError(f"open {self.opens} refused")
        self.sources.append(FakeSource())
        return self.sources[-1]


class ListRecorder:
    """The recorder's interface, keeping the tick records and the datagrams in lists."""

    def __init__(self) -> None:
        self.ticks: list[TickRecord] = []
        self.datagrams: list[tuple[str, int, bytes, str]] = []  # topic, t_recv_ns, data, source
        self.closed = False

    @property
    def control(self) -> list[tuple[int, dict[str, Any]]]:
        """The live commands recorded, as (time, request)."""
        return [(t, json.loads(d)) for topic, t, d, _ in self.datagrams if topic == TOPIC_CONTROL]

    def start(self) -> None:
        return None

    def request_flush(self) -> bool:
        return False

    def record_tick(self, rec: TickRecord) -> bool:
        self.ticks.append(rec)
        return True

    def record_datagram(self, topic: str, t_recv_ns: int, data: bytes, source: str = "") -> bool:
        self.datagrams.append((topic, t_recv_ns, data, source))
        return True

    def close(self) -> None:
        self.closed = True

    def stats(self) -> RecorderStats:
        return RecorderStats(path="")


@pytest.fixture(autouse=True)
def _logging_as_it_was() -> Iterator[None]:
    """A test that configures logging (susano_ai.logs.configure_logging, in-process commands)
    leaves it as it found it: structlog's defaults and the root logger's handlers and level."""
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    yield
    structlog.reset_defaults()
    root.handlers[:] = handlers
    root.setLevel(level)
