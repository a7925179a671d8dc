"""Roles each tick: keeper, attacker, defenders, supporters, by cost with hysteresis.

- keeper: the referee's goalkeeper id (GameState.keeper_id), when it is on the field.
- attacker: the field robot that reaches the ball first (:func:`~.geometry.intercept`); the
  one holding the role keeps it unless another gets there ``play.attacker_hysteresis_s`` sooner.
- defenders: ``play.defenders`` of the others (fewer with few robots), those nearest the spot
  in front of our goal, the ones defending last tick first.
- supporters: the rest.

Robots lost from vision are not offered (the tick passes only the fresh ones), so they drop out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ...field import FieldGeometry
from ...settings import PlaySettings
from ...world import BallState, RobotState
from .geometry import T_GRID, intercept, rolled_mm

KEEPER = "keeper"
ATTACKER = "attacker"
DEFENDER = "defender"
SUPPORTER = "supporter"


def time_to_ball(robot: RobotState, ball: BallState, s: PlaySettings, reach: float) -> float:
    """When the robot can first be at the ball (s), with a small cost for turning to it."""
    _, _, t = intercept(
        robot.x, robot.y, ball.x, ball.y, ball.vx, ball.vy, s.robot_speed, s.ball_decel, reach
    )
    bearing = math.atan2(ball.y - robot.y, ball.x - robot.x)
    turn = abs(math.remainder(bearing - robot.theta, math.tau))
    return t + 0.05 * turn


def times_to_ball(
    robots: Sequence[RobotState], ball: BallState, s: PlaySettings, reach: float
) -> list[float]:
    """:func:`time_to_ball` for many robots at once (numpy over robots and times)."""
    rows = np.array([(r.x, r.y, r.theta) for r in robots], dtype=float).reshape(-1, 3)
    rx, ry, th = rows[:, 0], rows[:, 1], rows[:, 2]
    speed = math.hypot(ball.vx, ball.vy)
    if speed < 1e-6:
        px, py = np.array([ball.x]), np.array([ball.y])
    else:
        d = rolled_mm(speed, s.ball_decel, T_GRID)
        px, py = ball.x + ball.vx / speed * d, ball.y + ball.vy / speed * d
    # t_robot = max(hypot(px - rx, py - ry) - reach, 0) / speed + 0.2, shaped (R, T): each
    # step into the one array (the same operations, fewer arrays made)
    t_robot = px[None, :] - rx[:, None]
    np.hypot(t_robot, py[None, :] - ry[:, None], out=t_robot)
    t_robot -= reach
    np.maximum(t_robot, 0.0, out=t_robot)
    t_robot /= s.robot_speed * 1e3
    t_robot += 0.2
    if speed < 1e-6:
        t = t_robot[:, 0]
    else:
        ok = t_robot <= T_GRID[None, :]
        first = ok.argmax(axis=1)
        t = np.where(ok.any(axis=1), T_GRID[first], t_robot[:, -1])
    bearing = np.arctan2(ball.y - ry, ball.x - rx)
    turn = np.abs(np.remainder(bearing - th + math.pi, math.tau) - math.pi)
    return list((t + 0.05 * turn).tolist())


def assign_roles(
    robots: Sequence[RobotState],
    keeper_id: int,
    ball: BallState | None,
    previous: Mapping[int, str],
    field: FieldGeometry,
    s: PlaySettings,
    *,
    no_attacker: frozenset[int] = frozenset(),
) -> dict[int, str]:
    """A role for every robot in ``robots`` (ordered by id)."""
    roles: dict[int, str] = {}
    field_robots = [r for r in robots if r.id != keeper_id]
    if any(r.id == keeper_id for r in robots):
        roles[keeper_id] = KEEPER
    if not field_robots:
        return roles
    rest = list(field_robots)
    if ball is not None:
        reach = s.mouth_mm + field.ball_radius
        cands = [r for r in field_robots if r.id not in no_attacker] or field_robots
        times = dict(zip((r.id for r in cands), times_to_ball(cands, ball, s, reach), strict=True))
        best = min(cands, key=lambda r: (times[r.id], r.id)).id
        held = [rid for rid, role in previous.items() if role == ATTACKER and rid in times]
        if held and times[held[0]] <= times[best] + s.attacker_hysteresis_s:
            best = held[0]
        roles[best] = ATTACKER
        rest = [r for r in field_robots if r.id != best]
    n_def = min(s.defenders, max(len(rest) - 1, 0)) if len(rest) > 1 else 0
    gx = -field.half_length + field.penalty_depth + 400.0

    def cost(r: RobotState) -> tuple[float, int]:
        d = math.hypot(r.x - gx, r.y)
        return (d - (800.0 if previous.get(r.id) == DEFENDER else 0.0), r.id)

    for r in sorted(rest, key=cost)[:n_def]:
        roles[r.id] = DEFENDER
    for r in rest:
        roles.setdefault(r.id, SUPPORTER)
    return roles
