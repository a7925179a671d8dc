"""What the game state allows: the referee command turned into motion limits.

HALT: no robot may move. STOP (and ball placement, goals, free kicks before the ball is in play):
every robot under 1.5 m/s (``safety.stop_speed``, 1.4 by default for a margin) and 500 mm from the
ball, 200 mm from the opponent defense area. Anything else: the planner's own limits.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..planner.types import Limits

_STOP_LIKE = frozenset(
    {
        "STOP",
        "BALL_PLACEMENT_YELLOW",
        "BALL_PLACEMENT_BLUE",
        "GOAL_YELLOW",
        "GOAL_BLUE",
        "DIRECT_FREE_YELLOW",
        "DIRECT_FREE_BLUE",
        "INDIRECT_FREE_YELLOW",
        "INDIRECT_FREE_BLUE",
        "PREPARE_KICKOFF_YELLOW",
        "PREPARE_KICKOFF_BLUE",
        "PREPARE_PENALTY_YELLOW",
        "PREPARE_PENALTY_BLUE",
    }
)


@dataclass(frozen=True, slots=True)
class RuleState:
    halt: bool
    limits: Limits


def rule_state(referee_command: str | None, sp_max: float, stop_speed: float) -> RuleState:
    if referee_command == "HALT":
        return RuleState(True, Limits(speed_cap=0.0))
    if referee_command in _STOP_LIKE:
        return RuleState(
            False,
            Limits(
                speed_cap=min(stop_speed, sp_max), avoid_ball_mm=500.0, avoid_opponent_area_mm=200.0
            ),
        )
    return RuleState(False, Limits(speed_cap=sp_max))
