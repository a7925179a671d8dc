"""Steps both planner modes share (``planner.py``, the paper's; ``improved.py``): obstacle ids,
the target pushed out of obstacles, the settle rule, the rotation toward the goal heading and the
halt on bad input. Moved here unchanged from ``planner.py`` so that the two modes import them
without importing each other."""

from __future__ import annotations

import math

from ..settings import PlannerSettings
from ..world import RobotState
from .avoidance import Obstacle
from .dpl import wrap_angle
from .speed import approach_cap, eq6_cap
from .types import BodyVelocity, Decision, Goal, Limits, PlannerState

# Offset of own-robot ids among obstacle ids (opponents keep their own ids 0..15).
OWN_ID_OFFSET = 100
# Obstacle id of the ball when Limits.avoid_ball_mm asks to keep away from it.
BALL_ID = -10
# Obstacle ids of the rules' keep-out discs (Limits.keep_out): -20, -21, ...
KEEP_OUT_ID = -20

_ZERO = BodyVelocity(0.0, 0.0, 0.0)


def push_target(
    tx: float, ty: float, rx: float, ry: float, obstacles: list[Obstacle], clearance: float
) -> tuple[float, float]:
    """The target moved radially out to ``clearance`` from every obstacle centre nearer than
    that (toward the robot when the target sits on the centre)."""
    c2 = clearance * clearance
    for ox, oy, _r, _e, _id in obstacles:
        ux = tx - ox
        uy = ty - oy
        d2 = ux * ux + uy * uy
        if d2 >= c2:
            continue
        d = math.sqrt(d2)
        if d < 1e-6:
            ux, uy = rx - ox, ry - oy
            d = math.hypot(ux, uy)
            if d < 1e-6:
                ux, uy, d = -1.0, 0.0, 1.0
        tx = ox + ux / d * clearance
        ty = oy + uy / d * clearance
    return tx, ty


def _settles(
    state: PlannerState, goal: Goal, dist: float, measured: float, settings: PlannerSettings
) -> bool:
    """Step 2: settled on the same goal and not pushed beyond ``settle_release``, or within
    ``settle_distance`` and slower than ``settle_speed`` (commanded and measured)."""
    new_goal = not (abs(goal.x - state.goal_x) <= 1.0 and abs(goal.y - state.goal_y) <= 1.0)
    return (not new_goal and state.settled and dist <= settings.settle_release) or (
        dist <= settings.settle_distance and max(state.speed, measured) < settings.settle_speed
    )


def _hold_still(
    state: PlannerState,
    robot: RobotState,
    goal: Goal,
    tx: float,
    ty: float,
    dist: float,
    cap_rule: float,
    settings: PlannerSettings,
) -> tuple[PlannerState, Decision]:
    """Step 2 for a settled robot: zero velocity; the rotation toward ``goal.theta`` goes on."""
    angular = _angular(goal, robot.theta, settings)
    cap_d = eq6_cap(dist, settings.stop_distance, settings.sp_min)
    cap_a = approach_cap(dist, settings)
    new_state = PlannerState(0.0, 0, state.side, state.blocker_id, goal.x, goal.y, True)
    command = BodyVelocity(0.0, 0.0, angular) if angular else _ZERO
    return new_state, Decision(
        robot.id, tx, ty, dist, -1, 0, math.nan, math.nan, False, cap_d, math.inf,
        cap_rule, 0.0, 0.0, robot.theta, command, True, "", cap_a,
    )  # fmt: skip


def _angular(goal: Goal, theta: float, settings: PlannerSettings) -> float:
    """Rotation toward the goal heading (rad/s), 0 without one."""
    if goal.theta is None or not math.isfinite(goal.theta):
        return 0.0
    w = settings.heading_gain * wrap_angle(goal.theta - theta)
    lim = settings.max_angular
    return max(-lim, min(lim, w))


def checked_inputs(robot: RobotState, goal: Goal, limits: Limits) -> tuple[float, float] | None:
    """The rule cap (at most 1000 m/s) and the measured speed (0 when not finite), or None when
    the robot's pose, the goal or the cap is not a usable number (the robot is then halted)."""
    isfinite = math.isfinite
    cap_rule = limits.speed_cap
    if not (
        isfinite(robot.x)
        and isfinite(robot.y)
        and isfinite(robot.theta)
        and isfinite(goal.x)
        and isfinite(goal.y)
    ) or not (cap_rule >= 0.0):
        return None
    measured = math.hypot(robot.vx, robot.vy)
    return min(cap_rule, 1e3), measured if isfinite(measured) else 0.0


def _halt(
    state: PlannerState, robot: RobotState, goal: Goal, note: str
) -> tuple[PlannerState, Decision]:
    nan = math.nan
    new_state = PlannerState(0.0, 0, state.side, state.blocker_id, goal.x, goal.y, False)
    return new_state, Decision(
        robot.id, goal.x, goal.y, nan, -1, 0, nan, nan, False, nan, nan, 0.0, 0.0, 0.0, nan,
        _ZERO, False, note,
    )  # fmt: skip


def contested(
    obstacles: list[Obstacle], bx: float, by: float, settings: PlannerSettings, extra: float
) -> tuple[list[Obstacle], list[Obstacle]]:
    """Contesting the ball (both modes): the obstacles with the robots within
    ``contest_range`` of the ball (bx, by) shrunk to ``contest_clearance``, their tangent circle
    ``extra`` larger, and the obstacles other than those (a robot handling the ball may come
    that close to them, and its target is not pushed out from them)."""
    c = settings.contest_clearance
    reach2 = settings.contest_range**2
    out: list[Obstacle] = []
    others: list[Obstacle] = []
    for ob in obstacles:
        ox, oy, r, _e, oid = ob
        if oid >= 0 and r > c and (ox - bx) ** 2 + (oy - by) ** 2 < reach2:
            out.append((ox, oy, c, c + extra, oid))
        else:
            out.append(ob)
            others.append(ob)
    return out, others
