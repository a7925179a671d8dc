"""Game-controller ``Referee`` messages <-> a small frozen :class:`RefereeState` (pure).

The state stays in SSL-Vision's frame and colours (the designated position is in vision mm);
whoever applies the rules normalises it with the team settings. Rejections (counted by
:class:`RefereeDecoder`): ``undecodable``, ``missing_required``, ``non_finite`` (designated
position), ``outside_field`` (designated position beyond 50 m), ``time_went_back`` (a packet older
than the last accepted one; after ``time_reset_packets`` in a row the controller is taken to have
restarted).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from google.protobuf.message import DecodeError

from .proto import ssl_gc_referee_message_pb2 as ref_pb

MAX_POSITION_MM = 50000.0
MAX_ROBOT_ID = 15

_REQUIRED = (
    "packet_timestamp",
    "stage",
    "command",
    "command_counter",
    "command_timestamp",
    "yellow",
    "blue",
)
_TEAM_REQUIRED = ("name", "score", "red_cards", "yellow_cards", "timeouts", "timeout_time")


@dataclass(frozen=True, slots=True)
class RefereeState:
    """One referee message. Times: ``t_recv_ns`` on the injected clock, the rest as sent (µs)."""

    command: str
    stage: str
    command_counter: int
    packet_timestamp_us: int
    command_timestamp_us: int
    t_recv_ns: int
    # Ball placement target in SSL-Vision's frame (mm), when the controller sends one.
    designated_position: tuple[float, float] | None = None
    blue_team_on_positive_half: bool | None = None
    yellow_goalkeeper: int | None = None
    blue_goalkeeper: int | None = None
    next_command: str | None = None
    stage_time_left_us: int | None = None
    current_action_time_remaining_us: int | None = None
    yellow_name: str = ""
    blue_name: str = ""
    yellow_score: int = 0
    blue_score: int = 0


def _keeper(team: ref_pb.Referee.TeamInfo) -> int | None:
    return team.goalkeeper if team.goalkeeper <= MAX_ROBOT_ID else None


def decode_referee(data: bytes, t_recv_ns: int) -> tuple[RefereeState | None, str | None]:
    """``(state, None)`` for a good message, ``(None, reason)`` otherwise. Never raises."""
    msg = ref_pb.Referee()
    try:
        msg.ParseFromString(data)
    except (DecodeError, ValueError, RuntimeError):
        return None, "undecodable"
    for name in _REQUIRED:
        if not msg.HasField(name):
            return None, "missing_required"
    for team in (msg.yellow, msg.blue):
        if not team.HasField("goalkeeper"):
            return None, "missing_required"
        for name in _TEAM_REQUIRED:
            if not team.HasField(name):
                return None, "missing_required"
    position: tuple[float, float] | None = None
    if msg.HasField("designated_position"):
        p = msg.designated_position
        if not (p.HasField("x") and p.HasField("y")):
            return None, "missing_required"
        if not (math.isfinite(p.x) and math.isfinite(p.y)):
            return None, "non_finite"
        if abs(p.x) > MAX_POSITION_MM or abs(p.y) > MAX_POSITION_MM:
            return None, "outside_field"
        position = (float(p.x), float(p.y))
    command = ref_pb.Referee.Command.Name(msg.command)
    state = RefereeState(
        command=command,
        stage=ref_pb.Referee.Stage.Name(msg.stage),
        command_counter=msg.command_counter,
        packet_timestamp_us=msg.packet_timestamp,
        command_timestamp_us=msg.command_timestamp,
        t_recv_ns=t_recv_ns,
        designated_position=position,
        blue_team_on_positive_half=(
            msg.blue_team_on_positive_half if msg.HasField("blue_team_on_positive_half") else None
        ),
        yellow_goalkeeper=_keeper(msg.yellow),
        blue_goalkeeper=_keeper(msg.blue),
        next_command=(
            ref_pb.Referee.Command.Name(msg.next_command) if msg.HasField("next_command") else None
        ),
        stage_time_left_us=msg.stage_time_left if msg.HasField("stage_time_left") else None,
        current_action_time_remaining_us=(
            msg.current_action_time_remaining
            if msg.HasField("current_action_time_remaining")
            else None
        ),
        yellow_name=msg.yellow.name,
        blue_name=msg.blue.name,
        yellow_score=msg.yellow.score,
        blue_score=msg.blue.score,
    )
    return state, None


class RefereeDecoder:
    """:func:`decode_referee` plus rejection counts and the time-went-back check."""

    def __init__(self, time_reset_packets: int = 10) -> None:
        self.rejections: Counter[str] = Counter()
        self.accepted = 0
        self.last: RefereeState | None = None
        self._reset_after = time_reset_packets
        self._went_back = 0

    def decode(self, data: bytes, t_recv_ns: int) -> RefereeState | None:
        state, reason = decode_referee(data, t_recv_ns)
        if state is None:
            self.rejections[reason or "undecodable"] += 1
            return None
        last = self.last
        if last is not None and state.packet_timestamp_us < last.packet_timestamp_us:
            self._went_back += 1
            if self._went_back < self._reset_after:
                self.rejections["time_went_back"] += 1
                return None
        self._went_back = 0
        self.last = state
        self.accepted += 1
        return state


def encode_referee(
    command: str = "HALT",
    stage: str = "NORMAL_FIRST_HALF",
    *,
    command_counter: int = 0,
    packet_timestamp_us: int = 0,
    command_timestamp_us: int = 0,
    designated_position: tuple[float, float] | None = None,
    blue_team_on_positive_half: bool | None = None,
    yellow_goalkeeper: int = 0,
    blue_goalkeeper: int = 0,
    next_command: str | None = None,
) -> bytes:
    """``Referee`` bytes (for tests and the embedded simulator)."""
    try:
        msg = ref_pb.Referee(stage=stage, command=command, next_command=next_command)
    except ValueError as exc:
        raise ValueError(f"unknown referee stage or command: {exc}") from None
    msg.packet_timestamp = packet_timestamp_us
    msg.command_counter = command_counter
    msg.command_timestamp = command_timestamp_us
    for team, name, keeper in (
        (msg.yellow, "yellow", yellow_goalkeeper),
        (msg.blue, "blue", blue_goalkeeper),
    ):
        team.name = name
        team.score = 0
        team.red_cards = 0
        team.yellow_cards = 0
        team.timeouts = 4
        team.timeout_time = 300_000_000
        team.goalkeeper = keeper
    if designated_position is not None:
        msg.designated_position.x = designated_position[0]
        msg.designated_position.y = designated_position[1]
    if blue_team_on_positive_half is not None:
        msg.blue_team_on_positive_half = blue_team_on_positive_half
    return msg.SerializeToString()
