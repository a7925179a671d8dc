"""A scenario as a script of live commands: targets, waypoints in turn, timed targets.

The script speaks only :class:`ControlCommand`: a goto for each robot at the start (its first
waypoint, or its target), the next point once the planner reports the robot settled on the
current one, and each timed target when its time comes. The daemon applies these like commands
from the control socket, so they are recorded on the control channel and a replay re-applies them
exactly; like those, they never lift a live ``halt`` (only ``resume`` does). Pure: it is told the
time since the start and the tick's decisions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..planner.types import Decision
from ..scenario import Scenario, ScenarioRobot
from .goals import ControlCommand

# A decision settled within this distance of the commanded point counts as "there" (mm); the
# planner may have moved a target that is too close to an obstacle, so allow for that.
ARRIVED_MM = 250.0


@dataclass
class _Robot:
    spec: ScenarioRobot
    points: list[tuple[float, float]]  # still to visit; points[0] is the current goal
    schedule: list[tuple[float, float, float]] = field(default_factory=list)


class ScenarioScript:
    def __init__(self, scenario: Scenario) -> None:
        self._robots = {
            r.id: _Robot(r, [*r.waypoints, r.target], list(r.schedule)) for r in scenario.robots
        }

    def start(self) -> list[ControlCommand]:
        """The gotos of the first tick."""
        return [self._goto(r) for r in self._robots.values()]

    def step(self, elapsed_s: float, decisions: Sequence[Decision]) -> list[ControlCommand]:
        """Commands to apply at the next tick, given this tick's time and decisions."""
        out: list[ControlCommand] = []
        settled = {d.robot_id: d for d in decisions if d.settled}
        for rid, r in self._robots.items():
            if r.schedule and r.schedule[0][0] <= elapsed_s:
                _, x, y = r.schedule.pop(0)
                r.points = [(x, y)]
                out.append(self._goto(r))
                continue
            d = settled.get(rid)
            if d is not None and len(r.points) > 1:
                gx, gy = r.points[0]
                if math.hypot(d.target_x - gx, d.target_y - gy) <= ARRIVED_MM:
                    r.points.pop(0)
                    out.append(self._goto(r))
        return out

    def _goto(self, r: _Robot) -> ControlCommand:
        x, y = r.points[0]
        last = len(r.points) == 1
        return ControlCommand(
            "goto",
            robot=r.spec.id,
            x=x,
            y=y,
            theta=r.spec.target_theta if last else None,
            keeper=r.spec.keeper,
        )
