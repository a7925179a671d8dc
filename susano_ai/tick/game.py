"""The game state: the referee's command, stage and team infos turned into what this team faces.

Pure and deterministic: :class:`GameTracker` is fed the latest referee state (or none), the
tracked world and the tick's time, and returns a :class:`GameState` in the project's frame and
from our point of view: "kickoff_theirs_prepare", "free_kick_ours", "placement_theirs", ...
(``STATES`` lists them). It also decides when the ball is in play after a restart (RULES.md §4-6):
once it moved ``rules.ball_moved_mm`` (50 mm) plus ``rules.margin_mm`` (so that tracking noise
never puts it in play early: the referee sees the true ball) from where it lay when the kick was
allowed, or
when the rules' time for that restart ran out (kick-off 10 s; free kick 5 s in Division A, 10 s
in B), whichever comes first; a kick-off or free kick whose ball is in play is "running".

With the referee enabled and no packet for ``referee.timeout_s``, the state is "stop" with
``referee_silent`` set: the robots behave as in STOP until the game controller is heard again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..referee import RefereeState
from ..settings import RulesSettings, Side, TeamColor
from ..units import s_to_ns
from ..world import WorldState

STATES = (
    "halt",
    "stop",
    "timeout",
    "running",
    "kickoff_ours_prepare",
    "kickoff_ours",
    "kickoff_theirs_prepare",
    "kickoff_theirs",
    "free_kick_ours",
    "free_kick_theirs",
    "penalty_ours_prepare",
    "penalty_ours",
    "penalty_theirs_prepare",
    "penalty_theirs",
    "placement_ours",
    "placement_theirs",
)

# Commands that end any restart and mean "stopped" in one of its forms.
_STOPPED = {"STOP": "stop", "GOAL_YELLOW": "stop", "GOAL_BLUE": "stop"}


@dataclass(frozen=True, slots=True)
class GameState:
    """What the game allows this tick, from our side. Positions in the project frame (mm)."""

    state: str
    ball_in_play: bool = False
    keeper_id: int = 0
    max_allowed_bots: int | None = None  # None: the controller did not say
    designated: tuple[float, float] | None = None  # ball placement target
    restart_spot: tuple[float, float] | None = None  # where the ball lay when the kick was allowed
    referee_silent: bool = False
    command: str = ""  # the referee command as sent ("" before any)
    stage: str = ""
    can_place_ball: bool = True
    # The state the referee's next_command announces (during a STOP before a restart: its
    # formation lets the robots get ready within the STOP rules); "" when none.
    next_state: str = ""

    @property
    def ours(self) -> bool:
        return "_ours" in self.state

    @property
    def theirs(self) -> bool:
        return "_theirs" in self.state


def _team_of(command: str) -> TeamColor | None:
    if command.endswith("_YELLOW"):
        return "yellow"
    if command.endswith("_BLUE"):
        return "blue"
    return None


class GameTracker:
    """Follows the referee from tick to tick (one per tick core)."""

    def __init__(
        self,
        color: TeamColor,
        keeper_id: int,
        rules: RulesSettings,
        *,
        referee_enabled: bool,
        referee_timeout_s: float,
    ) -> None:
        self._color = color
        self._default_keeper = keeper_id
        self._rules = rules
        self._referee_enabled = referee_enabled
        self._timeout_ns = s_to_ns(referee_timeout_s)
        self._counter: int | None = None
        self._command = ""
        self._previous = ""  # the command before the current one (NORMAL_START follows PREPARE_)
        self._allowed_ns: int | None = None  # when the current kick was allowed
        self._spot: tuple[float, float] | None = None
        self._in_play = False
        self._free_kick_s = 5.0 if rules.division == "A" else 10.0

    def update(
        self, referee: RefereeState | None, world: WorldState | None, side: Side, t_ns: int
    ) -> GameState:
        """The game state at ``t_ns``; ``referee`` is the latest accepted referee state."""
        silent = self._referee_enabled and (
            referee is None or t_ns - referee.t_recv_ns > self._timeout_ns
        )
        if referee is None:
            name = "stop" if silent else "running"
            return GameState(name, keeper_id=self._default_keeper, referee_silent=silent)
        if referee.command_counter != self._counter or referee.command != self._command:
            self._new_command(referee, world, t_ns)
        self._note_ball(world, t_ns, referee)
        name = "stop" if silent else self._state_name(self._command, self._previous)
        upcoming = referee.next_command
        announced = "" if upcoming is None else self._state_name(upcoming, referee.command, True)
        flip = side == "positive"
        return GameState(
            name,
            ball_in_play=self._in_play,
            keeper_id=self._keeper(referee),
            max_allowed_bots=_ours(referee, self._color, "max_allowed_bots"),
            designated=_to_project(referee.designated_position, flip),
            restart_spot=self._spot,
            referee_silent=silent,
            command=referee.command,
            stage=referee.stage,
            can_place_ball=_ours(referee, self._color, "can_place_ball") is not False,
            next_state=announced if announced not in ("running", "stop", "halt") else "",
        )

    # -----------------------------------------------------------------------------------------

    def _new_command(self, referee: RefereeState, world: WorldState | None, t_ns: int) -> None:
        if referee.command != self._command:
            self._previous = self._command
        self._counter = referee.command_counter
        self._command = referee.command
        self._in_play = False
        self._allowed_ns = None
        self._spot = None
        c = referee.command
        kick_allowed = c.startswith("DIRECT_FREE") or c.startswith("INDIRECT_FREE")
        kick_allowed |= c == "NORMAL_START" and self._previous.startswith("PREPARE_")
        if kick_allowed:
            self._allowed_ns = t_ns
            ball = world.ball if world is not None else None
            self._spot = (ball.x, ball.y) if ball is not None else None
        elif c.startswith("PREPARE_"):
            ball = world.ball if world is not None else None
            self._spot = (ball.x, ball.y) if ball is not None else None

    def _note_ball(self, world: WorldState | None, t_ns: int, referee: RefereeState) -> None:
        if self._allowed_ns is None or self._in_play:
            return
        ball = world.ball if world is not None else None
        if self._spot is None and ball is not None:
            self._spot = (ball.x, ball.y)
        if ball is not None and self._spot is not None:
            moved = math.hypot(ball.x - self._spot[0], ball.y - self._spot[1])
            if moved >= self._rules.ball_moved_mm + self._rules.margin_mm:
                self._in_play = True
                return
        limit = self._timer_s()
        if limit is None:
            return
        left_us = referee.current_action_time_remaining_us
        if "FREE" in self._command and left_us is not None:
            # the controller keeps the free kick's timer (a defender too close restarts it):
            # its time left, counted on from when the packet came
            if left_us * 1000 - (t_ns - referee.t_recv_ns) <= 0:
                self._in_play = True
        elif t_ns - self._allowed_ns >= s_to_ns(limit):
            self._in_play = True

    def _timer_s(self) -> float | None:
        c, prev = self._command, self._previous
        if c == "NORMAL_START" and prev.startswith("PREPARE_KICKOFF"):
            return 10.0
        if "FREE" in c:
            return self._free_kick_s
        return None  # a penalty ends with the controller's next command

    def _state_name(self, c: str, prev: str, announced: bool = False) -> str:
        """The state of command ``c`` after ``prev``; ``announced``: not yet in force (the ball
        is not in play yet)."""
        in_play = self._in_play and not announced
        if c == "HALT":
            return "halt"
        if c in _STOPPED:
            return "stop"
        if c == "FORCE_START":
            return "running"
        if c.startswith("TIMEOUT"):
            return "timeout"
        if c == "NORMAL_START":
            team = _team_of(prev)
            if team is None or not prev.startswith("PREPARE_"):
                return "running"
            kind = "kickoff" if prev.startswith("PREPARE_KICKOFF") else "penalty"
            if kind == "kickoff" and in_play:
                return "running"
            return f"{kind}_{self._whose(team)}"
        team = _team_of(c)
        if team is None:
            return "running"
        whose = self._whose(team)
        if c.startswith("PREPARE_KICKOFF"):
            return f"kickoff_{whose}_prepare"
        if c.startswith("PREPARE_PENALTY"):
            return f"penalty_{whose}_prepare"
        if "FREE" in c:
            return "running" if in_play else f"free_kick_{whose}"
        if c.startswith("BALL_PLACEMENT"):
            return f"placement_{whose}"
        return "stop"

    def _whose(self, team: TeamColor) -> str:
        return "ours" if team == self._color else "theirs"

    def _keeper(self, referee: RefereeState) -> int:
        keeper = referee.blue_goalkeeper if self._color == "blue" else referee.yellow_goalkeeper
        return self._default_keeper if keeper is None else keeper


def _ours(referee: RefereeState, color: TeamColor, name: str) -> int | bool | None:
    value = getattr(referee, f"{color}_{name}", None)
    return value if isinstance(value, int | bool) else None


def _to_project(p: tuple[float, float] | None, flip: bool) -> tuple[float, float] | None:
    if p is None:
        return None
    return (-p[0], -p[1]) if flip else (p[0], p[1])
