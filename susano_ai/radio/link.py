"""The radio link: one small interface for the XBee, the simulators and no radio at all.

The tick calls ``link.send(commands, frames, now_ns)`` once per tick with both the commands and
the radio payloads that carry them (:func:`susano_ai.radio.payload.encode_frames`, done once by
the tick so that the tick record holds the exact bytes): the XBee link transmits the payloads,
the simulator links translate the commands into their own protocols. ``send`` never blocks and
never raises. ``run()`` is the supervised I/O task (it returns only after ``close()``;
cancellation ends it), ``status()`` a snapshot for the tick record.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import serial
import serial_asyncio
import structlog

from susano_ai.radio import payload as pl
from susano_ai.radio import xbee
from susano_ai.radio.types import LinkStatus, RobotCommand
from susano_ai.settings import RadioSettings

LinkState = str  # "open", "opening", "down", "disabled"
_ExceptionHandler = Callable[[asyncio.AbstractEventLoop, dict[str, Any]], object]

IDENTITY_COMMANDS = ("AP", "HV", "VR", "MY", "CH", "ID")


class RadioLink(Protocol):
    def send(self, commands: Sequence[RobotCommand], frames: Sequence[bytes], now_ns: int) -> None:
        """Hand over this tick's commands; never blocks, never raises."""
        ...

    def status(self) -> LinkStatus: ...

    async def run(self) -> None:
        """The link's I/O task: opens, serves, reopens; returns after ``close()``."""
        ...

    async def close(self) -> None: ...


def _exists(path: str) -> bool:
    """A device node check (one stat of /dev; cheap, never blocks for long)."""
    return bool(path) and os.path.exists(path)


class LinkRefused(Exception):
    """The device answered but is not usable as configured (wrong API mode, no answer)."""


class NullLink:
    """Backend "none": counts frames and sends nothing."""

    def __init__(self) -> None:
        self._counters: Counter[str] = Counter()
        self._closed = asyncio.Event()

    def send(self, commands: Sequence[RobotCommand], frames: Sequence[bytes], now_ns: int) -> None:
        self._counters["sent"] += 1

    def status(self) -> LinkStatus:
        return LinkStatus("none", "disabled", dict(self._counters))

    async def run(self) -> None:
        await self._closed.wait()

    async def close(self) -> None:
        self._closed.set()


class _SerialProtocol(asyncio.Protocol):
    """The byte edge of the XBee link: feeds the framer, holds the latest-only write slot."""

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
        self.link._on_frames(self.link._framer.feed(data))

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

    Each tick's payload goes out as a TX16 broadcast (``radio.address64`` = 0xFFFF) or a TX64
    unicast frame; more than 11 robots are split into several frames with the same sequence
    number. While the port is down frames are dropped and counted, never queued."""

    backend = "xbee"

    def __init__(
        self,
        settings: RadioSettings,
        log: Any = None,
        on_state: Callable[[str], None] | None = None,
    ) -> None:
        self.settings = settings
        self._log = log if log is not None else structlog.get_logger("radio")
        self._on_state = on_state
        self._counters: Counter[str] = Counter()
        self._state: LinkState = "down"
        self._detail = ""
        self._framer = xbee.XBeeFramer(api_mode=settings.api_mode)
        self._proto: _SerialProtocol | None = None
        self._frame_id = 0
        self._at_waiting: dict[int, asyncio.Future[xbee.AtResponse]] = {}
        self._closed = False
        self._close_event: asyncio.Event | None = None
        self.identity: dict[str, int] = {}

    def _set_state(self, state: LinkState) -> None:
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
            data = self._frames(frames)
        except ValueError as exc:
            self._counters["rejected"] += 1
            self._detail = f"payload refused: {exc}"
            return
        self._counters["sent"] += 1
        if proto.offer(data):
            self._counters["replaced"] += 1

    def status(self) -> LinkStatus:
        counters = dict(self._counters)
        fc = self._framer.counters
        counters["rx_frames"] = fc.frames
        counters["rx_garbage_bytes"] = fc.garbage_bytes
        counters["rx_bad_checksums"] = fc.bad_checksums
        counters["rx_bad_frames"] = fc.bad_frames + fc.bad_lengths + fc.truncated
        return LinkStatus(self.backend, self._state, counters, self._detail)

    def _next_frame_id(self) -> int:
        self._frame_id = self._frame_id % 255 + 1
        return self._frame_id

    def _frames(self, parts: Sequence[bytes]) -> bytes:
        for part in parts:
            if len(part) > pl.MAX_RF_PAYLOAD:
                raise ValueError(
                    f"{len(part)}-byte payload, an RF frame carries {pl.MAX_RF_PAYLOAD}"
                )
        api_mode = self.settings.api_mode
        dest = self.settings.address64
        out = b""
        for part in parts:
            fid = self._next_frame_id() if self.settings.tx_status else 0
            if dest == xbee.BROADCAST16:
                out += xbee.tx16(part, frame_id=fid, api_mode=api_mode)
            else:
                out += xbee.tx64(part, dest=dest, frame_id=fid, api_mode=api_mode)
        return out

    # Callbacks from the protocol ---------------------------------------------------------
    def _on_frames(self, frames: list[xbee.XBeeFrame]) -> None:
        for frame in frames:
            if isinstance(frame, xbee.TxStatus):
                name = {
                    xbee.TX_SUCCESS: "tx_ok",
                    xbee.TX_NO_ACK: "tx_no_ack",
                    xbee.TX_CCA_FAILURE: "tx_cca_failure",
                }.get(frame.status, "tx_other")
                self._counters[name] += 1
            elif isinstance(frame, xbee.AtResponse):
                waiter = self._at_waiting.pop(frame.frame_id, None)
                if waiter is not None and not waiter.done():
                    waiter.set_result(frame)
                else:
                    self._counters["rx_unexpected"] += 1
            elif isinstance(frame, xbee.Rx16 | xbee.Rx64):
                self._counters["rx_rf"] += 1
            else:
                self._counters["rx_unexpected"] += 1

    def _on_lost(self, exc: Exception | None) -> None:
        if self._proto is not None:
            self._proto = None
            if self._state == "open":
                self._counters["losses"] += 1
            self._set_state("down")
            if exc is not None:
                self._detail = f"port lost: {exc}"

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
        loop = asyncio.get_running_loop()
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
                await self._session(path)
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

    async def _session(self, path: str) -> None:
        if not path:
            raise LinkRefused("no serial port configured (radio.port / radio.port_file)")
        self._counters["reopen_attempts"] += 1
        self._set_state("opening")
        self._framer.reset()
        loop = asyncio.get_running_loop()
        transport, proto = await serial_asyncio.create_serial_connection(
            loop, lambda: _SerialProtocol(self), path, baudrate=self.settings.baudrate
        )
        assert isinstance(proto, _SerialProtocol)
        self._proto = proto
        try:
            await proto.made
            await self._identify(proto, path)
            self._set_state("open")
            self._counters["opens"] += 1
            exc = await proto.lost
            self._log.warning("xbee port lost", port=path, error=str(exc) if exc else "closed")
        finally:
            self._proto = None
            self._set_state("down")
            if not transport.is_closing():
                transport.abort()
            for waiter in self._at_waiting.values():
                waiter.cancel()
            self._at_waiting.clear()

    async def _identify(self, proto: _SerialProtocol, path: str) -> None:
        loop = asyncio.get_running_loop()
        waiters: dict[str, asyncio.Future[xbee.AtResponse]] = {}
        out = b""
        for command in IDENTITY_COMMANDS:
            fid = self._next_frame_id()
            waiters[command] = self._at_waiting[fid] = loop.create_future()
            out += xbee.encode(xbee.AtCommand(fid, command), self.settings.api_mode)
        proto.write(out)
        deadline = loop.time() + self.settings.at_timeout_s
        while not all(w.done() for w in waiters.values()):
            left = deadline - loop.time()
            if left <= 0 or proto.lost.done():
                break
            pending: list[asyncio.Future[Any]] = [
                *(w for w in waiters.values() if not w.done()),
                proto.lost,
            ]
            await asyncio.wait(pending, timeout=left, return_when=asyncio.FIRST_COMPLETED)
        if proto.lost.done():
            raise LinkRefused("port closed while querying the module")
        missing = [c for c, w in waiters.items() if not w.done() or w.cancelled()]
        if missing:
            raise LinkRefused(
                f"no answer to AT {', '.join(missing)} within {self.settings.at_timeout_s} s "
                f"(is it an XBee in API mode {self.settings.api_mode} at "
                f"{self.settings.baudrate} baud?)"
            )
        identity: dict[str, int] = {}
        for command, waiter in waiters.items():
            response = waiter.result()
            if response.status != xbee.AT_OK:
                raise LinkRefused(f"AT {command} answered status {response.status}")
            identity[command] = int.from_bytes(response.value, "big")
        self.identity = identity
        if identity["AP"] != self.settings.api_mode:
            raise LinkRefused(
                f"the module is in API mode {identity['AP']} (ATAP) but radio.api_mode is "
                f"{self.settings.api_mode}: set ATAP={self.settings.api_mode} with XCTU or "
                "change radio.api_mode"
            )
        self._detail = (
            f"{path}: HV=0x{identity['HV']:04X} VR=0x{identity['VR']:04X} "
            f"MY=0x{identity['MY']:04X} CH=0x{identity['CH']:02X} ID=0x{identity['ID']:04X} "
            f"AP={identity['AP']}"
        )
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
        if self._close_event is not None:
            self._close_event.set()
        proto = self._proto
        transport = proto.transport if proto is not None else None
        if transport is not None and not transport.is_closing():
            transport.abort()
        self._set_state("down")


def make_link(settings: RadioSettings, team_color: str, log: Any = None) -> RadioLink:
    """The link ``radio.backend`` names, for the team ``team_color`` ("blue" / "yellow")."""
    if settings.backend == "xbee":
        return XBeeLink(settings, log=log)
    if settings.backend == "none":
        return NullLink()
    from susano_ai.radio.simlink import GrSimLink, SimProtocolLink

    if settings.backend == "sim":
        port = settings.sim_blue_port if team_color == "blue" else settings.sim_yellow_port
        return SimProtocolLink(settings, settings.sim_host, port, log=log)
    if settings.backend == "grsim":
        return GrSimLink(settings, team_color == "yellow", log=log)
    raise ValueError(f"unknown radio backend {settings.backend!r}")


__all__ = ["LinkRefused", "LinkStatus", "NullLink", "RadioLink", "XBeeLink", "make_link"]
