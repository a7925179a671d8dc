"""Where each robot should go: formations per game state, scenario targets and live commands.

Precedence, highest first: a live ``halt`` (every robot stops), a live ``goto`` for that robot, the
scenario's target for it, the formation for the current game state. A robot with no goal holds
still. Live commands arrive through the control socket as :class:`ControlCommand` values and
are applied at the start of a tick, so a recording that stores them replays exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from ..planner.types import Goal

ControlVerb = Literal["goto", "release", "halt", "resume", "status"]


@dataclass(frozen=True, slots=True)
class ControlCommand:
    verb: ControlVerb
    robot: int = -1
    x: float = 0.0
    y: float = 0.0
    theta: float | None = None
    # goto only: whether the robot may enter its own defense area; None: it is the keeper when
    # it is team.keeper_id (a scenario says so explicitly for each of its robots)
    keeper: bool | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"cmd": self.verb}
        if self.verb in ("goto", "release"):
            out["robot"] = self.robot
        if self.verb == "goto":
            out.update(x=self.x, y=self.y)
            if self.theta is not None:
                out["theta"] = self.theta
            if self.keeper is not None:
                out["keeper"] = self.keeper
        return out


class ControlParseError(ValueError):
    pass


def parse_control(obj: object) -> ControlCommand:
    """Validate one control request (decoded JSON); raise ControlParseError with the reason."""
    if not isinstance(obj, dict):
        raise ControlParseError("a request is a JSON object")
    verb = obj.get("cmd")
    if verb in ("halt", "resume", "status"):
        return ControlCommand(verb=verb)
    if verb not in ("goto", "release"):
        raise ControlParseError(f"unknown cmd {verb!r} (goto, release, halt, resume, status)")
    robot = obj.get("robot")
    if not isinstance(robot, int) or isinstance(robot, bool) or not 0 <= robot <= 15:
        raise ControlParseError("robot must be an id from 0 to 15")
    if verb == "release":
        return ControlCommand(verb="release", robot=robot)
    x, y, theta = obj.get("x"), obj.get("y"), obj.get("theta")
    for name, value in (("x", x), ("y", y)):
        if not _finite(value):
            raise ControlParseError(f"{name} must be a finite number (mm)")
    if theta is not None and not _finite(theta):
        raise ControlParseError("theta must be a finite number (rad) or absent")
    keeper = obj.get("keeper")
    if keeper is not None and not isinstance(keeper, bool):
        raise ControlParseError("keeper must be true, false or absent")
    assert isinstance(x, int | float) and isinstance(y, int | float)
    return ControlCommand(
        verb="goto",
        robot=robot,
        x=float(x),
        y=float(y),
        theta=None if theta is None else float(theta),
        keeper=keeper,
    )


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


# Referee commands grouped into the formation keys a config can define.
_STATE_OF_COMMAND = {
    "HALT": "halt",
    "STOP": "stop",
    "NORMAL_START": "running",
    "FORCE_START": "running",
    "TIMEOUT_YELLOW": "timeout",
    "TIMEOUT_BLUE": "timeout",
    "BALL_PLACEMENT_YELLOW": "stop",
    "BALL_PLACEMENT_BLUE": "stop",
    "GOAL_YELLOW": "stop",
    "GOAL_BLUE": "stop",
}


def game_state_key(referee_command: str | None) -> str:
    """The formation key for a referee command: halt, stop, running, timeout, kickoff, ..."""
    if referee_command is None:
        return "running"
    if referee_command.startswith("PREPARE_KICKOFF"):
        return "kickoff"
    if referee_command.startswith("PREPARE_PENALTY"):
        return "penalty"
    if "FREE" in referee_command:
        return "free_kick"
    return _STATE_OF_COMMAND.get(referee_command, "running")


class GoalBook:
    """The goal of every robot, tick by tick."""

    def __init__(
        self,
        formations: Mapping[str, Sequence[tuple[float, float]]],
        scenario_targets: Mapping[int, Goal] | None = None,
        keeper_id: int = 0,
    ) -> None:
        self._formations = {k: tuple(v) for k, v in formations.items()}
        self._scenario = dict(scenario_targets or {})
        self._keeper = keeper_id
        self._live: dict[int, Goal] = {}
        self.halted = False

    def apply(self, command: ControlCommand) -> None:
        if command.verb == "halt":
            self.halted = True
        elif command.verb == "resume":
            self.halted = False
        elif command.verb == "goto":
            keeper = command.robot == self._keeper if command.keeper is None else command.keeper
            self._live[command.robot] = Goal(command.x, command.y, command.theta, keeper)
            self.halted = False
        elif command.verb == "release":
            self._live.pop(command.robot, None)

    def goals(self, robot_ids: Sequence[int], referee_command: str | None) -> dict[int, Goal]:
        """The goal of each robot in ``robot_ids``; robots absent from the result hold still."""
        if self.halted:
            return {}
        state = game_state_key(referee_command)
        spots = self._formations.get(state) or self._formations.get("default") or ()
        out: dict[int, Goal] = {}
        for i, rid in enumerate(sorted(robot_ids)):
            keeper = rid == self._keeper
            if rid in self._live:
                out[rid] = self._live[rid]
            elif rid in self._scenario:
                out[rid] = self._scenario[rid]
            elif i < len(spots):
                out[rid] = Goal(spots[i][0], spots[i][1], None, keeper)
        return out

    def live_goals(self) -> dict[int, Goal]:
        return dict(self._live)


def clamp_to_field(goal: Goal, half_length: float, half_width: float, margin: float) -> Goal:
    """The goal moved inside the playing area (less ``margin``), so a formation written for a
    bigger field still sends robots somewhere they can be."""
    x = min(max(goal.x, -half_length + margin), half_length - margin)
    y = min(max(goal.y, -half_width + margin), half_width - margin)
    if x == goal.x and y == goal.y:
        return goal
    return Goal(x, y, goal.theta, goal.keeper)
