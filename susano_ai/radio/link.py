"""The XBee link: the serial port, the latest-only write slot, the reopen loop, nothing else.

Everything the XBee protocol decides (frame ids, the AT identity handshake and its verdict, TX16 /
TX64 framing and the payload size check, parsing and counting what the module sends back) is in
the sans-I/O :class:`susano_ai.radio.session.XBeeSession`; :class:`XBeeLink` moves its bytes
through pyserial-asyncio, passes it the time, and acts on its events. The interface it
implements is :class:`susano_ai.radio.base.RadioLink`; ``make_link`` is in
:mod:`susano_ai.radio.backends`.

A module that stops answering (the session's TX status watch reports it :class:`Unresponsive`,
checked by a loop timer armed at send time) makes the link ``failing``: logged once, the port is
closed and the reopen loop runs with its AT identity check; the state stays ``failing`` through
the attempts until an open succeeds (logged once as recovered).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import serial
import serial_asyncio
import structlog

from susano_ai.radio.session import (
    Identified,
    PayloadRejected,
    SessionEvent,
    Unresponsive,
    XBeeSession,
    describe,
)
from susano_ai.radio.types import LinkStatus, RobotCommand
from susano_ai.settings import RadioSettings

LinkState = str  # "open", "opening", "down", "failing"
_ExceptionHandler = Callable[[asyncio.AbstractEventLoop, dict[str, Any]], object]


def _exists(path: str) -> bool:
    """A device node check (one stat of /dev; cheap, never blocks for long)."""
    return bool(path) and os.path.exists(path)


class LinkRefused(Exception):
    """The device answered but is not usable as configured (wrong API mode, no answer)."""


class _SerialProtocol(asyncio.Protocol):
    """The byte edge of the XBee link: feeds the session, holds the latest-only write slot."""

    def __init__(self, link: XBeeLink) -> None:
        self.link = link
        self.transport: Any = None
        loop = asyncio.get_running_loop()
        self.made: asyncio.Future[None] = loop.create_future()
        self.lost: asyncio.Future[Exception | None] = loop.create_future()
        self.paused = False
        self.slot: bytes | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport
        # High-water mark 0: pause_writing() as soon as anything waits in the transport, and
        # resume_writing() when it is all written. Between the two, new frames replace the slot.
        self.transport.set_write_buffer_limits(high=0)
        if not self.made.done():
            self.made.set_result(None)

    def data_received(self, data: bytes) -> None:
        self.link._on_data(data)

    def connection_lost(self, exc: Exception | None) -> None:
        self.link._on_lost(exc)
        if not self.lost.done():
            self.lost.set_result(exc)

    def pause_writing(self) -> None:
        self.paused = True

    def resume_writing(self) -> None:
        self.paused = False
        data, self.slot = self.slot, None
        if data is not None:
            self.write(data)

    def offer(self, data: bytes) -> bool:
        """Write now, or keep as the one pending frame. True when it replaced an older one."""
        if self.paused:
            replaced = self.slot is not None
            self.slot = data
            return replaced
        self.write(data)
        return False

    def write(self, data: bytes) -> None:
        try:
            self.transport.write(data)
        except (OSError, serial.SerialException) as exc:
            self.link._counters["write_errors"] += 1
            if not self.transport.is_closing():
                self.transport.abort()
            self.connection_lost(exc)


class XBeeLink:
    """An XBee 802.15.4 module on a serial port, in API mode 1 or 2 (``radio.api_mode``).

    Each RF payload of a tick goes out as its own TX16 broadcast (``radio.address64`` = 0xFFFF)
    or TX64 unicast frame, all of a tick's frames in one write. While the port is down frames
    are dropped and counted, never queued. ``clock`` (monotonic ns) times the handshake and
    the TX status watch (the ``now_ns`` of ``send`` is the tick's and is not used here)."""

    backend = "xbee"

    def __init__(
        self,
        settings: RadioSettings,
        log: Any = None,
        on_state: Callable[[str], None] | None = None,
        clock: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        self.settings = settings
        self._log = log if log is not None else structlog.get_logger("radio")
        self._on_state = on_state
        self._clock = clock
        self._session = XBeeSession(settings)
        self._counters: Counter[str] = Counter()
        self._state: LinkState = "down"
        self._detail = ""
        self._proto: _SerialProtocol | None = None
        self._handshake: asyncio.Future[SessionEvent] | None = None
        self._closed = False
        self._close_event: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._watch: asyncio.TimerHandle | None = None
        self._failing_since_ns: int | None = None  # set while failing
        self._path = ""  # the port of the current open

    @property
    def identity(self) -> dict[str, int]:
        """The module's answers to the identity queries (empty before the first open)."""
        return self._session.identity

    def _set_state(self, state: LinkState) -> None:
        if self._failing_since_ns is not None and not self._closed and state != "open":
            state = "failing"  # until an open succeeds, whatever the attempts do
        if state != self._state:
            self._state = state
            if self._on_state is not None:
                self._on_state(state)

    # The tick side -----------------------------------------------------------------------
    def send(self, commands: Sequence[RobotCommand], frames: Sequence[bytes], now_ns: int) -> None:
        proto = self._proto
        if proto is None or self._state != "open":
            self._counters["dropped_down"] += 1
            return
        try:
            data = self._session.transmit(frames, self._clock())
        except PayloadRejected as exc:
            self._counters["rejected"] += 1
            self._detail = f"payload refused: {exc}"
            return
        self._counters["sent"] += 1
        if proto.offer(data):
            self._counters["replaced"] += 1
        if self._watch is None:
            self._arm_watch()

    def status(self) -> LinkStatus:
        counters = dict(self._counters)
        counters.update(self._session.counters())
        return LinkStatus(self.backend, self._state, counters, self._detail)

    # Callbacks from the protocol ---------------------------------------------------------
    def _on_data(self, data: bytes) -> None:
        for event in self._session.receive(data, self._clock()):
            self._on_event(event)

    def _on_event(self, event: SessionEvent) -> None:
        if isinstance(event, Unresponsive):
            self._fail(event)
            return
        handshake = self._handshake
        if handshake is not None and not handshake.done():
            handshake.set_result(event)

    def _on_lost(self, exc: Exception | None) -> None:
        if self._proto is not None:
            self._proto = None
            if self._state == "open":
                self._counters["losses"] += 1
            self._set_state("down")
            if exc is not None:
                self._detail = f"port lost: {exc}"

    # Health ------------------------------------------------------------------------------
    def _arm_watch(self) -> None:
        """A loop timer at the session's TX status deadline (one at a time: a deadline only
        moves later, so a timer that fires early re-arms itself)."""
        due = self._session.timer()
        if due is None or self._loop is None or self._state != "open":
            return
        delay_s = max(due - self._clock(), 0) / 1e9
        self._watch = self._loop.call_later(delay_s, self._on_watch)

    def _on_watch(self) -> None:
        self._watch = None
        if self._state != "open":
            return
        for event in self._session.handle_timer(self._clock()):
            self._on_event(event)
        self._arm_watch()

    def _disarm_watch(self) -> None:
        if self._watch is not None:
            self._watch.cancel()
            self._watch = None

    def _fail(self, event: Unresponsive) -> None:
        """The module stopped answering: failing, logged once, and the port closed (the reopen
        loop takes over, with its AT identity check)."""
        proto = self._proto
        if proto is None or self._state != "open":
            return
        self._counters["failures"] += 1
        self._failing_since_ns = self._clock()
        self._detail = f"{self._path}: {event.reason}"
        self._log.warning("xbee failing", port=self._path, reason=event.reason)
        self._set_state("failing")
        self._disarm_watch()
        if proto.transport is not None and not proto.transport.is_closing():
            proto.transport.abort()  # connection_lost follows: _serve returns, the loop reopens

    def _recovered(self, path: str) -> None:
        since = self._failing_since_ns
        if since is None:
            return
        self._failing_since_ns = None
        failing_s = round((self._clock() - since) / 1e9, 3)
        self._log.info("xbee recovered", port=path, failing_s=failing_s)

    # The I/O task ------------------------------------------------------------------------
    def port_path(self) -> str:
        """``radio.port``, or the path written in ``radio.port_file`` (re-read every time)."""
        if self.settings.port_file:
            try:
                return Path(self.settings.port_file).read_text().strip()
            except OSError:
                return ""
        return self.settings.port

    async def run(self) -> None:
        self._close_event = asyncio.Event()
        loop = self._loop = asyncio.get_running_loop()
        previous = loop.get_exception_handler()
        mine = self._exception_handler(previous)
        loop.set_exception_handler(mine)
        try:
            await self._run()
        finally:
            if loop.get_exception_handler() is mine:  # not if another took over after us
                loop.set_exception_handler(previous)

    def _exception_handler(self, previous: _ExceptionHandler | None) -> _ExceptionHandler:
        """Take pyserial-asyncio's "Fatal read/write error" reports for this link's own port.

        The transport reports a failed read or write to the loop's exception handler (a logged
        traceback) and then calls ``connection_lost``, where the link logs "xbee port lost" and
        reopens. An unplugged XBee is an expected event, so those reports are counted here
        instead; every other report goes on to the handler that was there before."""

        def handle(loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
            proto = context.get("protocol")
            exc = context.get("exception")
            mine = isinstance(proto, _SerialProtocol) and proto.link is self
            if mine and isinstance(exc, OSError | serial.SerialException):
                self._counters["transport_errors"] += 1
                return
            if previous is not None:
                previous(loop, context)
            else:
                loop.default_exception_handler(context)

        return handle

    async def _run(self) -> None:
        assert self._close_event is not None
        delay = self.settings.reopen_min_s
        while not self._closed:
            path = self.port_path()
            try:
                await self._serve(path)
                delay = self.settings.reopen_min_s
            except (OSError, serial.SerialException, LinkRefused, ValueError) as exc:
                self._set_state("down")
                self._detail = f"{path or '(no port)'}: {exc}"
                self._log.warning("xbee open failed", port=path, error=str(exc), retry_s=delay)
            if self._closed:
                break
            await self._backoff(delay, path)
            delay = min(delay * 2, self.settings.reopen_max_s)
        self._set_state("down")

    async def _backoff(self, delay: float, failed_path: str) -> None:
        """Sleep ``delay``, waking early when the port (re)appears or the port file changes."""
        loop = asyncio.get_running_loop()
        end = loop.time() + delay
        existed = _exists(failed_path)
        step = self.settings.reopen_min_s
        assert self._close_event is not None
        while not self._closed:
            left = end - loop.time()
            if left <= 0:
                return
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._close_event.wait(), min(step, left))
            path = self.port_path()
            if path != failed_path or (not existed and _exists(path)):
                return

    async def _serve(self, path: str) -> None:
        """One open of the port: identify the module, then serve until the port is lost."""
        if not path:
            raise LinkRefused("no serial port configured (radio.port / radio.port_file)")
        self._counters["reopen_attempts"] += 1
        self._path = path
        self._set_state("opening")
        loop = asyncio.get_running_loop()
        transport, proto = await serial_asyncio.create_serial_connection(
            loop, lambda: _SerialProtocol(self), path, baudrate=self.settings.baudrate
        )
        assert isinstance(proto, _SerialProtocol)
        self._proto = proto
        try:
            await proto.made
            await self._identify(proto, path)
            self._recovered(path)
            self._set_state("open")
            self._counters["opens"] += 1
            exc = await proto.lost
            if self._failing_since_ns is None:  # not the link's own close of a failing module
                self._log.warning("xbee port lost", port=path, error=str(exc) if exc else "closed")
        finally:
            self._disarm_watch()
            self._proto = None
            self._set_state("down")
            if not transport.is_closing():
                transport.abort()
            self._session.disconnect()
            if self._handshake is not None:
                self._handshake.cancel()
                self._handshake = None

    async def _identify(self, proto: _SerialProtocol, path: str) -> None:
        """Run the session's handshake: write its queries, wake it at its deadline."""
        handshake = self._handshake = asyncio.get_running_loop().create_future()
        proto.write(self._session.connect(self._clock()))
        # The session's timer is set until the handshake has its verdict (which _on_event
        # puts into ``handshake``, whether it came from the bytes read or from the timer).
        while (due := self._session.timer()) is not None and not proto.lost.done():
            left_ns = due - self._clock()
            if left_ns > 0:
                await asyncio.wait(
                    (handshake, proto.lost),
                    timeout=left_ns / 1e9,
                    return_when=asyncio.FIRST_COMPLETED,
                )
            else:
                for event in self._session.handle_timer(self._clock()):
                    self._on_event(event)
        self._handshake = None
        if proto.lost.done():
            raise LinkRefused("port closed while querying the module")
        event = handshake.result()
        if not isinstance(event, Identified):
            raise LinkRefused(event.reason)
        identity = event.identity
        self._detail = f"{path}: {describe(identity)}"
        self._log.info(
            "xbee open",
            port=path,
            hardware=f"0x{identity['HV']:04X}",
            firmware=f"0x{identity['VR']:04X}",
            address=f"0x{identity['MY']:04X}",
            channel=f"0x{identity['CH']:02X}",
            pan_id=f"0x{identity['ID']:04X}",
            api_mode=identity["AP"],
        )

    async def close(self) -> None:
        self._closed = True
        self._disarm_watch()
        if self._close_event is not None:
            self._close_event.set()
        proto = self._proto
        transport = proto.transport if proto is not None else None
        if transport is not None and not transport.is_closing():
            transport.abort()
        self._set_state("down")


__all__ = ["LinkRefused", "XBeeLink"]
