"""An emulated XBee 802.15.4 module on a pseudo-terminal (tests and the embedded simulator).

The emulator holds the master side of a pty; the slave path (``port``) is what a link opens as
its serial port. It answers the AT commands AP, HV, VR, MY, CH and ID (an unknown command gets
status 2, invalid command), acknowledges TX16/TX64 requests with TX status frames when their
frame id is not 0, speaks API mode 1 or 2, and hands every transmitted RF payload to
``on_rf``. Faults on demand: lose RF frames in the air, corrupt them, fail CCA, corrupt the
frames it sends back, stop answering, and ``unplug()`` / ``replug()`` (the pty is closed, its
path vanishes, and a new one is published through ``on_port`` and ``port_file``).

Started and stopped explicitly (``await start()`` / ``await stop()``); it creates no tasks.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import tty
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from susano_ai.radio import xbee


@dataclass(frozen=True, slots=True)
class RfPayload:
    """An RF payload a host transmitted: ``dest`` 16- or 64-bit (``wide``), from ``source``."""

    dest: int
    wide: bool
    source: int
    data: bytes
    frame_id: int


@dataclass
class EmulatorCounters:
    frames_in: int = 0
    rf_delivered: int = 0
    rf_dropped: int = 0
    rf_corrupted: int = 0
    at_answered: int = 0
    ignored: int = 0
    frames_out: int = 0
    out_dropped: int = 0


@dataclass
class ModuleIdentity:
    hv: int = 0x1746  # hardware version of an XBee 802.15.4 (S1-compatible) module
    vr: int = 0x2003  # firmware version
    my: int = 0x0000  # own 16-bit address
    ch: int = 0x0C  # channel
    pan_id: int = 0x3332  # PAN id (ATID)


@dataclass
class _Faults:
    drop_rf: int = 0
    corrupt_rf: int = 0
    cca_fail: int = 0
    corrupt_out: int = 0
    answering: bool = True


@dataclass
class XBeeEmulator:
    api_mode: int = 1
    on_rf: Callable[[RfPayload], None] | None = None
    on_port: Callable[[str], None] | None = None
    port_file: Path | None = None
    identity: ModuleIdentity = field(default_factory=ModuleIdentity)
    counters: EmulatorCounters = field(default_factory=EmulatorCounters)
    _faults: _Faults = field(default_factory=_Faults, repr=False)
    _master: int = field(default=-1, repr=False)
    _slave: int = field(default=-1, repr=False)
    _port: str = field(default="", repr=False)
    _framer: xbee.XBeeFramer | None = field(default=None, repr=False)
    _loop: asyncio.AbstractEventLoop | None = field(default=None, repr=False)

    @property
    def port(self) -> str:
        """The slave path a link opens ("" while unplugged)."""
        return self._port

    @property
    def plugged(self) -> bool:
        return self._master >= 0

    async def start(self) -> str:
        self._loop = asyncio.get_running_loop()
        xbee.operating_mode(self.api_mode)
        return self._plug()

    async def stop(self) -> None:
        self._unplug()

    def unplug(self) -> None:
        """The USB cable is pulled: the pty closes and its path vanishes."""
        self._unplug()

    def replug(self) -> str:
        """The module comes back on a new pty; its path is published. Returns it."""
        if self.plugged:
            self._unplug()
        return self._plug()

    # Fault controls.
    def drop_rf(self, count: int) -> None:
        """The next ``count`` transmits are lost in the air (status no-ACK when unicast)."""
        self._faults.drop_rf += count

    def corrupt_rf(self, count: int) -> None:
        """The next ``count`` RF payloads reach ``on_rf`` with one byte flipped."""
        self._faults.corrupt_rf += count

    def fail_cca(self, count: int) -> None:
        """The next ``count`` transmits fail clear-channel assessment (status 2, not sent)."""
        self._faults.cca_fail += count

    def corrupt_output(self, count: int) -> None:
        """The next ``count`` frames sent to the host carry a wrong checksum."""
        self._faults.corrupt_out += count

    def set_answering(self, answering: bool) -> None:
        """When False the module reads and ignores everything (a hung module)."""
        self._faults.answering = answering

    def write_raw(self, data: bytes) -> None:
        """Send bytes to the host as they are (garbage, hand-made frames)."""
        self._write(data)

    def send_rx16(self, data: bytes, source: int, rssi: int = 40) -> None:
        """A robot's reply arriving over the air, as an RX16 frame to the host."""
        self._send(xbee.Rx16(source=source, rssi=rssi, options=0, data=data))

    # Internals.
    def _plug(self) -> str:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self._port = os.ttyname(slave)
        self._framer = xbee.XBeeFramer(api_mode=self.api_mode)
        assert self._loop is not None, "start() first"
        self._loop.add_reader(master, self._readable)
        if self.port_file is not None:
            tmp = self.port_file.with_name(self.port_file.name + ".tmp")
            tmp.write_text(self._port + "\n")
            os.replace(tmp, self.port_file)
        if self.on_port is not None:
            self.on_port(self._port)
        return self._port

    def _unplug(self) -> None:
        if self._master < 0:
            return
        if self._loop is not None:
            self._loop.remove_reader(self._master)
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._master = self._slave = -1
        self._port = ""

    def _readable(self) -> None:
        try:
            data = os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return
        if not data or self._framer is None:
            return
        for frame in self._framer.feed(data):
            self.counters.frames_in += 1
            if not self._faults.answering:
                self.counters.ignored += 1
                continue
            self._handle(frame)

    def _handle(self, frame: xbee.XBeeFrame) -> None:
        match frame:
            case xbee.AtCommand():
                self._answer_at(frame)
            case xbee.Tx16Request():
                self._transmit(frame.frame_id, frame.dest, False, frame.data)
            case xbee.Tx64Request():
                self._transmit(frame.frame_id, frame.dest, True, frame.data)
            case _:
                self.counters.ignored += 1

    def _answer_at(self, frame: xbee.AtCommand) -> None:
        ident = self.identity
        sizes = {"HV": 2, "VR": 2, "MY": 2, "CH": 1, "ID": 2, "AP": 1}
        values = {
            "HV": ident.hv,
            "VR": ident.vr,
            "MY": ident.my,
            "CH": ident.ch,
            "ID": ident.pan_id,
            "AP": self.api_mode,
        }
        command = frame.command.upper()
        self.counters.at_answered += 1
        if command not in sizes:
            reply = xbee.AtResponse(frame.frame_id, frame.command, xbee.AT_INVALID_COMMAND)
        elif frame.parameter:
            if command in ("HV", "VR", "AP"):
                status = xbee.AT_ERROR  # read-only here (AP is fixed by the emulator's mode)
            else:
                value = int.from_bytes(frame.parameter, "big")
                setattr(ident, "pan_id" if command == "ID" else command.lower(), value)
                status = xbee.AT_OK
            reply = xbee.AtResponse(frame.frame_id, frame.command, status)
        else:
            encoded = values[command].to_bytes(sizes[command], "big")
            reply = xbee.AtResponse(frame.frame_id, frame.command, xbee.AT_OK, encoded)
        if frame.frame_id != 0:
            self._send(reply)

    def _transmit(self, frame_id: int, dest: int, wide: bool, data: bytes) -> None:
        faults = self._faults
        broadcast = dest == (xbee.BROADCAST64 if wide else xbee.BROADCAST16)
        status = xbee.TX_SUCCESS
        if faults.cca_fail > 0:
            faults.cca_fail -= 1
            status = xbee.TX_CCA_FAILURE
            self.counters.rf_dropped += 1
        elif faults.drop_rf > 0:
            faults.drop_rf -= 1
            self.counters.rf_dropped += 1
            status = xbee.TX_SUCCESS if broadcast else xbee.TX_NO_ACK
        else:
            if faults.corrupt_rf > 0 and data:
                faults.corrupt_rf -= 1
                self.counters.rf_corrupted += 1
                middle = len(data) // 2
                data = data[:middle] + bytes((data[middle] ^ 0x5A,)) + data[middle + 1 :]
            self.counters.rf_delivered += 1
            if self.on_rf is not None:
                self.on_rf(RfPayload(dest, wide, self.identity.my, data, frame_id))
        if frame_id != 0:
            self._send(xbee.TxStatus(frame_id=frame_id, status=status))

    def _send(self, frame: xbee.XBeeFrame) -> None:
        if self._faults.corrupt_out > 0:
            self._faults.corrupt_out -= 1
            raw = xbee.encode(frame, 1)
            data = raw[:-1] + bytes((raw[-1] ^ 0xFF,))
            if self.api_mode == 2:
                data = xbee.escape_frame(data)
        else:
            data = xbee.encode(frame, self.api_mode)
        self._write(data)
        self.counters.frames_out += 1

    def _write(self, data: bytes) -> None:
        if self._master < 0:
            self.counters.out_dropped += 1
            return
        try:
            written = os.write(self._master, data)
        except OSError:
            written = 0
        if written != len(data):
            self.counters.out_dropped += 1


__all__ = ["EmulatorCounters", "ModuleIdentity", "RfPayload", "XBeeEmulator"]
