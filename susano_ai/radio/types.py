"""A command for one robot, as the team AI decides it and the radio payload carries it, and the
radio link's status as every tick record holds it."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class RobotCommand:
    """Body velocity in the robot's own frame: ``forward`` and ``left`` m/s, ``angular`` rad/s
    counter-clockwise. ``kick`` and ``chip`` are kick speeds (m/s, 0 = none), ``dribbler`` a
    fraction 0..1. ``stop`` asks the robot to brake to rest whatever the velocity says."""

    id: int
    forward: float = 0.0
    left: float = 0.0
    angular: float = 0.0
    kick: float = 0.0
    chip: float = 0.0
    dribbler: float = 0.0
    stop: bool = False

    @staticmethod
    def halt(robot_id: int) -> RobotCommand:
        return RobotCommand(id=robot_id, stop=True)


@dataclass(frozen=True, slots=True)
class LinkStatus:
    """A snapshot of the radio link: ``backend`` ("xbee", "sim", "grsim", "none", "replay"),
    ``state`` ("open", "opening", "down", "failing", "disabled"), monotonic ``counters``, and a
    human ``detail`` (module identity or the last error; not recorded)."""

    backend: str = "none"
    state: str = ""
    counters: Mapping[str, int] = field(default_factory=dict)
    detail: str = ""
