"""The robot command payload: golden bytes, round trip, clamping, NaN and every refusal reason."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from susano_ai.radio.payload import (
    MAX_ROBOTS_PER_RF_FRAME,
    PayloadError,
    crc16_ccitt,
    decode_frame,
    encode_frame,
    frame_size,
    split_commands,
)
from susano_ai.radio.types import RobotCommand

GOLDEN = Path(__file__).parent / "golden" / "radio"

EXAMPLE = [
    RobotCommand(0, forward=1.0, left=-0.5, angular=3.14159, kick=4.0, dribbler=1.0),
    RobotCommand(3, stop=True),
    RobotCommand(15, forward=0.25, angular=-1.0, chip=2.5),
]


def golden(name: str) -> bytes:
    return bytes.fromhex((GOLDEN / name).read_text())


def test_golden_payload() -> None:
    assert encode_frame(7, EXAMPLE) == golden("payload_v1.hex")


def test_golden_payload_decodes_to_the_quantised_commands() -> None:
    frame = decode_frame(golden("payload_v1.hex"))
    assert frame.seq == 7
    assert frame.version == 1
    assert frame.commands == (
        RobotCommand(0, forward=1.0, left=-0.5, angular=3.142, kick=4.0, dribbler=1.0),
        RobotCommand(3, stop=True),
        RobotCommand(15, forward=0.25, angular=-1.0, chip=2.5),
    )


def reference_crc(data: bytes) -> int:
    """CRC-16/CCITT-FALSE bit by bit, as docs/radio.md describes it."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def test_crc_is_ccitt_false() -> None:
    assert crc16_ccitt(b"123456789") == reference_crc(b"123456789") == 0x29B1
    data = golden("payload_v1.hex")
    assert crc16_ccitt(data[:-2]) == reference_crc(data[:-2]) == 0x6BC6


def test_eleven_robots_fit_an_802154_frame_and_twelve_do_not() -> None:
    eleven = encode_frame(0, [RobotCommand(i, 3.0, -3.0, 6.0, kick=6.5) for i in range(11)])
    assert len(eleven) == frame_size(11) == 95 <= 100
    assert frame_size(12) > 100
    assert MAX_ROBOTS_PER_RF_FRAME == 11
    sixteen = [RobotCommand(i) for i in range(16)]
    groups = split_commands(sixteen)
    assert [len(g) for g in groups] == [11, 5]
    assert decode_frame(encode_frame(1, sixteen)).commands == tuple(sixteen)


def test_clamps_to_the_representable_range() -> None:
    frame = decode_frame(
        encode_frame(
            0,
            [
                RobotCommand(1, forward=1e9, left=-1e9, angular=1e9, kick=99.0, dribbler=7.0),
                RobotCommand(2, forward=-40.0, angular=-40.0, kick=-3.0, dribbler=-1.0),
            ],
        )
    )
    a, b = frame.commands
    assert (a.forward, a.left, a.angular, a.kick, a.dribbler) == (32.767, -32.767, 32.767, 12.75, 1)
    assert (b.forward, b.angular, b.kick, b.dribbler) == (-32.767, -32.767, 0.0, 0.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("field", ["forward", "left", "angular", "kick", "chip", "dribbler"])
def test_non_finite_becomes_a_stop_for_that_robot_only(bad: float, field: str) -> None:
    values = {"forward": 1.0, "left": 1.0, "angular": 1.0, "kick": 1.0, field: bad}
    poisoned = RobotCommand(4, **values)
    fine = RobotCommand(5, forward=1.0)
    frame = decode_frame(encode_frame(9, [poisoned, fine]))
    assert frame.commands == (RobotCommand(4, stop=True), fine)


def test_sequence_wraps_at_16_bits() -> None:
    assert decode_frame(encode_frame(65536 + 5, [])).seq == 5


def test_encoder_refuses_programming_errors() -> None:
    with pytest.raises(ValueError, match="twice"):
        encode_frame(0, [RobotCommand(1), RobotCommand(1)])
    with pytest.raises(ValueError, match="outside"):
        encode_frame(0, [RobotCommand(16)])
    with pytest.raises(ValueError, match="at most"):
        encode_frame(0, [RobotCommand(i % 16) for i in range(17)])


def _recrc(body: bytes) -> bytes:
    return body + struct.pack("<H", crc16_ccitt(body))


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"", "too_short"),
        (b"\x53\x01\x00\x00\x00\xff", "too_short"),
        (_recrc(b"\x54\x01\x00\x00\x00"), "bad_magic"),
        (_recrc(b"\x53\x02\x00\x00\x00"), "unknown_version"),
        (_recrc(b"\x53\x01\x00\x00\x11" + bytes(8 * 17)), "bad_count"),
        (_recrc(b"\x53\x01\x00\x00\x02" + bytes(8)), "wrong_length"),
        (golden("payload_v1.hex")[:-1] + b"\x00", "bad_checksum"),
        (_recrc(b"\x53\x01\x00\x00\x02" + bytes(8) + bytes(8)), "duplicate_id"),
    ],
)
def test_decoder_reasons(data: bytes, reason: str) -> None:
    with pytest.raises(PayloadError) as info:
        decode_frame(data)
    assert info.value.reason == reason


def test_one_flipped_bit_anywhere_is_refused() -> None:
    data = golden("payload_v1.hex")
    for i in range(len(data)):
        for bit in range(8):
            flipped = bytearray(data)
            flipped[i] ^= 1 << bit
            with pytest.raises(PayloadError):
                decode_frame(bytes(flipped))


finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)
anything = st.floats(allow_nan=True, allow_infinity=True)


@st.composite
def command_lists(draw: st.DrawFn, values: st.SearchStrategy[float]) -> list[RobotCommand]:
    ids = draw(st.lists(st.integers(0, 15), unique=True, max_size=16))
    return [
        RobotCommand(
            i,
            forward=draw(values),
            left=draw(values),
            angular=draw(values),
            kick=draw(values),
            chip=draw(st.one_of(st.just(0.0), values)),
            dribbler=draw(values),
            stop=draw(st.booleans()),
        )
        for i in ids
    ]


@given(command_lists(finite), st.integers(0, 65535))
def test_round_trip_within_resolution(commands: list[RobotCommand], seq: int) -> None:
    frame = decode_frame(encode_frame(seq, commands))
    assert frame.seq == seq
    assert [c.id for c in frame.commands] == [c.id for c in commands]
    for sent, got in zip(commands, frame.commands, strict=True):
        assert got.stop == sent.stop
        for name in ("forward", "left", "angular"):
            want = min(max(getattr(sent, name), -32.767), 32.767)
            assert abs(getattr(got, name) - want) <= 0.0005 + 1e-9
        chip = min(max(sent.chip, 0.0), 12.75)
        kick = min(max(sent.kick, 0.0), 12.75)
        if got.chip > 0:
            assert abs(got.chip - chip) <= 0.025 + 1e-9
            assert got.kick == 0.0
        else:
            assert chip < 0.025 + 1e-9
            assert abs(got.kick - kick) <= 0.025 + 1e-9
        assert abs(got.dribbler - min(max(sent.dribbler, 0.0), 1.0)) <= 1 / 6 + 1e-9
    # The decoded values are exactly representable: encoding them again gives the same bytes.
    assert encode_frame(seq, frame.commands) == encode_frame(seq, commands)


@given(command_lists(anything), st.integers(0, 65535))
def test_encoding_never_carries_nan_and_stays_in_range(
    commands: list[RobotCommand], seq: int
) -> None:
    frame = decode_frame(encode_frame(seq, commands))
    for sent, got in zip(commands, frame.commands, strict=True):
        values = (got.forward, got.left, got.angular, got.kick, got.chip, got.dribbler)
        assert all(math.isfinite(v) for v in values)
        assert all(abs(v) <= 32.767 for v in values[:3])
        assert 0.0 <= got.kick <= 12.75 and 0.0 <= got.chip <= 12.75
        assert 0.0 <= got.dribbler <= 1.0
        sent_values = (sent.forward, sent.left, sent.angular, sent.kick, sent.chip, sent.dribbler)
        if not all(math.isfinite(v) for v in sent_values):
            assert got == RobotCommand.halt(sent.id)


@given(st.binary(max_size=200))
def test_decoder_never_crashes_on_random_bytes(data: bytes) -> None:
    try:
        frame = decode_frame(data)
    except PayloadError as exc:
        assert exc.reason
    else:
        assert len(frame.commands) <= 16


@given(st.binary(min_size=5, max_size=140))
def test_decoder_on_random_bodies_with_a_valid_crc(body: bytes) -> None:
    data = _recrc(b"\x53\x01" + body)
    try:
        frame = decode_frame(data)
    except PayloadError as exc:
        assert exc.reason in {"bad_count", "wrong_length", "duplicate_id"}
    else:
        assert len({c.id for c in frame.commands}) == len(frame.commands)
