"""Game-controller ``Referee`` messages <-> a small frozen :class:`RefereeState` (pure).

The state stays in SSL-Vision's frame and colours (the designated position is in vision mm);
whoever applies the rules normalises it with the team settings. Rejections (counted by
:class:`RefereeDecoder`): ``undecodable``, ``missing_required``, ``non_finite`` (designated
position), ``outside_field`` (designated position beyond 50 m), and the checks against the last
accepted packet, which a damaged (bit-flipped) or spoofed packet fails:

- ``implausible_time``: ``packet_timestamp`` far from the controller's clock (estimated from the
  least delayed recent packet, :mod:`susano_ai.sourceclock`): ahead by more than
  ``clock_tolerance_ns`` or delayed by more than ``max_delay_ns``;
- ``time_went_back``: a ``packet_timestamp`` not newer than the last accepted one;
- ``inconsistent_command``: the command or its timestamp changed while the command counter did
  not, or the counter rose without a command timestamp after the last one and not after the
  packet's own timestamp;
- ``counter_jump``: the command counter went back or rose by more than ``max_counter_jump``.

A restarted controller (counter reset, clock reset) or a counter jump after lost packets is
accepted after ``time_reset_packets`` rejected packets that agree: in a row with times increasing
on one new clock, or (since the last accepted packet) with the same counter, command and command
timestamp. A command with the counter and command timestamp of the last accepted one is taken as
soon as more packets carried it than carried the accepted one: the packet that brought a new
command had its command damaged (no counter check sees that; the majority corrects it within a
packet or two). ``resyncs`` counts these.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

from google.protobuf.message import DecodeError

from .proto import ssl_gc_referee_message_pb2 as ref_pb
from .sourceclock import OK, ClockLimits, SourceClock
from .units import ms_to_ns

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
    # Yellow cards lower these (None: the controller did not send the field).
    yellow_max_allowed_bots: int | None = None
    blue_max_allowed_bots: int | None = None
    yellow_can_place_ball: bool | None = None
    blue_can_place_ball: bool | None = None


def _optional(team: ref_pb.Referee.TeamInfo, name: str) -> Any:
    """A team field the controller may leave out: its value, or None."""
    return getattr(team, name) if team.HasField(name) else None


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
        yellow_max_allowed_bots=_optional(msg.yellow, "max_allowed_bots"),
        blue_max_allowed_bots=_optional(msg.blue, "max_allowed_bots"),
        yellow_can_place_ball=_optional(msg.yellow, "can_place_ball"),
        blue_can_place_ball=_optional(msg.blue, "can_place_ball"),
    )
    return state, None


@dataclass(frozen=True, slots=True)
class RefereeLimits:
    """What the decoder accepts from one packet to the next (from RefereeSettings; ns)."""

    time_reset_packets: int = 5
    clock_tolerance_ns: int = ms_to_ns(20.0)
    max_delay_ns: int = ms_to_ns(1000.0)
    max_counter_jump: int = 10


_PENDING_KEYS = 16  # distinct rejected commands remembered between two accepted packets


def _command_key(state: RefereeState) -> tuple[int, str, int]:
    return (state.command_counter, state.command, state.command_timestamp_us)


class RefereeDecoder:
    """:func:`decode_referee` plus rejection counts and the checks against the last packet."""

    def __init__(self, limits: RefereeLimits | None = None) -> None:
        self.limits = limits or RefereeLimits()
        self.rejections: Counter[str] = Counter()
        self.accepted = 0
        self.resyncs = 0
        self.last: RefereeState | None = None
        self._confirmed = 0  # accepted packets in a row that carried the last command
        self.clock = SourceClock(
            ClockLimits(
                early_ns=self.limits.clock_tolerance_ns,
                late_ns=self.limits.max_delay_ns,
                reset_count=self.limits.time_reset_packets,
            )
        )
        # Rejected packets since the last accepted one, by (counter, command, command time).
        self._pending: dict[tuple[int, str, int], int] = {}

    def decode(self, data: bytes, t_recv_ns: int) -> RefereeState | None:
        state, reason = decode_referee(data, t_recv_ns)
        if state is None:
            self.rejections[reason or "undecodable"] += 1
            return None
        t_src = state.packet_timestamp_us * 1000
        verdict = self.clock.check(t_src, t_recv_ns)
        if verdict != OK:
            if self.clock.suspect(t_src, t_recv_ns):  # a new clock: the controller restarted
                return self._take(state, resync=True)
            self.rejections[verdict] += 1
            return None
        problem = None if self.last is None else self._command_problem(self.last, state)
        if problem is None:
            self.clock.accept(t_src, t_recv_ns)
            return self._take(state)
        key = _command_key(state)
        seen = self._pending.pop(key, 0) + 1
        self._pending[key] = seen
        if len(self._pending) > _PENDING_KEYS:
            del self._pending[next(iter(self._pending))]
        if seen >= self.limits.time_reset_packets or self._outvotes(state, seen):
            self.clock.accept(t_src, t_recv_ns)  # the controller's new state
            return self._take(state, resync=True)
        self.rejections[problem] += 1
        return None

    def _outvotes(self, state: RefereeState, seen: int) -> bool:
        """The command instance (counter, command timestamp) of the last accepted packet with
        another command, in more packets than carried the accepted one: that one was damaged."""
        last = self.last
        return (
            last is not None
            and state.command_counter == last.command_counter
            and state.command_timestamp_us == last.command_timestamp_us
            and seen > self._confirmed
        )

    def _command_problem(self, last: RefereeState, state: RefereeState) -> str | None:
        """Why ``state`` cannot follow ``last`` (a rejection reason), or None."""
        rise = state.command_counter - last.command_counter
        if rise == 0:
            same = (state.command, state.command_timestamp_us) == (
                last.command,
                last.command_timestamp_us,
            )
            return None if same else "inconsistent_command"
        if rise < 0 or rise > self.limits.max_counter_jump:
            return "counter_jump"
        if not last.command_timestamp_us < state.command_timestamp_us <= state.packet_timestamp_us:
            return "inconsistent_command"  # a new command is issued after the last, before sent
        return None

    def _take(self, state: RefereeState, *, resync: bool = False) -> RefereeState:
        last = self.last
        same = last is not None and _command_key(last) == _command_key(state)
        self._confirmed = self._confirmed + 1 if same and not resync else 1
        self._pending.clear()
        self.last = state
        self.accepted += 1
        self.resyncs += resync
        return state


@dataclass(frozen=True, slots=True)
class TeamValues:
    """One team's ``TeamInfo`` to encode (times in µs, as the message carries them)."""

    name: str
    score: int = 0
    red_cards: int = 0
    yellow_card_times_us: tuple[int, ...] = ()  # the active cards' remaining times
    yellow_cards: int = 0
    timeouts: int = 4
    timeout_time_us: int = 300_000_000
    goalkeeper: int = 0
    foul_counter: int = 0
    ball_placement_failures: int = 0
    can_place_ball: bool = True
    max_allowed_bots: int = 11
    ball_placement_failures_reached: bool = False


def _fill_team(team: ref_pb.Referee.TeamInfo, v: TeamValues, full: bool) -> None:
    team.name = v.name
    team.score = v.score
    team.red_cards = v.red_cards
    team.yellow_cards = v.yellow_cards
    team.timeouts = v.timeouts
    team.timeout_time = v.timeout_time_us
    team.goalkeeper = v.goalkeeper
    if not full:
        return
    team.yellow_card_times.extend(v.yellow_card_times_us)
    team.foul_counter = v.foul_counter
    team.ball_placement_failures = v.ball_placement_failures
    team.can_place_ball = v.can_place_ball
    team.max_allowed_bots = v.max_allowed_bots
    team.ball_placement_failures_reached = v.ball_placement_failures_reached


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
    yellow: TeamValues | None = None,
    blue: TeamValues | None = None,
    stage_time_left_us: int | None = None,
    current_action_time_remaining_us: int | None = None,
    status_message: str | None = None,
) -> bytes:
    """``Referee`` bytes (for tests and the embedded simulator). ``yellow`` / ``blue`` give the
    whole TeamInfo (score, cards, fouls, ``max_allowed_bots``...); without them a team is named
    by its colour with a zero score and the given goalkeeper."""
    try:
        msg = ref_pb.Referee(stage=stage, command=command, next_command=next_command)
    except ValueError as exc:
        raise ValueError(f"unknown referee stage or command: {exc}") from None
    msg.packet_timestamp = packet_timestamp_us
    msg.command_counter = command_counter
    msg.command_timestamp = command_timestamp_us
    for team, given, name, keeper in (
        (msg.yellow, yellow, "yellow", yellow_goalkeeper),
        (msg.blue, blue, "blue", blue_goalkeeper),
    ):
        _fill_team(team, given or TeamValues(name, goalkeeper=keeper), given is not None)
    if designated_position is not None:
        msg.designated_position.x = designated_position[0]
        msg.designated_position.y = designated_position[1]
    if blue_team_on_positive_half is not None:
        msg.blue_team_on_positive_half = blue_team_on_positive_half
    if stage_time_left_us is not None:
        msg.stage_time_left = stage_time_left_us
    if current_action_time_remaining_us is not None:
        msg.current_action_time_remaining = current_action_time_remaining_us
    if status_message is not None:
        msg.status_message = status_message
    return msg.SerializeToString()
