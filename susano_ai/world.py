"""The tracked world as the rest of the team AI sees it.

Units: positions mm, angles rad, velocities m/s (numerically mm/ms), angular rate rad/s, times ns.
Frame: the project's own (own goal at negative x, see ``susano_ai.field``); team colour and playing
side are normalised once, by the tracker.
"""

from __future__ import annotations

from dataclasses import dataclass

from .field import FieldGeometry


@dataclass(frozen=True, slots=True)
class RobotState:
    id: int
    x: float
    y: float
    theta: float
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0
    last_seen_ns: int = 0


@dataclass(frozen=True, slots=True)
class BallState:
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    last_seen_ns: int = 0


@dataclass(frozen=True, slots=True)
class WorldState:
    """The world predicted to time ``t_ns`` (the injected clock's time base)."""

    t_ns: int
    own: tuple[RobotState, ...]
    opponents: tuple[RobotState, ...]
    ball: BallState | None
    field: FieldGeometry

    def own_robot(self, robot_id: int) -> RobotState | None:
        for robot in self.own:
            if robot.id == robot_id:
                return robot
        return None
