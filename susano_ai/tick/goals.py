"""Where each robot should go: formations per game state, scenario targets and live commands.

Precedence, highest first: a live ``halt`` (every robot stops), a live ``goto`` for that robot, the
scenario's target for it, the formation for the current game state. A robot with no goal holds
still. A live ``halt`` holds until ``resume``: no other command lifts it (a ``goto`` that arrives
while halted is kept, and is where that robot goes once resumed; a scenario script's gotos are
commands like any other). Live commands arrive through the control socket as
:class:`ControlCommand` values and are applied at the start of a tick, so a recording that stores
them replays exactly.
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
    # goto only: arm the kicker (a straight kick or a chip at this speed, m/s) and run the
    # dribbler (0..1) on the way; the rules layer disarms them where a rule forbids touching
    kick: float = 0.0
    chip: float = 0.0
    dribbler: float = 0.0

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
            for name in ("kick", "chip", "dribbler"):
                value = getattr(self, name)
                if value:
                    out[name] = value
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
    actions: dict[str, float] = {}
    for name, top in (("kick", 10.0), ("chip", 10.0), ("dribbler", 1.0)):
        value = obj.get(name, 0.0)
        if not _finite(value) or not 0.0 <= float(value) <= top:
            raise ControlParseError(f"{name} must be a number from 0 to {top:g} or absent")
        actions[name] = float(value)
    assert isinstance(x, int | float) and isinstance(y, int | float)
    return ControlCommand(
        verb="goto",
        robot=robot,
        x=float(x),
        y=float(y),
        theta=None if theta is None else float(theta),
        keeper=keeper,
        **actions,
    )


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


# The formation keys a config can define, from the finest to the coarsest: a game state
# (docs/rules.md) looks for its own key first, then the coarser ones, then "default".
FORMATION_KEYS = (
    "default",
    "halt",
    "stop",
    "timeout",
    "running",
    "kickoff",
    "kickoff_ours",
    "kickoff_ours_prepare",
    "kickoff_theirs",
    "kickoff_theirs_prepare",
    "free_kick",
    "free_kick_ours",
    "free_kick_theirs",
    "penalty",
    "penalty_ours",
    "penalty_ours_prepare",
    "penalty_theirs",
    "penalty_theirs_prepare",
    "placement",
    "placement_ours",
    "placement_theirs",
    "keeper",
)


def formation_keys(game_state: str) -> tuple[str, ...]:
    """The formation keys a game state tries, finest first (``default`` is the last resort):
    "kickoff_theirs_prepare" tries kickoff_theirs_prepare, kickoff_theirs, kickoff; a ball
    placement falls back on "stop"."""
    parts = game_state.split("_")
    keys = ["_".join(parts[:n]) for n in range(len(parts), 0, -1)]
    keys = [k for k in keys if k in FORMATION_KEYS]
    if game_state.startswith("placement"):
        keys.append("stop")
    return tuple(dict.fromkeys(keys))


class GoalBook:
    """The goal of every robot, tick by tick."""

    def __init__(
        self,
        formations: Mapping[str, Sequence[tuple[float, float]]],
        scenario_targets: Mapping[int, Goal] | None = None,
        keeper_id: int = 0,
        ball_relative: Sequence[str] = (),
    ) -> None:
        self._formations = {k: tuple(v) for k, v in formations.items()}
        self._relative = frozenset(ball_relative)
        self._scenario = dict(scenario_targets or {})
        self._keeper = keeper_id
        self._live: dict[int, Goal] = {}
        self.halted = False

    def apply(self, command: ControlCommand) -> None:
        """Apply one live command. Only ``halt`` sets ``halted`` and only ``resume`` clears it."""
        if command.verb == "halt":
            self.halted = True
        elif command.verb == "resume":
            self.halted = False
        elif command.verb == "goto":
            keeper = command.robot == self._keeper if command.keeper is None else command.keeper
            self._live[command.robot] = Goal(
                command.x,
                command.y,
                command.theta,
                keeper,
                kick=command.kick,
                chip=command.chip,
                dribbler=command.dribbler,
            )
        elif command.verb == "release":
            self._live.pop(command.robot, None)

    def goals(
        self,
        robot_ids: Sequence[int],
        game_state: str,
        *,
        ball: tuple[float, float] | None = None,
        keeper_id: int | None = None,
    ) -> dict[int, Goal]:
        """The goal of each robot in ``robot_ids``; robots absent from the result hold still.

        The formation is the first of :func:`formation_keys` the config defines, else
        ``default``. Its first spot goes to the keeper, the others to the other robots in id
        order. In a ball-relative formation
        (``goals.ball_relative``, and their finer keys) the spots are offsets from the ball and
        go to the robots other than the keeper; the keeper takes its ``keeper`` spot (or its
        ``default`` one)."""
        if self.halted:
            return {}
        keeper = self._keeper if keeper_id is None else keeper_id
        key = next((k for k in formation_keys(game_state) if k in self._formations), "default")
        spots = self._formations.get(key, ())
        ids = sorted(robot_ids)
        placed: dict[int, tuple[float, float]] = {}
        relative = any(key == r or key.startswith(f"{r}_") for r in self._relative)
        if relative and ball is not None:
            others = [rid for rid in ids if rid != keeper]
            placed = {
                rid: (ball[0] + dx, ball[1] + dy)
                for rid, (dx, dy) in zip(others, spots, strict=False)
            }
            if keeper in ids:
                own = self._formations.get("keeper")
                fixed = own or self._formations.get("default", ())
                index = 0 if own else ids.index(keeper)
                if index < len(fixed):
                    placed[keeper] = fixed[index]
        else:  # the keeper takes the first spot, the others the rest in id order
            order = ([keeper] if keeper in ids else []) + [rid for rid in ids if rid != keeper]
            placed = dict(zip(order, spots, strict=False))
        out: dict[int, Goal] = {}
        for rid in ids:
            if rid in self._live:
                out[rid] = self._live[rid]
            elif rid in self._scenario:
                out[rid] = self._scenario[rid]
            elif rid in placed:
                out[rid] = Goal(placed[rid][0], placed[rid][1], None, rid == keeper)
        return out

    def live_goals(self) -> dict[int, Goal]:
        return dict(self._live)
