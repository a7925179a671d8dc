"""XBee API frames: equal to digi-xbee's packets, golden TX16 bytes, and the streaming framer."""

from __future__ import annotations

from pathlib import Path

import pytest
from digi.xbee.models.address import XBee16BitAddress, XBee64BitAddress
from digi.xbee.models.mode import OperatingMode
from digi.xbee.models.status import TransmitStatus
from digi.xbee.packets.base import XBeePacket
from digi.xbee.packets.common import ATCommPacket, ATCommResponsePacket
from digi.xbee.packets.raw import RX16Packet, RX64Packet, TX16Packet, TX64Packet, TXStatusPacket
from hypothesis import given
from hypothesis import strategies as st

from susano_ai.radio import xbee

GOLDEN = Path(__file__).parent / "golden" / "radio"
MODES = {1: OperatingMode.API_MODE, 2: OperatingMode.ESCAPED_API_MODE}
# Data full of bytes that need escaping in mode 2.
NASTY = bytes([0x7E, 0x7D, 0x11, 0x13, 0x00, 0xFF, 0x7E])


def golden(name: str) -> bytes:
    return bytes.fromhex((GOLDEN / name).read_text())


@pytest.mark.parametrize("mode", [1, 2])
def test_golden_tx16_broadcast(mode: int) -> None:
    payload = golden("payload_v1.hex")
    assert xbee.tx16(payload, frame_id=1, api_mode=mode) == golden(f"tx16_api{mode}.hex")


def digi_pairs(mode: int) -> list[tuple[xbee.XBeeFrame, XBeePacket]]:
    m = MODES[mode]
    a16 = XBee16BitAddress(bytearray(b"\x12\x34"))
    a64 = XBee64BitAddress(bytearray(bytes.fromhex("0013A20040A1B2C3")))
    return [
        (
            xbee.Tx16Request(0x7E, 0xFFFF, NASTY),
            TX16Packet(0x7E, XBee16BitAddress.BROADCAST_ADDRESS, 0, bytearray(NASTY), m),
        ),
        (
            xbee.Tx64Request(3, 0x0013A20040A1B2C3, NASTY, 1),
            TX64Packet(3, a64, 1, bytearray(NASTY), m),
        ),
        (xbee.TxStatus(0x11, xbee.TX_NO_ACK), TXStatusPacket(0x11, TransmitStatus.NO_ACK, m)),
        (xbee.AtCommand(5, "AP"), ATCommPacket(5, "AP", None, m)),
        (xbee.AtCommand(6, "CH", b"\x13"), ATCommPacket(6, "CH", bytearray(b"\x13"), m)),
        (
            xbee.AtResponse(7, "VR", 0, b"\x20\x03"),
            ATCommResponsePacket(7, "VR", 0, bytearray(b"\x20\x03"), m),
        ),
        (xbee.AtResponse(8, "ZZ", 2), ATCommResponsePacket(8, "ZZ", 2, None, m)),
        (xbee.Rx16(0x1234, 40, 0, NASTY), RX16Packet(a16, 40, 0, bytearray(NASTY), m)),
        (xbee.Rx64(0x0013A20040A1B2C3, 45, 2, NASTY), RX64Packet(a64, 45, 2, bytearray(NASTY), m)),
    ]


@pytest.mark.parametrize("mode", [1, 2])
def test_frames_equal_digi_xbee_packets_both_ways(mode: int) -> None:
    for ours, theirs in digi_pairs(mode):
        wire = bytes(theirs.output(escaped=mode == 2))
        assert xbee.encode(ours, mode) == wire, ours
        framer = xbee.XBeeFramer(api_mode=mode)
        assert framer.feed(wire) == [ours]
        assert xbee.parse_frame(theirs.output(), mode) == ours


def test_escaped_mode_escapes_every_special_byte_after_the_start() -> None:
    wire = xbee.tx16(NASTY, frame_id=0x7D, api_mode=2)
    assert wire[0] == 0x7E
    assert not set(wire[1:]) & {0x7E, 0x11, 0x13}
    assert xbee.escape_frame(xbee.tx16(NASTY, frame_id=0x7D, api_mode=1)) == wire


@pytest.mark.parametrize("mode", [1, 2])
def test_framer_reassembles_byte_by_byte(mode: int) -> None:
    frames = [f for f, _ in digi_pairs(mode)]
    wire = b"".join(xbee.encode(f, mode) for f in frames)
    framer = xbee.XBeeFramer(api_mode=mode)
    out: list[xbee.XBeeFrame] = []
    for i in range(len(wire)):
        out += framer.feed(wire[i : i + 1])
    assert out == frames
    assert framer.counters.garbage_bytes == 0


@pytest.mark.parametrize("mode", [1, 2])
def test_framer_skips_garbage_and_bad_checksums(mode: int) -> None:
    good = [xbee.TxStatus(i, 0) for i in range(1, 6)]
    bad = bytearray(xbee.encode(xbee.TxStatus(99, 0), 1))
    bad[-1] ^= 0x55
    garbage = [b"hello", b"\x7e\x00", b"\x00\x7e\xff\xff", bytes(bad), b"\x7e\x00\x05\x89"]
    wire = b""
    for frame, junk in zip(good, garbage, strict=True):
        wire += xbee.encode(frame, mode) + junk
    wire += xbee.encode(xbee.TxStatus(6, 0), mode)
    framer = xbee.XBeeFramer(api_mode=mode)
    assert framer.feed(wire) == [*good, xbee.TxStatus(6, 0)]
    c = framer.counters
    assert c.garbage_bytes > 0
    assert c.bad_checksums + c.bad_lengths + c.truncated >= 2
    assert c.frames == 6


def test_framer_counts_a_bad_checksum() -> None:
    bad = bytearray(xbee.encode(xbee.TxStatus(1, 0), 1))
    bad[-1] ^= 0x01
    framer = xbee.XBeeFramer(api_mode=1)
    assert framer.feed(bytes(bad) + xbee.encode(xbee.TxStatus(2, 0), 1)) == [xbee.TxStatus(2, 0)]
    assert framer.counters.bad_checksums == 1


def test_framer_keeps_unknown_types_and_rejects_bad_modes() -> None:
    body = bytes([0x8A, 0x00])  # modem status: hardware reset
    wire = bytes([0x7E, 0x00, 0x02]) + body + bytes([0xFF - sum(body) & 0xFF])
    assert xbee.XBeeFramer().feed(wire) == [xbee.UnknownFrame(0x8A, b"\x00")]
    with pytest.raises(ValueError):
        xbee.XBeeFramer(api_mode=3)


frame_strategy = st.one_of(
    st.builds(xbee.TxStatus, st.integers(0, 255), st.sampled_from([0, 1, 2, 3])),
    st.builds(
        xbee.Tx16Request, st.integers(0, 255), st.integers(0, 0xFFFF), st.binary(max_size=100)
    ),
    st.builds(
        xbee.Rx16,
        st.integers(0, 0xFFFF),
        st.integers(0, 255),
        st.integers(0, 255),
        st.binary(min_size=1, max_size=100),
    ),
    st.builds(
        xbee.AtResponse,
        st.integers(0, 255),
        st.sampled_from(["AP", "HV", "CH"]),
        st.sampled_from([0, 1, 2, 3]),
        st.binary(max_size=4),
    ),
)


@given(
    st.lists(st.tuples(frame_strategy, st.binary(max_size=30)), min_size=1, max_size=8),
    st.integers(1, 40),
)
def test_escaped_mode_recovers_every_frame_after_any_garbage(
    items: list[tuple[xbee.XBeeFrame, bytes]], chunk: int
) -> None:
    # In mode 2 a 0x7E always starts a frame, so no garbage can hide the frame after it.
    wire = b"".join(junk + xbee.encode(frame, 2) for frame, junk in items)
    framer = xbee.XBeeFramer(api_mode=2)
    out: list[xbee.XBeeFrame] = []
    for i in range(0, len(wire), chunk):
        out += framer.feed(wire[i : i + chunk])
    wanted = [frame for frame, _ in items]
    it = iter(out)
    assert all(any(w == o for o in it) for w in wanted), (wanted, out)


@given(
    st.lists(
        st.tuples(frame_strategy, st.binary(max_size=30).map(lambda b: b.replace(b"\x7e", b""))),
        min_size=1,
        max_size=8,
    ),
    st.integers(1, 40),
)
def test_api_mode_recovers_every_frame_after_garbage_without_start_bytes(
    items: list[tuple[xbee.XBeeFrame, bytes]], chunk: int
) -> None:
    wire = b"".join(junk + xbee.encode(frame, 1) for frame, junk in items)
    framer = xbee.XBeeFramer(api_mode=1)
    out: list[xbee.XBeeFrame] = []
    for i in range(0, len(wire), chunk):
        out += framer.feed(wire[i : i + chunk])
    assert out == [frame for frame, _ in items]
    assert framer.counters.garbage_bytes == sum(len(junk) for _, junk in items)


@given(st.binary(max_size=400), st.sampled_from([1, 2]))
def test_framer_never_crashes_on_random_bytes(data: bytes, mode: int) -> None:
    framer = xbee.XBeeFramer(api_mode=mode)
    framer.feed(data)
    framer.feed(xbee.encode(xbee.TxStatus(1, 0), mode) * 2)
    assert len(framer._buf) < 2 * (xbee.MAX_FRAME_LENGTH + 4)


@given(
    st.binary(max_size=100),
    st.integers(0, 255),
    st.integers(0, 0xFFFF),
    st.integers(0, 255),
    st.sampled_from([1, 2]),
)
def test_hand_built_tx16_equals_digi_xbee(
    data: bytes, frame_id: int, dest: int, options: int, mode: int
) -> None:
    addr = XBee16BitAddress(bytearray(dest.to_bytes(2, "big")))
    theirs = TX16Packet(frame_id, addr, options, bytearray(data), MODES[mode])
    ours = xbee.tx16(data, frame_id=frame_id, dest=dest, api_mode=mode, options=options)
    assert ours == bytes(theirs.output(escaped=mode == 2))


@given(
    st.binary(max_size=100),
    st.integers(0, 255),
    st.integers(0, 2**64 - 1),
    st.integers(0, 255),
    st.sampled_from([1, 2]),
)
def test_hand_built_tx64_equals_digi_xbee(
    data: bytes, frame_id: int, dest: int, options: int, mode: int
) -> None:
    addr = XBee64BitAddress(bytearray(dest.to_bytes(8, "big")))
    theirs = TX64Packet(frame_id, addr, options, bytearray(data), MODES[mode])
    ours = xbee.tx64(data, dest=dest, frame_id=frame_id, api_mode=mode, options=options)
    assert ours == bytes(theirs.output(escaped=mode == 2))
