"""Where the simulated robots start, and how scripted opponents move (SSL-Vision's frame, mm).

A scenario file (``susano_ai.scenario``, the planner benchmark's format) is in the project's own
frame (own goal at negative x); :func:`to_vision_frame` mirrors it when the own team plays on the
positive half. Only starts and obstacles matter to the simulator: targets are the team AI's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..field import FieldGeometry
from ..scenario import Scenario, ScenarioObstacle, obstacle_position
from ..settings import Side

# t (s since the start of the run) -> (x, y) in mm.
PathFn = Callable[[float], tuple[float, float]]


@dataclass(frozen=True, slots=True)
class RobotStart:
    id: int
    x: float
    y: float
    theta: float = 0.0


@dataclass(frozen=True, slots=True)
class OpponentStart:
    """An opponent: static at (x, y) when ``path`` is None, else scripted along ``path``
    (immovable in collisions either way) unless a simulation-protocol client drives it."""

    id: int
    x: float
    y: float
    theta: float = 0.0
    path: PathFn | None = None


@dataclass(frozen=True, slots=True)
class SimSetup:
    own: tuple[RobotStart, ...] = ()
    opponents: tuple[OpponentStart, ...] = ()
    ball: tuple[float, float] | None = (0.0, 0.0)


def default_setup(count: int, field: FieldGeometry, side: Side) -> SimSetup:
    """``count`` robots per team in two columns 1500 mm either side of the centre line, own
    team on its own half, facing the other team; the ball on the centre spot."""
    sign = -1.0 if side == "negative" else 1.0
    spacing = min(500.0, (field.width - 400.0) / max(1, count))

    def y(i: int) -> float:
        return (i - (count - 1) / 2.0) * spacing

    own = tuple(
        RobotStart(i, sign * 1500.0, y(i), 0.0 if sign < 0 else math.pi) for i in range(count)
    )
    opp = tuple(
        OpponentStart(i, -sign * 1500.0, y(i), math.pi if sign < 0 else 0.0) for i in range(count)
    )
    return SimSetup(own=own, opponents=opp, ball=(0.0, 0.0))


def to_vision_frame(setup: SimSetup, side: Side) -> SimSetup:
    """Convert a setup given in the project's frame to SSL-Vision's frame."""
    if side == "negative":
        return setup

    def flip_path(path: PathFn | None) -> PathFn | None:
        if path is None:
            return None

        def flipped(t: float) -> tuple[float, float]:
            x, y = path(t)
            return -x, -y

        return flipped

    turn = math.pi
    own = tuple(
        RobotStart(r.id, -r.x, -r.y, math.remainder(r.theta + turn, math.tau)) for r in setup.own
    )
    opp = tuple(
        OpponentStart(o.id, -o.x, -o.y, math.remainder(o.theta + turn, math.tau), flip_path(o.path))
        for o in setup.opponents
    )
    ball = None if setup.ball is None else (-setup.ball[0], -setup.ball[1])
    return SimSetup(own=own, opponents=opp, ball=ball)


def setup_from_scenario(scenario: Scenario, side: Side) -> SimSetup:
    """The starts and obstacles of a scenario (project frame) in SSL-Vision's frame; its targets
    are the team AI's business. Moving obstacles follow ``obstacle_position``."""

    def path_of(obstacle: ScenarioObstacle) -> PathFn | None:
        if obstacle.static:
            return None

        def path(t: float) -> tuple[float, float]:
            return obstacle_position(obstacle, t)

        return path

    own = tuple(RobotStart(r.id, r.start[0], r.start[1], r.start_theta) for r in scenario.robots)
    opp = tuple(
        OpponentStart(o.id, o.pos[0], o.pos[1], math.pi, path_of(o)) for o in scenario.obstacles
    )
    return to_vision_frame(SimSetup(own=own, opponents=opp, ball=(0.0, 0.0)), side)
