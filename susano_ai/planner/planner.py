"""The per-robot planning step: DPL avoidance, speed ramp, turning cap and rule cap.

``plan`` is pure and deterministic: the same inputs give the same outputs, no I/O, no clock.
One call per robot per 16 ms tick; the returned PlannerState goes into the next call.

Order of one step:
1. Obstacles and target: every other robot, a moving one where it will be when this robot
   passes it (``obstacles_for``, ``predict_horizon_s``); the goal, moved out of any penalty area
   the robot may not enter (``penalty.py``) and out to ``target_clearance`` from any obstacle
   centre closer than that (``_target_and_obstacles``).
2. Settle: within ``settle_distance`` of the target and slower than ``settle_speed`` (the last
   commanded speed and the measured speed) the robot is settled and is commanded zero; it stays
   settled until pushed further than ``settle_release`` or given a new goal (``_settles``).
3. Avoidance (``avoidance.py``): blocker, side (with hysteresis), TTP; the direction of travel,
   through the heading guard (``_guarded_heading``, which also gives the closing cap).
4. Speed: caps Eq. 6 (distance to the final target) or the final-approach cap, whichever is
   larger; Eq. 18 on the circle through robot, TTP and target (floored at
   ``turning_cap_floor``, ``_turning_cap``); the closing cap; SP_max; the rule cap. SP0 is held
   ``sp0_cycles`` ticks when starting from rest, then Eqs. 7-8 ramp toward the smallest cap
   (``_ramped_speed``). The rule cap (Limits.speed_cap) is applied last and is never exceeded.
5. Command: the speed along the direction of travel, turned into the ROBOT frame with
   ``robot.theta``; rotation toward ``goal.theta`` (gain ``heading_gain``, limit ``max_angular``),
   or none when the goal has no heading.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

from ..field import FieldGeometry
from ..settings import PlannerSettings
from ..world import RobotState, WorldState
from .avoidance import (
    STRAIGHT,
    Avoidance,
    Obstacle,
    avoid,
    braking_horizon,
    closing_cap,
    guard_heading_near,
    virtual_obstacles,
)
from .improved import CONTACT_MM, Body, crash_cap, plan_improved
from .penalty import PenaltyZone, move_target_out, penalty_zones, zones_to_keep
from .speed import approach_cap, eq6_cap, eq18_cap, ramp, turn_radius
from .steps import (
    BALL_ID,
    KEEP_OUT_ID,
    OWN_ID_OFFSET,
    _angular,
    _halt,
    _hold_still,
    _settles,
    checked_inputs,
    contested,
    push_target,
)
from .types import BodyVelocity, Decision, Goal, Limits, PlannerState

# the shared steps stay importable from here, where they were
__all__ = [
    "BALL_ID",
    "KEEP_OUT_ID",
    "OWN_ID_OFFSET",
    "Approach",
    "obstacles_for",
    "plan",
    "push_target",
]

# The yield cap (yield_cap): an opponent faster than crash_speed on a course that passes within
# this of a touch (mm: wide, it may turn; traced, one chasing the ball beside ours, its course
# passing 4 mm clear of a touch, turned into it: a drawn crash) within this long (s), makes this
# robot keep this much under the opponent's speed (m/s: the rule's 0.3 for a drawn crash, plus
# a margin for tracking noise).
YIELD_HORIZON_S = 0.8
YIELD_MISS_MM = 150.0
YIELD_BELOW = 0.5


class Approach(NamedTuple):
    """This robot going straight: from (x, y) along the unit vector (ux, uy) at ``speed`` mm/s,
    for at most ``horizon_s`` seconds (the prediction horizon, or its time to the target)."""

    x: float
    y: float
    ux: float
    uy: float
    speed: float
    horizon_s: float


# One robot of the world as obstacles_for uses it: its obstacle (x, y, R_CR, E_CR, id), its
# velocity (m/s) and whether it moves faster than ``predict_min_speed``; with the id of an own robot
# (so that a robot is not its own obstacle), None for an opponent. Only robots at finite positions.
_Row = tuple[Obstacle, float, float, bool, int | None]
# The last world's rows, with the world and settings they were built from (identity): the same
# world is planned for every robot of a tick, so the rows are built once per tick. Both are frozen,
# so the rows are what the loop below would build again; a new world or settings rebuilds them.
_rows_memo: list[tuple[WorldState, PlannerSettings, list[_Row]]] = []


def _world_rows(world: WorldState, settings: PlannerSettings) -> list[_Row]:
    """The robots of ``world`` (opponents first, then own ones, id + 100) as ``_Row``s."""
    memo = _rows_memo
    if memo:
        w, st, rows = memo[0]
        if w is world and st is settings:
            return rows
    r = settings.r_cr
    e = settings.e_cr
    vmin2 = settings.predict_min_speed**2
    isfinite = math.isfinite
    rows = []
    for robots, offset in ((world.opponents, 0), (world.own, OWN_ID_OFFSET)):
        for o in robots:
            x = o.x
            y = o.y
            if not (isfinite(x) and isfinite(y)):
                continue
            vx = o.vx
            vy = o.vy
            own = o.id if offset else None
            rows.append(((x, y, r, e, offset + o.id), vx, vy, vx * vx + vy * vy > vmin2, own))
    memo[:] = [(world, settings, rows)]
    return rows


def obstacles_for(
    robot_id: int,
    world: WorldState,
    limits: Limits,
    settings: PlannerSettings,
    approach: Approach | None = None,
) -> list[Obstacle]:
    """Every obstacle of one robot: the opponents, the other own robots (id + 100), and the
    ball when the rules keep robots away from it. Non-finite positions are skipped.

    With ``approach``, each robot moving faster than ``settings.predict_min_speed`` is placed
    where it will be when the two are closest: the time of closest approach of the two straight
    lines (``approach`` and the robot's tracked velocity), kept within [0, horizon_s]. A robot
    moving with this one (no relative motion) or with a non-finite velocity stays where it is.

    The robots' part that does not depend on this robot is built once per world
    (``_world_rows``)."""
    r = settings.r_cr
    e = settings.e_cr
    isfinite = math.isfinite
    rows = _world_rows(world, settings)
    out: list[Obstacle]
    if approach is None:
        out = [row[0] for row in rows if row[4] is None or row[4] != robot_id]
    else:
        out = []
        ax, ay, ux, uy, speed, horizon_s = approach
        # velocities stay in m/s and positions in mm, so times come out in ms
        sux = ux * speed * 1e-3
        suy = uy * speed * 1e-3
        horizon = horizon_s * 1e3
        inf = math.inf
        for ob, vx, vy, moving, own in rows:
            if own is not None and own == robot_id:
                continue
            if moving:  # False for NaN
                wx = vx - sux  # its velocity relative to this robot
                wy = vy - suy
                w2 = wx * wx + wy * wy
                if 1e-12 < w2 < inf:  # finite: so is every product below
                    x = ob[0]
                    y = ob[1]
                    t = ((ax - x) * wx + (ay - y) * wy) / w2
                    if t > 0.0:
                        if t > horizon:
                            t = horizon
                        out.append((x + vx * t, y + vy * t, r, e, ob[4]))
                        continue
            out.append(ob)
    ball = world.ball
    if limits.avoid_ball_mm > 0.0 and ball is not None and isfinite(ball.x) and isfinite(ball.y):
        br = limits.avoid_ball_mm + world.field.robot_radius
        out.append((ball.x, ball.y, br, br + (e - r), BALL_ID))
    for k, (x, y, kr) in enumerate(limits.keep_out):
        out.append((x, y, kr, kr + (e - r), KEEP_OUT_ID - k))
    return out


def plan(
    state: PlannerState,
    robot: RobotState,
    goal: Goal,
    world: WorldState,
    field: FieldGeometry,
    limits: Limits,
    settings: PlannerSettings,
    planned: Mapping[int, tuple[float, float]] | None = None,
) -> tuple[PlannerState, Decision]:
    """One planning step for ``robot`` toward ``goal`` (module docstring).

    ``settings.mode`` picks the method: "paper" (this module) or "improved"
    (``improved.plan_improved``). ``planned``, optional: own robot id -> the field-frame
    velocity (m/s) commanded to it earlier in the same tick (``improved.planned_velocity`` of
    its decision); the improved mode predicts those teammates with it, the paper's ignores it."""
    if settings.mode == "improved":
        return plan_improved(state, robot, goal, world, field, limits, settings, planned)
    rx, ry, th = robot.x, robot.y, robot.theta
    checked = checked_inputs(robot, goal, limits)
    if checked is None:
        return _halt(state, robot, goal, "bad input: non-finite robot, goal or speed cap")
    cap_rule, measured = checked

    # 1. obstacles and target
    zones = penalty_zones(field, goal.keeper, limits, settings)
    zones = zones_to_keep(zones, rx, ry, goal.x, goal.y, field)
    tx, ty, obstacles = _target_and_obstacles(
        state, robot, goal, world, zones, measured, limits, settings
    )
    dx = tx - rx
    dy = ty - ry
    dist = math.hypot(dx, dy)

    # 2. settle
    if _settles(state, goal, dist, measured, settings):
        return _hold_still(state, robot, goal, tx, ty, dist, cap_rule, settings)

    # 3. avoidance: the direction of travel
    virtuals = virtual_obstacles(zones, settings.r_cr, settings.e_cr)
    av = STRAIGHT
    if dist >= 1.0:
        av = avoid(
            rx, ry, tx, ty, obstacles, zones=zones, virtuals=virtuals, field=field,
            held_id=state.blocker_id, held_side=state.side, pass_width=settings.pass_width,
            hysteresis=settings.side_hysteresis,
        )  # fmt: skip
    phi = math.atan2(dy, dx) + av.angle
    obstacles.extend(virtuals)
    hx, hy, cap_c = _guarded_heading(robot, measured, phi, tx, ty, obstacles, settings)
    if settings.paper_crash_cap:
        bodies = _opponent_bodies(world, settings)
        cap_y = yield_cap(rx, ry, robot.vx, robot.vy, bodies, settings)
        if measured > 0.3:
            turned = yield_cap(rx, ry, measured * hx, measured * hy, bodies, settings)
            if turned < measured and cap_y >= measured:
                # the turn onto the new heading would cross a fast opponent's way (its speed
                # then brakes for it, too slowly in a turn: traced, a supporter at 2.7 m/s
                # turned across an opponent's way and met it at 2.65): the robot holds its
                # course until the turn is clear (the closing cap covers that way too)
                hx, hy = robot.vx / measured, robot.vy / measured
            else:
                cap_y = min(cap_y, turned)
        cap_x = min(crash_cap(rx, ry, hx, hy, bodies, settings), cap_y)
        if cap_x < cap_c:
            cap_c = cap_x  # clamps at once, as the closing cap does

    # 4. speed
    cap_d = eq6_cap(dist, settings.stop_distance, settings.sp_min)
    cap_a = approach_cap(dist, settings)
    cap_t = _turning_cap(av, tx, ty, settings)
    sp_max = min(settings.sp_max, max(cap_d, cap_a), cap_t, cap_c, cap_rule)
    if av.waiting:
        sp_max = 0.0
    speed, cycles = _ramped_speed(state, sp_max, cap_c, cap_rule, settings)

    # 5. command: the speed along the heading, in the robot's frame
    vx = speed * hx
    vy = speed * hy
    ct = math.cos(th)
    st = math.sin(th)
    command = BodyVelocity(vx * ct + vy * st, vy * ct - vx * st, _angular(goal, th, settings))
    held_side = av.side if av.side != 0 else state.side
    held_id = av.blocker_id if av.blocker_id != -1 else state.blocker_id
    new_state = PlannerState(speed, cycles + 1, held_side, held_id, goal.x, goal.y, False)
    return new_state, Decision(
        robot.id, tx, ty, dist, av.blocker_id, av.side, av.ttp_x, av.ttp_y, av.inside_ecr,
        cap_d, cap_t, cap_rule, sp_max, speed, math.atan2(hy, hx), command, False, av.note,
        cap_a, av.members, av.waiting,
    )  # fmt: skip


def _target_and_obstacles(
    state: PlannerState,
    robot: RobotState,
    goal: Goal,
    world: WorldState,
    zones: tuple[PenaltyZone, ...],
    measured: float,
    limits: Limits,
    settings: PlannerSettings,
) -> tuple[float, float, list[Obstacle]]:
    """Step 1: the goal moved out of the keep-out ``zones``, the obstacles (moving ones where
    they will be when this robot passes them, straight to that target at the larger of its
    speed and SP0), and the target moved out to ``target_clearance`` from them."""
    rx = robot.x
    ry = robot.y
    tx, ty = move_target_out(goal.x, goal.y, zones)
    approach = None
    d_goal = math.hypot(tx - rx, ty - ry)
    if settings.predict_horizon_s > 0.0 and d_goal >= 1.0:
        last = state.speed if math.isfinite(state.speed) else 0.0
        speed = max(last, measured, settings.sp0) * 1e3
        horizon = min(settings.predict_horizon_s, d_goal / speed) if speed > 0.0 else 0.0
        approach = Approach(rx, ry, (tx - rx) / d_goal, (ty - ry) / d_goal, speed, horizon)
    obstacles = obstacles_for(robot.id, world, limits, settings, approach)
    ball = world.ball
    if goal.dribbler > 0.0 and settings.contest_clearance > 0.0 and ball is not None:
        obstacles, others = _contested(obstacles, ball.x, ball.y, settings)
        tx, ty = push_target(tx, ty, rx, ry, others, settings.target_clearance)
        return tx, ty, obstacles
    tx, ty = push_target(tx, ty, rx, ry, obstacles, settings.target_clearance)
    return tx, ty, obstacles


def _opponent_bodies(world: WorldState, settings: PlannerSettings) -> list[Body]:
    """The opponents as the improved mode's crash cap sees them (``improved.crash_cap``): at
    a touch the closing speed along the centre line stays under ``crash_speed``."""
    v0 = settings.crash_speed
    isfinite = math.isfinite
    out: list[Body] = []
    for ob, vx, vy, _moving, own in _world_rows(world, settings):
        if own is None:
            if not (isfinite(vx) and isfinite(vy)):
                vx = vy = 0.0
            out.append((ob[0], ob[1], vx, vy, v0))
    return out


def yield_cap(
    rx: float, ry: float, vx: float, vy: float, bodies: list[Body], settings: PlannerSettings
) -> float:
    """The crash rule's other half (RULES.md: at a touch above 1.5 m/s along the centre line
    the faster robot is at fault, both when their speeds differ by less than 0.3 m/s): an
    opponent faster than ``crash_speed`` on a course that comes within ``YIELD_MISS_MM`` of
    touching this robot within ``YIELD_HORIZON_S`` can make a touch a crash whatever this robot
    does along the line (it may turn into it); the robot then keeps its speed ``YIELD_BELOW``
    under the opponent's, so such a touch is the opponent's foul alone (m/s; inf when no
    opponent comes so). The robot's course is (``vx``, ``vy``) m/s: its velocity, or that
    speed along the heading it turns to (``plan``)."""
    cap = math.inf
    reach = CONTACT_MM + YIELD_MISS_MM
    limit2 = settings.crash_speed * settings.crash_speed
    for x, y, ovx, ovy, _at in bodies:
        px = x - rx
        py = y - ry
        if px * px + py * py < 1e-12 or ovx * ovx + ovy * ovy <= limit2:
            continue
        wx = (ovx - vx) * 1e3
        wy = (ovy - vy) * 1e3
        w2 = wx * wx + wy * wy
        t = max(-(px * wx + py * wy) / w2, 0.0) if w2 > 1e-9 else 0.0
        if t > YIELD_HORIZON_S or math.hypot(px + wx * t, py + wy * t) > reach:
            continue  # not that soon, or it passes clear
        s = math.hypot(ovx, ovy) - YIELD_BELOW
        if s < cap:
            cap = s
    return max(cap, 0.0)


def _contested(
    obstacles: list[Obstacle], bx: float, by: float, settings: PlannerSettings
) -> tuple[list[Obstacle], list[Obstacle]]:
    """The obstacles with the robots within ``contest_range`` of the ball shrunk to
    ``contest_clearance`` (R_CR; E_CR keeps its margin over it), and the obstacles other than
    those: a robot handling the ball may come that close to them (a teammate in its way at
    the ball too), and its target (the ball) is not pushed out from them (the closing cap
    stops it at their circles)."""
    return contested(obstacles, bx, by, settings, settings.e_cr - settings.r_cr)


def _guarded_heading(
    robot: RobotState,
    measured: float,
    phi: float,
    tx: float,
    ty: float,
    obstacles: list[Obstacle],
    settings: PlannerSettings,
) -> tuple[float, float, float]:
    """Steps 3-4: the unit heading at ``phi`` through the heading guard, and the closing cap on
    the rays along it, along the velocity and halfway between (when the robot moves)."""
    rx = robot.x
    ry = robot.y
    hx = math.cos(phi)
    hy = math.sin(phi)
    decel = settings.closing_decel
    horizon = braking_horizon(decel, settings.sp_max) if decel > 0.0 else 0.0
    hx, hy, near = guard_heading_near(rx, ry, hx, hy, tx, ty, obstacles, horizon)
    directions = [(hx, hy)]
    if measured > 0.3:
        # the velocity turns from where it points now to the heading: check both ends and the
        # middle of that sweep
        mx, my = robot.vx / measured, robot.vy / measured
        directions.append((mx, my))
        bx, by = mx + hx, my + hy
        norm = math.hypot(bx, by)
        if norm > 1e-6:
            directions.append((bx / norm, by / norm))
    return hx, hy, closing_cap(rx, ry, directions, tx, ty, near, decel, settings.sp_max)


def _turning_cap(av: Avoidance, tx: float, ty: float, settings: PlannerSettings) -> float:
    """Step 4, Eq. 18: the cap from the circle through robot, TTP and target, floored at
    ``turning_cap_floor``; inf when going straight or with the cap turned off."""
    if av.side == 0 or not settings.turning_cap:
        return math.inf
    b = math.hypot(tx - av.ttp_x, ty - av.ttp_y)
    return max(eq18_cap(turn_radius(av.angle, b)), settings.turning_cap_floor)


def _ramped_speed(
    state: PlannerState, sp_max: float, cap_c: float, cap_rule: float, settings: PlannerSettings
) -> tuple[float, int]:
    """Step 4, Eqs. 7-8: SP(k) and the ticks moving so far. SP0 for ``sp0_cycles`` ticks from
    rest, then the ramp toward ``sp_max``; the closing and rule caps clamp it directly."""
    prev = state.speed if math.isfinite(state.speed) else 0.0
    cycles = 0 if prev <= 0.0 else state.cycles
    if cycles < settings.sp0_cycles:
        speed = min(settings.sp0, sp_max)
    else:
        speed = ramp(prev, sp_max, settings)
    return max(min(speed, cap_c, cap_rule), 0.0), cycles
