"""The referee decoder: round trip, rejections by reason, nothing raises."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.proto import ssl_gc_referee_message_pb2 as ref_pb
from susano_ai.referee import (
    RefereeDecoder,
    RefereeLimits,
    RefereeState,
    decode_referee,
    encode_referee,
)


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
    decoder = RefereeDecoder()
    assert decoder.decode(b"\xff\xff", 0) is None
    msg = ref_pb.Referee()
    msg.ParseFromString(encode_referee())
    msg.ClearField("command")
    assert decoder.decode(msg.SerializePartialToString(), 0) is None
    nan = encode_referee(designated_position=(math.nan, 0.0))
    assert decoder.decode(nan, 0) is None
    far = encode_referee(designated_position=(1e9, 0.0))
    assert decoder.decode(far, 0) is None
    assert decoder.rejections == {
        "undecodable": 1,
        "missing_required": 1,
        "non_finite": 1,
        "outside_field": 1,
    }


GC0_US = 1_797_000_000_000_000  # the controller's clock (unix us)
RECV0 = 40_000_000_000  # the injected clock (ns)
MS = 1_000_000


class GameController:
    """Packets as the game controller sends them: every 100 ms, the counter up by one and a new
    command timestamp with each command. ``delay_ns`` from its clock to ours."""

    def __init__(self, decoder: RefereeDecoder, t0_us: int = GC0_US, delay_ns: int = 2 * MS):
        self.decoder = decoder
        self.t_us = t0_us
        self.recv_ns = RECV0 + delay_ns
        self.counter = 0
        self.command = "HALT"
        self.command_us = t0_us

    def issue(self, command: str) -> None:
        self.counter += 1
        self.command = command
        self.command_us = self.t_us

    def packet(self, **changes: int | str) -> bytes:
        fields: dict[str, int | str] = {
            "command_counter": self.counter,
            "packet_timestamp_us": self.t_us,
            "command_timestamp_us": self.command_us,
        }
        fields.update(changes)
        command = str(fields.pop("command", self.command))
        return encode_referee(command, **fields)  # type: ignore[arg-type]

    def send(self, data: bytes | None = None, after_us: int = 100_000) -> RefereeState | None:
        data = self.packet() if data is None else data
        got = self.decoder.decode(data, self.recv_ns)
        self.t_us += after_us
        self.recv_ns += after_us * 1000
        return got


def test_a_command_change_needs_a_counter_rise_and_a_new_command_time() -> None:
    decoder = RefereeDecoder()
    gc = GameController(decoder)
    assert gc.send() is not None
    gc.issue("STOP")
    got = gc.send()
    assert got is not None and got.command == "STOP" and got.command_counter == 1
    # one changed field each, as a flipped bit does
    assert gc.send(gc.packet(command="FORCE_START")) is None
    assert gc.send(gc.packet(command_timestamp_us=gc.command_us + 4096)) is None
    assert gc.send(gc.packet(command_counter=gc.counter + 2)) is None  # same command time
    assert gc.send(gc.packet(command_counter=gc.counter + 1024)) is None
    assert gc.send(gc.packet(command_counter=0)) is None
    assert gc.send(gc.packet(packet_timestamp_us=gc.t_us + 2**30)) is None  # 18 min ahead
    assert gc.send(gc.packet(packet_timestamp_us=gc.t_us - 2**31)) is None  # 36 min behind
    assert decoder.last is not None
    older = decoder.last.packet_timestamp_us - 50_000  # than the last accepted one
    assert gc.send(gc.packet(packet_timestamp_us=older)) is None
    assert decoder.rejections == {
        "inconsistent_command": 3,
        "counter_jump": 2,
        "implausible_time": 2,
        "time_went_back": 1,
    }
    assert decoder.last is not None and decoder.last.command == "STOP"
    gc.issue("FORCE_START")
    got = gc.send()
    assert got is not None and got.command == "FORCE_START" and decoder.resyncs == 0


def test_a_restarted_controller_is_followed_after_time_reset_packets() -> None:
    decoder = RefereeDecoder()  # referee.time_reset_packets = 5
    gc = GameController(decoder)
    for command in ("STOP", "FORCE_START"):
        gc.issue(command)
        assert gc.send() is not None
    # the controller restarts: counter 0, HALT, its clock unchanged
    gc.counter, gc.command, gc.command_us = 0, "HALT", gc.t_us
    got = [gc.send() for _ in range(6)]
    assert got[:4] == [None] * 4 and got[4] is not None and got[4].command == "HALT"
    assert got[5] is not None
    assert decoder.rejections == {"counter_jump": 4} and decoder.resyncs == 1
    # a simulated controller restarted with its own clock from 0, counter 0
    gc.t_us = gc.command_us = 0
    gc.issue("STOP")
    got = [gc.send() for _ in range(6)]
    assert got[:4] == [None] * 4 and got[4] is not None and got[4].command == "STOP"
    gc.issue("NORMAL_START")
    assert gc.send() is not None
    assert decoder.rejections["implausible_time"] == 4 and decoder.resyncs == 2


def test_the_same_new_command_repeated_is_taken_after_time_reset_packets() -> None:
    """A controller that sends no new command timestamp, or a counter jump after lost packets:
    accepted once the same new state came ``time_reset_packets`` times in a row."""
    decoder = RefereeDecoder(RefereeLimits(time_reset_packets=3))
    gc = GameController(decoder)
    assert gc.send() is not None
    gc.counter += 50
    gc.command, gc.command_us = "STOP", gc.t_us
    assert [gc.send() is None for _ in range(4)] == [True, True, False, False]
    assert decoder.rejections == {"counter_jump": 2} and decoder.resyncs == 1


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


def test_a_new_command_damaged_in_its_first_packet_is_outvoted_by_the_next_two() -> None:
    decoder = RefereeDecoder()
    gc = GameController(decoder)
    assert gc.send() is not None
    gc.issue("STOP")
    for _ in range(3):  # an established command is not outvoted by a damaged copy
        assert gc.send() is not None
    assert gc.send(gc.packet(command="FORCE_START")) is None
    assert gc.send() is not None and decoder.resyncs == 0
    gc.issue("STOP")  # again (counter 2): its first packet arrives with the command damaged
    damaged = gc.send(gc.packet(command="FORCE_START"))  # no counter check can see this one
    assert damaged is not None and damaged.command == "FORCE_START"
    assert gc.send() is None
    got = gc.send()
    assert got is not None and got.command == "STOP" and got.command_counter == 2
    assert decoder.rejections == {"inconsistent_command": 2} and decoder.resyncs == 1


COMMANDS = ("HALT", "STOP", "FORCE_START", "DIRECT_FREE_BLUE", "BALL_PLACEMENT_YELLOW")


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(st.sampled_from(COMMANDS), st.one_of(st.none(), st.integers(0, 8 * 80 - 1))),
        min_size=1,
        max_size=60,
    )
)
def test_single_bit_flips_pass_no_command_the_controller_did_not_send(
    stream: list[tuple[str, int | None]],
) -> None:
    """Damage as noise does it (one bit per packet, never the same bit twice): a command the
    controller did not send is accepted only from the first packet of a new command that the
    decoder takes in (no counter check can see a damaged command there; the packets of it
    before that one were damaged and refused: Hypothesis found the second packet of a new
    command, its first one refused, with the command's bit flipped) and is out again after two
    intact packets; ``time_reset_packets`` intact packets of a command always put it in force."""
    decoder = RefereeDecoder()
    gc = GameController(decoder)
    assert gc.send() is not None  # the first packet has nothing to be checked against
    sent = {gc.command}
    used: set[int] = set()
    intact = 0  # intact packets in a row of the command the controller sends
    wrong_for = 0  # intact packets since a command not sent came in force
    taken = True  # the decoder took in a packet of the command the controller sends
    for command, bit in stream:
        if command != gc.command:
            gc.issue(command)
            sent.add(command)
            intact = 0
            taken = False
        first = not taken
        data = gc.packet()
        damaged = bit is not None and bit < 8 * len(data) and bit not in used
        if damaged:
            assert bit is not None
            used.add(bit)
            flipped = bytearray(data)
            flipped[bit // 8] ^= 1 << (bit % 8)
            data = bytes(flipped)
            intact = 0
        else:
            intact += 1
        got = gc.send(data)
        taken = taken or got is not None
        assert decoder.last is not None
        if got is not None and got.command not in sent:
            assert first and damaged
            wrong_for = 0
        elif decoder.last.command not in sent:
            wrong_for += not damaged
            assert wrong_for < 2
        if intact >= decoder.limits.time_reset_packets:
            assert decoder.last.command == gc.command
