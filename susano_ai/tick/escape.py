"""Leaving a keep-out disc the straight way: a robot that stands inside one of the rules' discs
(the ball's 500 mm in STOP or at their free kick, the centre circle at their kick-off, the
clear distance round the ball at a penalty) drives
straight at the way out that the rules layer chose (``constraints.legal_goal`` picks one whose
straight way passes clear of the robots ahead), without the planner's avoidance.

Why not the planner: inside the disc the robot is already breaking the rule, and every tick
there counts (RULES.md: 2 s of grace in STOP). The planner's avoidance, among the opponents that
ring the ball at their own distance, found both sides closed and waited there, or went round
a robot by the side that led back toward the ball. Out here a touch at low speed is no foul:
the speed stays under ``ESCAPE_SPEED``, and the crash caps of the planner (the closing speed
along the centre line toward each opponent, and keeping under an opponent that comes in fast)
hold as everywhere else. Pure and deterministic, like the planner it stands in for.
"""

from __future__ import annotations

import math

from ..planner.improved import Body, crash_cap
from ..planner.planner import yield_cap
from ..planner.speed import ramp
from ..planner.types import BodyVelocity, Decision, Goal, Limits, PlannerState
from ..settings import PlannerSettings
from ..world import RobotState, WorldState
from .constraints import Disc

# The speed (m/s) a robot leaves a disc at: fast enough to be out well inside the grace
# (a robot at the ball is 590 mm from the way out: about 0.7 s), slow enough that a touch with
# a robot that stands in the way is no crash and that it is well under the STOP limit (1.5).
ESCAPE_SPEED = 1.0
# Near the way-out point the speed falls to reach it at rest: sqrt(2 a d), a in m/s^2.
ESCAPE_BRAKE = 2.0


def plan_escape(
    state: PlannerState,
    robot: RobotState,
    goal: Goal,
    world: WorldState,
    disc: Disc,
    limits: Limits,
    settings: PlannerSettings,
) -> tuple[PlannerState, Decision]:
    """One tick of leaving ``disc`` toward ``goal`` (the rules layer's way out), as
    ``planner.plan`` returns it: the next state (its ramp goes on when the planner takes over
    again outside) and the decision, its note naming the disc."""
    dx = goal.x - robot.x
    dy = goal.y - robot.y
    dist = math.hypot(dx, dy)
    if dist > 1e-6:
        hx, hy = dx / dist, dy / dist
    else:  # on the way-out point already: straight away from the disc's centre
        ox, oy = robot.x - disc.x, robot.y - disc.y
        n = math.hypot(ox, oy)
        hx, hy = (ox / n, oy / n) if n > 1e-6 else (1.0, 0.0)
    cap_d = math.sqrt(2.0 * ESCAPE_BRAKE * dist * 1e-3)
    bodies = _opponent_bodies(world, settings.crash_speed)
    cap_x = min(
        crash_cap(robot.x, robot.y, hx, hy, bodies, settings),
        yield_cap(robot.x, robot.y, robot.vx, robot.vy, bodies, settings),
    )
    cap_rule = limits.speed_cap
    sp_max = max(min(ESCAPE_SPEED, cap_d, cap_rule), 0.0)
    prev = state.speed if math.isfinite(state.speed) else 0.0
    speed = max(min(ramp(prev, sp_max, settings), cap_x, sp_max), 0.0)
    vx = speed * hx
    vy = speed * hy
    ct = math.cos(robot.theta)
    st = math.sin(robot.theta)
    command = BodyVelocity(vx * ct + vy * st, vy * ct - vx * st, 0.0)
    new_state = PlannerState(speed, state.cycles + 1, 0, -1, goal.x, goal.y, False)
    decision = Decision(
        robot.id,
        goal.x,
        goal.y,
        dist,
        -1,
        0,
        math.nan,
        math.nan,
        False,
        cap_d,
        math.inf,
        cap_rule,
        sp_max,
        speed,
        math.atan2(hy, hx),
        command,
        False,
        note=f"escape {disc.name}: the straight way out{'; crash cap' if cap_x < sp_max else ''}",
    )
    return new_state, decision


def _opponent_bodies(world: WorldState, at_contact: float) -> list[Body]:
    """The opponents as the crash caps see them: centre (mm), velocity (m/s), the closing
    speed allowed at a touch."""
    out: list[Body] = []
    for r in world.opponents:
        vx, vy = (r.vx, r.vy) if math.isfinite(r.vx) and math.isfinite(r.vy) else (0.0, 0.0)
        out.append((r.x, r.y, vx, vy, at_contact))
    return out
