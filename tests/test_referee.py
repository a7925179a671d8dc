"""The referee decoder: round trip, rejections by reason, nothing raises."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.proto import ssl_gc_referee_message_pb2 as ref_pb
from susano_ai.referee import RefereeDecoder, decode_referee, encode_referee


def test_round_trip() -> None:
    data = encode_referee(
        "BALL_PLACEMENT_BLUE",
        "NORMAL_SECOND_HALF",
        command_counter=7,
        packet_timestamp_us=1234,
        designated_position=(1000.0, -500.0),
        blue_team_on_positive_half=True,
        yellow_goalkeeper=3,
        blue_goalkeeper=15,
        next_command="NORMAL_START",
    )
    state, reason = decode_referee(data, 99)
    assert reason is None and state is not None
    assert state.command == "BALL_PLACEMENT_BLUE" and state.stage == "NORMAL_SECOND_HALF"
    assert (
        state.command_counter == 7 and state.packet_timestamp_us == 1234 and state.t_recv_ns == 99
    )
    assert state.designated_position == (1000.0, -500.0)
    assert state.blue_team_on_positive_half is True
    assert (state.yellow_goalkeeper, state.blue_goalkeeper) == (3, 15)
    assert state.next_command == "NORMAL_START"


def test_optional_fields_absent() -> None:
    state, _ = decode_referee(encode_referee(), 0)
    assert state is not None
    assert state.designated_position is None and state.blue_team_on_positive_half is None


def test_rejections_are_counted_by_reason() -> None:
    decoder = RefereeDecoder(time_reset_packets=3)
    assert decoder.decode(b"\xff\xff", 0) is None
    msg = ref_pb.Referee()
    msg.ParseFromString(encode_referee())
    msg.ClearField("command")
    assert decoder.decode(msg.SerializePartialToString(), 0) is None
    nan = encode_referee(designated_position=(math.nan, 0.0))
    assert decoder.decode(nan, 0) is None
    far = encode_referee(designated_position=(1e9, 0.0))
    assert decoder.decode(far, 0) is None
    assert decoder.decode(encode_referee(packet_timestamp_us=100), 1) is not None
    assert decoder.decode(encode_referee(packet_timestamp_us=50), 2) is None
    assert decoder.rejections == {
        "undecodable": 1,
        "missing_required": 1,
        "non_finite": 1,
        "outside_field": 1,
        "time_went_back": 1,
    }
    assert decoder.decode(encode_referee(packet_timestamp_us=40), 3) is None
    # the third older packet in a row: the controller restarted, follow it
    assert decoder.decode(encode_referee(packet_timestamp_us=30), 4) is not None
    assert decoder.last is not None and decoder.last.packet_timestamp_us == 30


def test_unknown_names_in_the_encoder_are_errors() -> None:
    with pytest.raises(ValueError, match="unknown"):
        encode_referee("JUMP")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_never_raise(data: bytes) -> None:
    state, reason = decode_referee(data, 0)
    assert (state is None) != (reason is None)
    if state is not None and state.designated_position is not None:
        assert all(math.isfinite(v) for v in state.designated_position)
