"""XBee 802.15.4 API frames (pure, no I/O): building, parsing and a streaming framer.

Frames are built and parsed with digi-xbee's packet classes (``TX16Packet``, ``TX64Packet``,
``TXStatusPacket``, ``ATCommPacket``, ``ATCommResponsePacket``, ``RX16Packet``,
``RX64Packet``); the rest of the program sees the small frozen dataclasses below. Only the
byte stream handling (finding frame starts, unescaping in API mode 2, length and checksum
checks, resynchronisation) is done here by hand: digi-xbee's own reader lives inside
``XBeeDevice``, whose threads are not fit for the tick path.

API frame: ``0x7E``, length (uint16 big-endian, bytes between it and the checksum), frame
data (type byte first), checksum ``0xFF - (sum(frame data) & 0xFF)``. In API mode 2 every
byte after the start delimiter that is 0x7E, 0x7D, 0x11 or 0x13 is sent as 0x7D, byte ^ 0x20.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from digi.xbee.exception import InvalidOperatingModeException, InvalidPacketException
from digi.xbee.models.address import XBee16BitAddress, XBee64BitAddress
from digi.xbee.models.mode import OperatingMode
from digi.xbee.models.status import TransmitStatus
from digi.xbee.packets.common import ATCommPacket, ATCommResponsePacket
from digi.xbee.packets.raw import (
    RX16Packet,
    RX64Packet,
    TX16Packet,
    TX64Packet,
    TXStatusPacket,
)

START = 0x7E
ESCAPE = 0x7D
XON = 0x11
XOFF = 0x13
ESCAPED_BYTES = frozenset((START, ESCAPE, XON, XOFF))

BROADCAST16 = 0xFFFF
BROADCAST64 = 0x000000000000FFFF

TYPE_TX64 = 0x00
TYPE_TX16 = 0x01
TYPE_AT_COMMAND = 0x08
TYPE_RX64 = 0x80
TYPE_RX16 = 0x81
TYPE_AT_RESPONSE = 0x88
TYPE_TX_STATUS = 0x89

# TX status codes of the 802.15.4 module (frame 0x89).
TX_SUCCESS = 0x00
TX_NO_ACK = 0x01
TX_CCA_FAILURE = 0x02
TX_PURGED = 0x03

# AT command response status codes (frame 0x88).
AT_OK = 0x00
AT_ERROR = 0x01
AT_INVALID_COMMAND = 0x02
AT_INVALID_PARAMETER = 0x03

# TX option bit: disable the MAC acknowledgement (broadcasts are never acknowledged anyway).
TX_OPT_DISABLE_ACK = 0x01

# Longest frame data accepted by the framer; an 802.15.4 TX64 with 100 bytes is 111.
MAX_FRAME_LENGTH = 128


class XBeeFrameError(ValueError):
    """Bytes that are not a valid API frame of a known type."""


@dataclass(frozen=True, slots=True)
class Tx16Request:
    frame_id: int
    dest: int
    data: bytes
    options: int = 0


@dataclass(frozen=True, slots=True)
class Tx64Request:
    frame_id: int
    dest: int
    data: bytes
    options: int = 0


@dataclass(frozen=True, slots=True)
class TxStatus:
    frame_id: int
    status: int


@dataclass(frozen=True, slots=True)
class AtCommand:
    frame_id: int
    command: str
    parameter: bytes = b""


@dataclass(frozen=True, slots=True)
class AtResponse:
    frame_id: int
    command: str
    status: int
    value: bytes = b""


@dataclass(frozen=True, slots=True)
class Rx16:
    source: int
    rssi: int
    options: int
    data: bytes


@dataclass(frozen=True, slots=True)
class Rx64:
    source: int
    rssi: int
    options: int
    data: bytes


@dataclass(frozen=True, slots=True)
class UnknownFrame:
    frame_type: int
    data: bytes


XBeeFrame = (
    Tx16Request | Tx64Request | TxStatus | AtCommand | AtResponse | Rx16 | Rx64 | UnknownFrame
)


def operating_mode(api_mode: int) -> Any:
    """digi-xbee's ``OperatingMode`` for API mode 1 or 2."""
    if api_mode == 1:
        return OperatingMode.API_MODE
    if api_mode == 2:
        return OperatingMode.ESCAPED_API_MODE
    raise ValueError(f"api_mode must be 1 or 2, not {api_mode}")


def _addr16(value: int) -> Any:
    return XBee16BitAddress(bytearray(value.to_bytes(2, "big")))


def _addr64(value: int) -> Any:
    return XBee64BitAddress(bytearray(value.to_bytes(8, "big")))


def to_packet(frame: XBeeFrame, api_mode: int = 1) -> Any:
    """The digi-xbee packet object for ``frame``."""
    mode = operating_mode(api_mode)
    match frame:
        case Tx16Request():
            return TX16Packet(frame.frame_id, _addr16(frame.dest), frame.options, frame.data, mode)
        case Tx64Request():
            return TX64Packet(frame.frame_id, _addr64(frame.dest), frame.options, frame.data, mode)
        case TxStatus():
            status = TransmitStatus.get(frame.status)
            if status is None:
                raise XBeeFrameError(f"TX status 0x{frame.status:02X} unknown to digi-xbee")
            return TXStatusPacket(frame.frame_id, status, mode)
        case AtCommand():
            return ATCommPacket(frame.frame_id, frame.command, frame.parameter or None, mode)
        case AtResponse():
            return ATCommResponsePacket(
                frame.frame_id, frame.command, frame.status, frame.value or None, mode
            )
        case Rx16():
            return RX16Packet(_addr16(frame.source), frame.rssi, frame.options, frame.data, mode)
        case Rx64():
            return RX64Packet(_addr64(frame.source), frame.rssi, frame.options, frame.data, mode)
        case UnknownFrame():
            raise XBeeFrameError(f"cannot build a frame of unknown type 0x{frame.frame_type:02X}")


def encode(frame: XBeeFrame, api_mode: int = 1) -> bytes:
    """The bytes of ``frame`` on the serial line in API mode 1 or 2 (escaped)."""
    return bytes(to_packet(frame, api_mode).output(escaped=api_mode == 2))


def escape_frame(raw: bytes) -> bytes:
    """API mode 2 form of an unescaped frame: every special byte after the start escaped."""
    rest = raw[1:]
    # 0x7D first, so that the escape bytes inserted by the later replacements stay as they are.
    rest = rest.replace(b"\x7d", b"\x7d\x5d").replace(b"\x7e", b"\x7d\x5e")
    rest = rest.replace(b"\x11", b"\x7d\x31").replace(b"\x13", b"\x7d\x33")
    return raw[:1] + rest


def _frame(body: bytes, api_mode: int) -> bytes:
    raw = b"\x7e" + len(body).to_bytes(2, "big") + body + bytes((0xFF - (sum(body) & 0xFF),))
    if api_mode == 2:
        return escape_frame(raw)
    if api_mode != 1:
        raise ValueError(f"api_mode must be 1 or 2, not {api_mode}")
    return raw


# The two transmit requests of the tick path are built here by hand: with digi-xbee's
# TX16Packet.output() an escaped frame costs 10-25 µs, this about 2 µs. The tests check them
# byte for byte against digi-xbee's packets for random data, addresses and frame ids.
def tx16(
    data: bytes, frame_id: int = 0, dest: int = BROADCAST16, api_mode: int = 1, options: int = 0
) -> bytes:
    """A TX16 request frame (broadcast to 0xFFFF unless ``dest`` says otherwise)."""
    head = bytes((TYPE_TX16, frame_id, dest >> 8 & 0xFF, dest & 0xFF, options))
    return _frame(head + data, api_mode)


def tx64(data: bytes, dest: int, frame_id: int = 0, api_mode: int = 1, options: int = 0) -> bytes:
    """A TX64 request frame to a 64-bit address (unicast mode)."""
    head = bytes((TYPE_TX64, frame_id)) + dest.to_bytes(8, "big") + bytes((options,))
    return _frame(head + data, api_mode)


def _command(value: Any) -> str:
    if isinstance(value, bytes | bytearray):
        return bytes(value).decode("ascii", "replace")
    return str(value)


def _bytes(value: Any) -> bytes:
    return bytes(value) if value is not None else b""


_PARSERS: dict[int, Any] = {
    TYPE_TX16: TX16Packet,
    TYPE_TX64: TX64Packet,
    TYPE_TX_STATUS: TXStatusPacket,
    TYPE_AT_COMMAND: ATCommPacket,
    TYPE_AT_RESPONSE: ATCommResponsePacket,
    TYPE_RX16: RX16Packet,
    TYPE_RX64: RX64Packet,
}


def parse_frame(raw: bytes | bytearray, api_mode: int = 1) -> XBeeFrame:
    """Parse one complete, unescaped API frame (``0x7E`` ... checksum) with digi-xbee.

    Raises :class:`XBeeFrameError` when digi-xbee refuses it. A frame type this module does not
    handle comes back as :class:`UnknownFrame` (its frame data, type byte excluded)."""
    buf = bytearray(raw)
    if len(buf) < 5 or buf[0] != START:
        raise XBeeFrameError("not an API frame")
    frame_type = buf[3]
    parser = _PARSERS.get(frame_type)
    if parser is None:
        if (sum(buf[3:]) & 0xFF) != 0xFF or int.from_bytes(buf[1:3], "big") != len(buf) - 4:
            raise XBeeFrameError("bad length or checksum")
        return UnknownFrame(frame_type=frame_type, data=bytes(buf[4:-1]))
    try:
        packet = parser.create_packet(buf, operating_mode(api_mode))
    except (InvalidPacketException, InvalidOperatingModeException) as exc:
        raise XBeeFrameError(str(exc)) from exc
    return from_packet(packet, buf)


def from_packet(packet: Any, raw: bytes | bytearray | None = None) -> XBeeFrame:
    """Our dataclass for a digi-xbee packet (``raw`` fills in codes digi-xbee does not know)."""
    if isinstance(packet, TX16Packet):
        return Tx16Request(
            frame_id=packet.frame_id,
            dest=int.from_bytes(packet.x16bit_dest_addr.address, "big"),
            data=_bytes(packet.rf_data),
            options=packet.transmit_options,
        )
    if isinstance(packet, TX64Packet):
        return Tx64Request(
            frame_id=packet.frame_id,
            dest=int.from_bytes(packet.x64bit_dest_addr.address, "big"),
            data=_bytes(packet.rf_data),
            options=packet.transmit_options,
        )
    if isinstance(packet, TXStatusPacket):
        status = packet.transmit_status
        code = status.code if status is not None else (raw[5] if raw is not None else 0xFF)
        return TxStatus(frame_id=packet.frame_id, status=code)
    if isinstance(packet, ATCommPacket):
        return AtCommand(
            frame_id=packet.frame_id,
            command=_command(packet.command),
            parameter=_bytes(packet.parameter),
        )
    if isinstance(packet, ATCommResponsePacket):
        return AtResponse(
            frame_id=packet.frame_id,
            command=_command(packet.command),
            status=packet.real_status,
            value=_bytes(packet.command_value),
        )
    if isinstance(packet, RX16Packet):
        return Rx16(
            source=int.from_bytes(packet.x16bit_source_addr.address, "big"),
            rssi=packet.rssi,
            options=packet.receive_options,
            data=_bytes(packet.rf_data),
        )
    if isinstance(packet, RX64Packet):
        return Rx64(
            source=int.from_bytes(packet.x64bit_source_addr.address, "big"),
            rssi=packet.rssi,
            options=packet.receive_options,
            data=_bytes(packet.rf_data),
        )
    raise XBeeFrameError(f"unhandled packet {type(packet).__name__}")


@dataclass
class FramerCounters:
    frames: int = 0
    garbage_bytes: int = 0
    bad_checksums: int = 0
    bad_lengths: int = 0
    truncated: int = 0
    bad_frames: int = 0


@dataclass
class XBeeFramer:
    """Streaming parser: ``feed(bytes)`` returns the frames completed by those bytes.

    It looks for the start delimiter, unescapes in API mode 2, checks the length and the
    checksum, and on any failure drops only the start byte and searches again from the next
    byte, so a false start inside garbage never swallows the frames that follow. Bytes skipped
    while looking for a start are counted in ``counters.garbage_bytes``."""

    api_mode: int = 1
    max_length: int = MAX_FRAME_LENGTH
    counters: FramerCounters = field(default_factory=FramerCounters)
    _buf: bytearray = field(default_factory=bytearray, repr=False)

    def __post_init__(self) -> None:
        operating_mode(self.api_mode)

    def feed(self, data: bytes | bytearray | memoryview) -> list[XBeeFrame]:
        self._buf += data
        out: list[XBeeFrame] = []
        while True:
            raw = self._next_raw()
            if raw is None:
                return out
            try:
                frame = parse_frame(raw, self.api_mode)
            except XBeeFrameError:
                self.counters.bad_frames += 1
                continue
            self.counters.frames += 1
            out.append(frame)

    def reset(self) -> None:
        """Forget any partial frame (after the port was reopened)."""
        self._buf.clear()

    def _next_raw(self) -> bytes | None:
        """The next complete, checked, unescaped frame from the buffer, or None for more."""
        buf = self._buf
        while True:
            start = buf.find(START)
            if start < 0:
                self.counters.garbage_bytes += len(buf)
                buf.clear()
                return None
            if start:
                self.counters.garbage_bytes += start
                del buf[:start]
            body = self._unescaped_body(buf, count=True)
            if body is None:
                later = self._later_complete_start(buf)
                if later is None:
                    return None
                # The start at 0 waits for bytes while a whole valid frame follows it:
                # the start was garbage (API mode 1 only; in mode 2 a 0x7E always starts).
                self.counters.garbage_bytes += later
                del buf[:later]
                continue
            if isinstance(body, int):
                # A problem at this start byte: drop it and resynchronise on the next one.
                drop = max(body, 1)
                self.counters.garbage_bytes += drop
                del buf[:drop]
                continue
            raw, consumed = body
            del buf[:consumed]
            return raw

    def _later_complete_start(self, buf: bytearray) -> int | None:
        if self.api_mode != 1:
            return None
        j = buf.find(START, 1)
        while j > 0:
            found = self._unescaped_body(memoryview(buf)[j:], count=False)
            if isinstance(found, tuple):
                return j
            j = buf.find(START, j + 1)
        return None

    def _unescaped_body(
        self, buf: bytearray | memoryview, count: bool
    ) -> tuple[bytes, int] | int | None:
        """Unescape from buf[0] (a start byte). Returns (frame, bytes consumed), None when more
        bytes are needed, or an int: how many bytes to drop before resynchronising."""
        escaped = self.api_mode == 2
        counters = self.counters if count else FramerCounters()
        out = bytearray((START,))
        need = 3  # start + two length bytes, then the whole frame once the length is known
        i = 1
        n = len(buf)
        while len(out) < need:
            if i >= n:
                return None
            b = buf[i]
            if escaped:
                if b == START:
                    counters.truncated += 1
                    return i
                if b == ESCAPE:
                    if i + 1 >= n:
                        return None
                    nxt = buf[i + 1]
                    if nxt == START:
                        counters.truncated += 1
                        return i + 1
                    b = nxt ^ 0x20
                    i += 1
            out.append(b)
            i += 1
            if len(out) == 3 and need == 3:
                length = (out[1] << 8) | out[2]
                if length == 0 or length > self.max_length:
                    counters.bad_lengths += 1
                    return 1
                need = 3 + length + 1
        if (sum(out[3:]) & 0xFF) != 0xFF:
            counters.bad_checksums += 1
            return 1
        return bytes(out), i


__all__ = [
    "BROADCAST16",
    "AtCommand",
    "AtResponse",
    "FramerCounters",
    "Rx16",
    "Rx64",
    "Tx16Request",
    "Tx64Request",
    "TxStatus",
    "UnknownFrame",
    "XBeeFrame",
    "XBeeFrameError",
    "XBeeFramer",
    "encode",
    "escape_frame",
    "from_packet",
    "operating_mode",
    "parse_frame",
    "to_packet",
    "tx16",
    "tx64",
]
