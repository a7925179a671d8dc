"""Skills: what one robot does with its role this tick, each a small pure state machine.

A skill takes the world, its robot, its parameters and the phase it was in last tick, and
returns an :class:`Act`: the :class:`~susano_ai.planner.types.Goal` (pose plus kick, chip and
dribbler intents), the skill's name, its new phase and its target point (for the record and
``/scene``). The rules layer then makes the goal legal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ...field import FieldGeometry
from ...planner.types import Goal
from ...settings import PlaySettings
from ...world import BallState, RobotState
from ..constraints import in_goal_frame, surface_box
from .geometry import intercept, unit, wrap

BALL_MOVING = 0.3  # m/s: slower than this the ball counts as lying
WALL_NEAR_MM = 200.0  # a ball this near a side of the placer's box lies by that wall
CARRY_LEAD_MM = 450.0  # a placer carrying the ball aims at most this far ahead of itself
# The keeper's clearance (clear_heading): the ways tried round straight away from the goal (rad),
# at most this far off the field's length (rad), kept free this far ahead and aside (mm)
CLEAR_TURNS = (0.0, 0.35, -0.35, 0.7, -0.7, 1.05, -1.05)
CLEAR_MAX = 1.4
CLEAR_RANGE_MM = 1100.0
CLEAR_GAP_MM = 250.0


@dataclass(frozen=True, slots=True)
class Act:
    goal: Goal
    skill: str
    phase: str
    target: tuple[float, float]


@dataclass(frozen=True, slots=True)
class Ctx:
    """What every skill may read: the field, the ball, the layer's settings and the planner's
    heading gain (to keep a dribbling turn under its rate)."""

    field: FieldGeometry
    ball: BallState
    settings: PlaySettings
    heading_gain: float

    @property
    def mouth(self) -> float:
        """Robot centre to ball centre with the ball at the mouth (mm)."""
        return self.settings.mouth_mm + self.field.ball_radius

    @property
    def ball_speed(self) -> float:
        return math.hypot(self.ball.vx, self.ball.vy)


def go_to(
    x: float, y: float, theta: float | None, *, keeper: bool = False, kicker: bool = False
) -> Act:
    """Go to a pose (the formations' behaviour)."""
    return Act(Goal(x, y, theta, keeper, kicker), "goto", "drive", (x, y))


def face(robot: RobotState, x: float, y: float) -> float:
    return math.atan2(y - robot.y, x - robot.x)


def holds_ball(ctx: Ctx, robot: RobotState, slack: float = 30.0) -> bool:
    """The ball lies at the robot's mouth (within ``slack`` mm of the point in front of it)."""
    mx = robot.x + ctx.mouth * math.cos(robot.theta)
    my = robot.y + ctx.mouth * math.sin(robot.theta)
    return math.hypot(ctx.ball.x - mx, ctx.ball.y - my) < slack


def kick_tolerance(distance: float, half_width: float) -> float:
    """The heading error (rad) small enough for a target ``half_width`` wide at ``distance``."""
    return max(0.02, 0.5 * math.atan2(max(half_width, 1.0), max(distance, 1.0)))


def get_ball(
    ctx: Ctx,
    robot: RobotState,
    aim: tuple[float, float],
    phase: str,
    *,
    kick: float = 0.0,
    chip: float = 0.0,
    tolerance: float = 0.05,
    keeper: bool = False,
    kicker: bool = False,
    name: str = "",
) -> Act:
    """Get the ball and, with ``kick`` or ``chip`` set, kick it at ``aim`` (``name``: the
    skill's name in the record, by default get_ball, kick or chip).

    Phases: ``intercept`` (a ball rolling toward the robot: stand on its path where the robot
    first reaches it, facing it, dribbler on), ``around`` (the ball between the robot and the
    point behind it: a waypoint beside the ball, so the robot never pushes it away on the way),
    ``approach`` (to the point ``behind_mm`` behind the ball on the line from ``aim``, facing
    ``aim``), ``push`` (lined up: drive into the ball with the dribbler on; the kicker is armed
    once the heading error is under ``tolerance``), ``turn`` (the ball at the mouth but the
    heading far off: turn with it, :func:`dribble_turn`).
    """
    s = ctx.settings
    b = ctx.ball
    bx, by = b.x, b.y
    name = name or ("chip" if chip else ("kick" if kick else "get_ball"))
    if ctx.ball_speed > BALL_MOVING:
        ix, iy, _ = intercept(
            robot.x, robot.y, bx, by, b.vx, b.vy, s.robot_speed, s.ball_decel, ctx.mouth
        )
        toward = b.vx * (robot.x - bx) + b.vy * (robot.y - by) > 0.0
        if toward and ctx.ball_speed > 1.0:  # it comes: wait on its path where it is nearest
            spot = (robot.x, robot.y)
            return receive(ctx, robot, spot, keeper=keeper, kicker=kicker, name=name)
        bx, by = ix, iy  # chase: go for where it will be
    dx, dy = unit(aim[0] - bx, aim[1] - by)
    ang = math.atan2(dy, dx)
    herr = abs(wrap(ang - robot.theta))
    if holds_ball(ctx, robot) and herr > 0.35:
        return dribble_turn(ctx, robot, ang, name=name, keeper=keeper, kicker=kicker)
    rx, ry = robot.x - bx, robot.y - by
    along = rx * dx + ry * dy  # < 0: behind the ball
    lat = dx * ry - dy * rx  # left of the kick line > 0
    in_line = along < -(ctx.mouth - 25.0) and along > -(s.behind_mm + 120.0)
    if phase == "push":
        keep = in_line and abs(lat) < 60.0 and herr < 0.4
    else:
        keep = in_line and abs(lat) < 30.0 and herr < 0.15
    if keep or (phase in ("push", "turn") and holds_ball(ctx, robot, 40.0)):
        armed = herr < tolerance
        goal = Goal(
            bx + dx * 80.0,
            by + dy * 80.0,
            ang,
            keeper,
            kicker,
            kick=kick if armed else 0.0,
            chip=chip if armed else 0.0,
            dribbler=1.0,
        )
        return Act(goal, name, "push", aim)
    clear = ctx.field.robot_radius + ctx.field.ball_radius + 60.0
    rd = math.hypot(rx, ry)
    if kicker and 1.0 < rd < clear - 20.0 and ctx.ball_speed <= BALL_MOVING:
        # a restart's kicker by the ball but not lined up (after placing it): straight out
        # first, so going round does not drag it (a drag puts it in play, the next touch is a
        # double touch)
        ox, oy = bx + rx / rd * (clear + 20.0), by + ry / rd * (clear + 20.0)
        return Act(Goal(ox, oy, robot.theta, keeper, kicker), name, "back_off", aim)
    px, py = bx - dx * s.behind_mm, by - dy * s.behind_mm
    # does the straight way to the point behind pass the ball?
    sx, sy = px - robot.x, py - robot.y
    ll = sx * sx + sy * sy
    f = 0.0 if ll < 1e-9 else max(0.0, min(1.0, ((bx - robot.x) * sx + (by - robot.y) * sy) / ll))
    gap = math.hypot(robot.x + f * sx - bx, robot.y + f * sy - by)
    if gap < clear and along > -s.behind_mm * 0.5:
        side = 1.0 if lat >= 0.0 else -1.0
        off = clear + 140.0
        wx = bx - dx * s.behind_mm * 0.5 - dy * side * off
        wy = by - dy * s.behind_mm * 0.5 + dx * side * off
        return Act(Goal(wx, wy, ang, keeper, kicker), name, "around", aim)
    return Act(Goal(px, py, ang, keeper, kicker), name, "approach", aim)


def dribble_turn(
    ctx: Ctx,
    robot: RobotState,
    heading: float,
    *,
    name: str = "dribble",
    keeper: bool = False,
    kicker: bool = False,
) -> Act:
    """Turn with the ball at the mouth: dribbler on, the goal heading stepped so the planner's
    turn rate (heading gain times error) stays under ``play.dribble_turn_rate``."""
    step = ctx.settings.dribble_turn_rate / max(ctx.heading_gain, 1e-6)
    err = wrap(heading - robot.theta)
    theta = robot.theta + max(-step, min(step, err))
    goal = Goal(robot.x, robot.y, wrap(theta), keeper, kicker, dribbler=1.0)
    return Act(goal, name, "turn", (ctx.ball.x, ctx.ball.y))


def receive(
    ctx: Ctx,
    robot: RobotState,
    spot: tuple[float, float],
    *,
    keeper: bool = False,
    kicker: bool = False,
    name: str = "receive",
) -> Act:
    """Receive: on the ball's path (the point of it nearest ``spot`` when the ball rolls,
    else ``spot``), facing the ball, dribbler on."""
    b = ctx.ball
    speed = ctx.ball_speed
    if speed > BALL_MOVING:
        ux, uy = b.vx / speed, b.vy / speed
        t = max(0.0, (spot[0] - b.x) * ux + (spot[1] - b.y) * uy)
        x, y = b.x + ux * t, b.y + uy * t
        theta = math.atan2(-uy, -ux)
        phase = "on_path"
    else:
        x, y = spot
        theta = math.atan2(b.y - y, b.x - x)
        phase = "wait"
    return Act(Goal(x, y, theta, keeper, kicker, dribbler=1.0), name, phase, (x, y))


def keeper(
    ctx: Ctx,
    robot: RobotState,
    phase: str,
    *,
    may_clear: bool,
    others: Sequence[tuple[float, float]] = (),
) -> Act:
    """Keep goal: on the arc of ``play.keeper_arc_mm`` about the goal centre between ball and
    goal (``guard``); to where a ball rolling at the goal crosses the keeper's line (``block``);
    a ball lying in our defense area is cleared away from the goal (``clear``, when
    ``may_clear``), by a way that ``others`` (the other robots' centres) leave open
    (:func:`clear_heading`)."""
    f = ctx.field
    b = ctx.ball
    gx = -f.half_length
    area = f.own_penalty_area()
    if b.vx < -0.5:
        line_x = max(min(robot.x, gx + f.penalty_depth - 150.0), gx + f.robot_radius)
        t = (line_x - b.x) / b.vx
        y_goal = b.y + b.vy * (gx - b.x) / b.vx
        if t > 0.0 and abs(y_goal) < f.goal_width / 2.0 + 250.0:
            y = b.y + b.vy * t
            lim = f.goal_width / 2.0
            y = max(-lim, min(lim, y))
            theta = math.atan2(b.y - y, b.x - line_x)
            return Act(Goal(line_x, y, theta, True), "keeper", "block", (line_x, y))
    inside = area.x_min <= b.x <= area.x_max and area.y_min <= b.y <= area.y_max
    if may_clear and inside and ctx.ball_speed < 0.5:
        # away from the goal centre: the keeper, between the ball and the goal, is mostly
        # behind the ball for that already (the rules give it 5 s to get it out)
        a = clear_heading(b.x, b.y, gx, robot.theta, others)
        aim = (b.x + math.cos(a) * 3000.0, b.y + math.sin(a) * 3000.0)
        act = get_ball(ctx, robot, aim, phase, kick=4.0, tolerance=0.3, keeper=True)
        return Act(act.goal, "keeper", f"clear_{act.phase}", act.target)
    ang = math.atan2(b.y, b.x - gx)
    ang = max(-1.3, min(1.3, ang))
    r = ctx.settings.keeper_arc_mm
    x, y = gx + r * math.cos(ang), r * math.sin(ang)
    theta = math.atan2(b.y - y, b.x - x)
    return Act(Goal(x, y, theta, True), "keeper", "guard", (x, y))


def defend(ctx: Ctx, robot: RobotState, threat: tuple[float, float], slot: int, of: int) -> Act:
    """Block the shot line from ``threat`` to our goal centre: stand on it just outside the
    defense area (the rules' 140 mm plus 150), side by side with the ``of`` defenders."""
    f = ctx.field
    gx = -f.half_length
    tx, ty = threat
    ux, uy = unit(tx - gx, ty)
    hx = f.penalty_depth + 300.0
    hy = f.penalty_width / 2.0 + 300.0
    # the line leaves the grown area box through its front or its side
    s_front = hx / ux if ux > 1e-6 else math.inf
    s_side = hy / abs(uy) if abs(uy) > 1e-6 else math.inf
    s = min(s_front, s_side, max(math.hypot(tx - gx, ty) - 300.0, 0.0))
    s = max(s, min(s_front, s_side))  # never inside the area
    cx, cy = gx + ux * s, uy * s
    off = (slot - (of - 1) / 2.0) * (2.0 * f.robot_radius + 30.0)
    x, y = cx - uy * off, cy + ux * off
    theta = math.atan2(ty - y, tx - x)
    return Act(Goal(x, y, theta), "defend", "block", (x, y))


def mark(ctx: Ctx, robot: RobotState, opp: RobotState) -> Act:
    """Mark an opponent receiver: stand between it and the ball, 350 mm from it."""
    b = ctx.ball
    ux, uy = unit(b.x - opp.x, b.y - opp.y)
    x, y = opp.x + ux * 350.0, opp.y + uy * 350.0
    theta = math.atan2(b.y - y, b.x - x)
    return Act(Goal(x, y, theta), "mark", "cover", (opp.x, opp.y))


def place(
    ctx: Ctx,
    robot: RobotState,
    spot: tuple[float, float],
    phase: str,
    ticks: int,
) -> Act:
    """Our ball placement: ``fetch`` the ball (dribbler on) from the side away from ``spot``,
    or from the spot's side when the robot cannot get behind it (the ball by a wall; the placer
    may use the boundary: :func:`~susano_ai.tick.constraints.surface_box`), ``carry`` it with
    the dribbler until it lies within ``play.placement_tolerance_mm`` of ``spot`` (pushed
    ahead, or pulled back without turning), ``release`` (dribbler off, still) for a few
    ticks, then ``leave`` straight back to ``play.placement_leave_mm`` from the ball."""
    s = ctx.settings
    b = ctx.ball
    off = math.hypot(b.x - spot[0], b.y - spot[1])
    if phase in ("release", "leave") and off < 150.0:
        if phase == "release" and ticks < 20:
            goal = Goal(robot.x, robot.y, robot.theta, True, True)
            return Act(goal, "place", "release", spot)
        ux, uy = math.cos(robot.theta), math.sin(robot.theta)
        x, y = b.x - ux * s.placement_leave_mm, b.y - uy * s.placement_leave_mm
        return Act(Goal(x, y, robot.theta, True, True), "place", "leave", spot)
    if off < s.placement_tolerance_mm and ctx.ball_speed < 0.2 and phase == "carry":
        goal = Goal(robot.x, robot.y, robot.theta, True, True)
        return Act(goal, "place", "release", spot)
    if phase == "carry" and holds_ball(ctx, robot, 45.0):
        ux, uy = math.cos(robot.theta), math.sin(robot.theta)
        x, y = spot[0] - ux * ctx.mouth, spot[1] - uy * ctx.mouth
        # pushing ahead: turn toward the spot while far; pulling back: never turn
        ahead = ux * (spot[0] - robot.x) + uy * (spot[1] - robot.y) > 0.0
        theta = robot.theta
        if ahead and off > 300.0:
            theta = math.atan2(spot[1] - robot.y, spot[0] - robot.x)
        # the goal at most CARRY_LEAD_MM ahead: the planner's distance cap then carries the ball
        # at about 1.1 m/s (carried at up to 3 m/s, a swerve or a brake lost it in matches)
        gx, gy = x - robot.x, y - robot.y
        lead = math.hypot(gx, gy)
        if lead > CARRY_LEAD_MM:
            x, y = robot.x + gx / lead * CARRY_LEAD_MM, robot.y + gy / lead * CARRY_LEAD_MM
        return Act(Goal(x, y, theta, True, True, dribbler=1.0), "place", "carry", spot)
    dx, dy = unit(spot[0] - b.x, spot[1] - b.y) if off >= 1.0 else (1.0, 0.0)
    bx_, by_ = b.x - dx * (s.behind_mm + 60.0), b.y - dy * (s.behind_mm + 60.0)
    box = surface_box(ctx.field)
    if not (box.x_min <= bx_ <= box.x_max and box.y_min <= by_ <= box.y_max) or in_goal_frame(
        ctx.field, bx_, by_
    ):
        # no room behind it (off the surface, or in a goal: traced, a ball before their goal
        # line had the placer wait 30 s for a point in the goal): fetch it from the field's
        # side, facing the wall (straight at the wall it lies by, where the robot's mouth
        # reaches it inside the box; else from the spot's side), then pull it
        wx = _wall_side(b.x, box.x_min, box.x_max)
        wy = _wall_side(b.y, box.y_min, box.y_max)
        dx, dy = unit(wx, wy) if wx or wy else (-dx, -dy)
    aim = (b.x + dx * 1000.0, b.y + dy * 1000.0)
    act = get_ball(ctx, robot, aim, phase, keeper=True)
    # pulling the ball back starts only with the ball right at the mouth (the dribbler has it):
    # by a wall the robot creeps in the last millimetres, and a pull begun short of the ball
    # leaves it there
    pull = dx * (spot[0] - b.x) + dy * (spot[1] - b.y) < 0.0
    if act.phase == "push" and holds_ball(ctx, robot, 5.0 if pull else 25.0):
        return Act(act.goal, "place", "carry", spot)
    goal = Goal(act.goal.x, act.goal.y, act.goal.theta, True, True, dribbler=act.goal.dribbler)
    return Act(goal, "place", act.phase, spot)


def clear_heading(
    bx: float, by: float, gx: float, heading: float, others: Sequence[tuple[float, float]]
) -> float:
    """The way the keeper clears a ball at (bx, by) (rad): straight away from the goal centre
    (``gx``, 0), or up to ``CLEAR_TURNS`` round from it (never more than ``CLEAR_MAX`` off the
    field's length), a way on which no robot of ``others`` stands within ``CLEAR_RANGE_MM``
    ahead and ``CLEAR_GAP_MM`` aside; of those the nearest to the keeper's ``heading`` (it
    is lined up for it already: the choice holds while the keeper turns to it), straight away
    when every way is blocked. (Traced: a clearance at 4 m/s straight away hit our own robot
    that an opponent had pushed into the defense area, a penalty.)"""
    a0 = math.atan2(by, bx - gx)
    best = a0
    best_turn = math.inf
    for t in CLEAR_TURNS:
        a = a0 + t
        if abs(a) > CLEAR_MAX and t != 0.0:
            continue
        ux, uy = math.cos(a), math.sin(a)
        blocked = False
        for ox, oy in others:
            along = (ox - bx) * ux + (oy - by) * uy
            if 0.0 < along < CLEAR_RANGE_MM and abs((oy - by) * ux - (ox - bx) * uy) < CLEAR_GAP_MM:
                blocked = True
                break
        turn = abs(wrap(a - heading))
        if not blocked and turn < best_turn:
            best, best_turn = a, turn
    return best


def _wall_side(v: float, lo: float, hi: float) -> float:
    """+1 or -1: ``v`` (the ball's coordinate) lies within ``WALL_NEAR_MM`` of the box's upper
    or lower side, 0: of neither."""
    if v > hi - WALL_NEAR_MM:
        return 1.0
    if v < lo + WALL_NEAR_MM:
        return -1.0
    return 0.0
