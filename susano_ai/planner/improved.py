"""The improved planner (``planner.mode = "improved"``, issue 14): the paper's DPL avoidance with
tighter circles, a time-optimal speed profile, moving robots swept along their predicted track,
teammates' planned paths and the crash rule. Pure and deterministic, like ``planner.plan``.

What differs from the paper's mode (docs/planner.md, "Improved mode"):

1. Circles. Every robot is one circle of radius ``improved_clearance`` (C, 290 mm centre to
   centre: 110 mm of air between two 180 mm robots) for the blocking test, and the tangent is
   drawn on a circle ``improved_tangent_extra`` larger. The DPL is free again as soon as the line
   to the target clears C, so the robot bends back right after the tangent point. Two robots
   closer than 2 C form one group. A robot inside a circle sees it shrunk to its distance (it
   leaves along the tangent, never closer than now); the heading guard keeps the full circle.
2. Moving robots. A robot faster than ``predict_min_speed`` is a chain of circles along its
   track from where it is now to where it will be at the time of closest approach (at most
   ``predict_horizon_s``; a teammate at most ``team_horizon_s``), each circle grown by
   ``predict_margin_per_s`` per second of prediction and all by ``speed_margin_s`` times its
   speed: the robot passes behind or ahead of the whole track, never through it, and a robot
   that reverses or turns finds a margin there. The circles are close enough to be one group.
3. Teammates. An own robot with an entry in ``planned`` (its velocity commanded earlier this
   tick) is predicted with that velocity instead of its tracked one. A group made of teammates
   only is passed by the traffic rule: on side ``_TEAM_SIDE`` (the robot keeps right of its
   line, as the teammate coming the other way does) while that side is open. Against a
   teammate, and against any robot this one could no longer brake short of, the held side
   never flips while it is open (the hysteresis is pi).
4. Speed. The command ramps up at ``improved_accel`` and down at most at ``improved_brake``
   toward the smallest of: the braking curve sqrt(2 a (D - 5 mm - one tick of travel)) with
   ``improved_decel``, ``improved_final_gain`` * D, and the turn at the TTP, taken at the speed
   for which a bend of angle beta cuts ``turn_swing_mm`` into its corner at the lateral
   acceleration ``improved_lat_accel``, braking toward it only as the robot comes near the TTP
   (speed kept through the turn); round a penalty area's virtual obstacle, the paper's Eq. 18
   cap. The closing cap (heading, velocity and halfway rays, at
   ``improved_decel``) clamps at once, and a safety net commands zero (a straight brake) when the
   velocity's own ray meets a standing robot's or (along the relative velocity) a teammate's
   touch circle within the braking distance.
5. The crash rule. Within ``crash_range`` of another robot the component of the relative
   velocity along the centre line stays under sqrt(v0^2 + 2 a gap), gap = centre distance -
   180 mm, v0 = ``crash_speed`` (1.2 m/s, the rule's 1.5 minus a margin) for an opponent and 0
   for a teammate (60 mm of air kept): a touch is never a foul of ours.
6. A standing scene (every other robot slower than ``predict_min_speed``, no ball or rule disc
   to avoid): the whole path is planned once, from (nearly) rest and outside every circle, and
   followed (``track.py``): the rules' own path (``route.py``, the first group's side chosen by
   the whole way round) on tangent circles ``_SWINGS_MM`` larger than the clearance circles,
   its corners rounded inside their room, a time-optimal speed profile along it; of the
   candidates the one with the shortest profile time. It holds while the scene stands; when
   a robot moves (or the robot leaves its path) the reactive rules above drive. Where the way
   bends, the cubic Bezier curve with the shortest profile at ``improved_path_accel`` (a vector
   limit: along and across together) is driven in time instead when it is clear, keeps
   ``_TEAM_CLEAR_MM`` from every teammate and is faster than the rounded path
   (``_timed_path``, ``track.bezier_path``, ``track.timed_command``).
7. At the ball (docs/planner.md, "At the ball and in matches"). A goal that handles the ball
   (dribbler, kick or chip armed) is driven reactively and capped by the paper's distance cap
   too (Eq. 6 or its final approach: the game layer's push, carry and dribble count on it);
   with the dribbler on, robots at the ball are contested as in the paper's mode. The rules'
   disc round a rolling ball is swept along its track; a robot not handling the ball (not the
   keeper) keeps ``_GUARD_AIR_MM`` off a slow ball near it. In matches (``paper_crash_cap``)
   the crash cap counts every opponent however far.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..field import FieldGeometry
from ..settings import PlannerSettings
from ..units import s_to_ns
from ..world import RobotState, WorldState
from .avoidance import Avoidance, Obstacle, avoid, closing_cap, guard_heading, virtual_obstacles
from .penalty import (
    OPP_NEG_ID,
    OPP_POS_ID,
    OWN_NEG_ID,
    OWN_POS_ID,
    PenaltyZone,
    move_target_out,
    penalty_zones,
    zones_to_keep,
)
from .route import route_length, route_points
from .speed import approach_cap, eq6_cap, eq18_cap, turn_radius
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
from .track import (
    TimedPath,
    TrackedPath,
    TrackState,
    bezier_at,
    bezier_path,
    curvatures,
    friction_profile,
    heading_and_speed,
    path_is_clear,
    profile_time,
    rounded_path,
    timed_command,
    timed_samples,
)
from .types import BodyVelocity, Decision, Goal, Limits, PlannerState

# The planner's tick (s): the improved ramp is an acceleration, applied per 16 ms call.
TICK_S = 0.016
# Two robots touch at this centre distance (mm): two 90 mm radii.
CONTACT_MM = 180.0
# The braking curve aims this far short of the target (mm), the final gain does the rest.
_BRAKE_OFFSET_MM = 5.0
# A moving robot's track is drawn with circles at most this far apart (mm).
_TRACK_STEP_MM = 150.0
_MAX_TRACK = 6
# A path (track.py) is tried with tangent circles this much (mm) larger than the clearance
# circles; the one with the shortest profile time is driven.
_SWINGS_MM = (60.0, 120.0, 240.0)
# A smooth curve (``_timed_path``) passes no teammate closer than this (mm): they may start
# moving this very tick (all of ours are given goals together).
_TEAM_CLEAR_MM = 600.0
# A curve in time holds one sample per tick: none longer than this (s; under a speed cap of
# 1e-4 m/s a 4 m curve took 3 s to sample, and the time grows as the cap falls).
_TIMED_MAX_S = 30.0
# A standing robot that moved further than this (mm) since the path was planned drops it.
_MOVED_MM = 30.0
# A goal that moved less than this (mm) keeps its path (its last stretch goes straight at the
# goal as it is now): a goal jittering with the ball's noise does not plan again every tick.
_GOAL_MOVED_MM = 20.0
# The last stretch of a planned path (mm): straight at the target.
_FINAL_MM = 150.0
# On the last stretch the path's profile caps the speed until this much (mm) of the path is left.
_PROFILE_END_MM = 30.0
# ... when the path's heading and the line to the target differ by more than 10 degrees.
_BENT_COS = math.cos(math.radians(10.0))
# A path is planned only below this speed (m/s); on the move the reactive rules drive.
_PLAN_MAX_SPEED = 0.5
# The traffic rule: a group of teammates only is passed on this side (-1: the robot keeps right
# of the line to its target, like the teammate coming the other way), while that side is open.
_TEAM_SIDE = -1
_VIRTUAL_IDS = (OWN_POS_ID, OWN_NEG_ID, OPP_POS_ID, OPP_NEG_ID)
# The safety net brakes before a standing robot's circle of this radius (mm): 40 mm of air.
_TOUCH_MM = CONTACT_MM + 40.0
# Two teammates brake to a standstill (along their centre line) this far apart (mm of air).
_TEAM_GAP_MM = 60.0
# The crash cap ignores a standing robot whose centre is this far (mm) off the heading's ray.
_STANDING_MISS_MM = CONTACT_MM + 60.0

# Another robot as the crash cap sees it: centre (mm), velocity (m/s).
# The last field is the speed (m/s) allowed along the centre line at contact: crash_speed for an
# opponent, 0 for a teammate (own robots must not touch at all).
Body = tuple[float, float, float, float, float]
# The obstacles of one robot (its swept track), of the ball or of a rule disc: the slice
# [start, end) of the obstacle list, a centre (mm) every one of its circle centres lies within
# ``spread`` (mm) of, and the largest collision radius among them (mm).
Unit = tuple[int, int, float, float, float, float]
# The margin (mm) by which ``_chain_candidates`` errs toward keeping a unit.
_UNIT_SLACK_MM = 1.0
# A robot whose goal does not handle the ball (no dribbler, kick or chip; not the keeper) keeps
# this much air (mm) from a ball slower than _GUARD_SPEED (m/s) within _GUARD_RANGE_MM of it:
# a robot that had just kicked ran into its own ball on its way to its next spot (a double
# touch), as did one whose way home crossed the ball.
_GUARD_AIR_MM = 40.0
_GUARD_SPEED = 1.5
_GUARD_RANGE_MM = 1000.0


def planned_velocity(decision: Decision) -> tuple[float, float]:
    """The field-frame velocity (m/s) a decision commands: what ``planned`` holds for a robot
    planned earlier in the same tick."""
    if decision.settled or not math.isfinite(decision.heading):
        return 0.0, 0.0
    return decision.speed * math.cos(decision.heading), decision.speed * math.sin(decision.heading)


def plan_improved(
    state: PlannerState,
    robot: RobotState,
    goal: Goal,
    world: WorldState,
    field: FieldGeometry,
    limits: Limits,
    settings: PlannerSettings,
    planned: Mapping[int, tuple[float, float]] | None = None,
) -> tuple[PlannerState, Decision]:
    """One improved planning step for ``robot`` toward ``goal`` (module docstring)."""
    rx, ry, th = robot.x, robot.y, robot.theta
    isfinite = math.isfinite
    checked = checked_inputs(robot, goal, limits)
    if checked is None:
        return _halt(state, robot, goal, "bad input: non-finite robot, goal or speed cap")
    cap_rule, measured = checked

    # 1. obstacles and target
    zones = penalty_zones(field, goal.keeper, limits, settings)
    zones = zones_to_keep(zones, rx, ry, goal.x, goal.y, field)
    tx, ty = move_target_out(goal.x, goal.y, zones)
    last = state.speed if isfinite(state.speed) else 0.0
    handling = goal.dribbler > 0.0 or goal.kick > 0.0 or goal.chip > 0.0
    guard = not handling and not goal.keeper
    obstacles, inside, bodies, scene, units = _swept(
        robot, world, limits, settings, tx, ty, max(last, measured, 1.0), planned, guard
    )
    net = bodies
    ball = world.ball
    if goal.dribbler > 0.0 and settings.contest_clearance > 0.0 and ball is not None:
        # contesting the ball: robots at it are passed closer (as in the paper's mode)
        obstacles, others = _contested(obstacles, ball.x, ball.y, settings)
        inside, _ = _contested(inside, ball.x, ball.y, settings)
        reach2 = settings.contest_range**2
        net = [b for b in bodies if (b[0] - ball.x) ** 2 + (b[1] - ball.y) ** 2 >= reach2]
        tx, ty = push_target(tx, ty, rx, ry, others, settings.target_clearance)
    elif guard and limits.avoid_ball_mm <= 0.0:  # the guard round the ball pushes no target
        others = [ob for ob in obstacles if ob[4] != BALL_ID]
        tx, ty = push_target(tx, ty, rx, ry, others, settings.target_clearance)
    else:
        tx, ty = push_target(tx, ty, rx, ry, obstacles, settings.target_clearance)
    if handling:
        scene = None  # at the ball: the reactive rules, at the paper's approach speed
    dx = tx - rx
    dy = ty - ry
    dist = math.hypot(dx, dy)

    # 2. settle
    if _settles(state, goal, dist, measured, settings):
        return _hold_still(state, robot, goal, tx, ty, dist, cap_rule, settings)

    # 3. avoidance
    virtuals = virtual_obstacles(zones, settings.r_cr, settings.e_cr)
    tracked = _follow_path(
        state, robot, goal, scene, settings, tx, ty, dist, obstacles, zones, virtuals, field,
        measured, last, cap_rule, bodies, world.t_ns,
    )  # fmt: skip
    if tracked is not None:
        return tracked
    held_id = state.blocker_id
    hysteresis = _hysteresis(rx, ry, measured, held_id, obstacles, settings)
    clearance = settings.improved_clearance
    width = max(settings.pass_width, 2.0 * clearance)
    # the rules see the same blocker and group among the units that may hold them
    chain = _chain_candidates(rx, ry, tx, ty, obstacles, units, width)
    av = avoid(
        rx, ry, tx, ty, chain, zones=zones, virtuals=virtuals, field=field,
        held_id=held_id, held_side=state.side, pass_width=width, hysteresis=hysteresis,
    )  # fmt: skip
    if av.side != 0 and av.side != _TEAM_SIDE and all(m >= OWN_ID_OFFSET for m in av.members):
        # a group of teammates only: the traffic rule, kept while that side is open
        again = avoid(
            rx, ry, tx, ty, chain, zones=zones, virtuals=virtuals, field=field,
            held_id=av.blocker_id, held_side=_TEAM_SIDE, pass_width=width, hysteresis=math.pi,
        )  # fmt: skip
        if again.side == _TEAM_SIDE:
            av = again
    phi = math.atan2(dy, dx) + av.angle
    obstacles.extend(virtuals)
    inside.extend(obstacles)
    # the heading guard on the full circles (a robot inside one never heads further in); the
    # closing cap on the heading's ray only and on the shrunk circles: a velocity that still
    # points at a circle is turned by keeping the speed along a heading that misses it
    hx, hy = guard_heading(rx, ry, math.cos(phi), math.sin(phi), tx, ty, inside)
    rays = [(hx, hy)]
    if measured > 0.3:
        # the velocity turns from where it points now to the heading: both ends and the middle
        mx = robot.vx / measured
        my = robot.vy / measured
        rays.append((mx, my))
        bx, by = mx + hx, my + hy
        norm = math.hypot(bx, by)
        if norm > 1e-6:
            rays.append((bx / norm, by / norm))
    cap_c = closing_cap(rx, ry, rays, tx, ty, obstacles, settings.improved_decel)
    if measured > 0.3 and _brake_now(rx, ry, robot.vx, robot.vy, measured, net, settings):
        cap_c = 0.0

    # 4. speed
    decel = settings.improved_decel
    # the command acts a tick late: brake for where the robot will be then
    lead = dist - _BRAKE_OFFSET_MM - measured * TICK_S * 1e3
    cap_d = math.sqrt(2.0 * decel * max(lead, 0.0) * 1e-3)
    cap_a = settings.improved_final_gain * dist * 1e-3
    if av.blocker_id in _VIRTUAL_IDS and settings.turning_cap:
        # a penalty area's virtual obstacle: its sharp corners as in the paper's mode (Eq. 18)
        b = math.hypot(tx - av.ttp_x, ty - av.ttp_y)
        cap_t = max(eq18_cap(turn_radius(av.angle, b)), settings.turning_cap_floor)
    else:
        cap_t = _turn_cap(rx, ry, av.side, av.ttp_x, av.ttp_y, tx, ty, settings)
    cap_x = _crash_caps(rx, ry, hx, hy, bodies, settings)
    sp_max = min(settings.sp_max, cap_d, cap_a, cap_t)
    if handling:
        # the game layer's ball skills (push, carry, dribble) assume the paper's approach:
        # Eq. 6 on the distance, or its final-approach cap (a dribbler catches the ball at
        # about half a metre per second; at the braking curve's speed the ball bounced off)
        cap_p = max(
            eq6_cap(dist, settings.stop_distance, settings.sp_min), approach_cap(dist, settings)
        )
        sp_max = min(sp_max, cap_p)
    if av.waiting:
        sp_max = 0.0
    prev = last if last > 0.0 else 0.0
    # up at improved_accel; down no faster than the robot can brake (a lower command only turns
    # the robot's acceleration from turning to braking); the crash and rule caps clamp at once
    floor = prev - settings.improved_brake * TICK_S
    speed = min(max(min(prev + settings.improved_accel * TICK_S, sp_max), floor), cap_c, cap_x)
    speed = max(min(speed, cap_rule), 0.0)
    sp_max = min(sp_max, cap_c, cap_x, cap_rule)
    cycles = state.cycles if prev > 0.0 else 0

    # 5. command
    vx = speed * hx
    vy = speed * hy
    ct = math.cos(th)
    st = math.sin(th)
    command = BodyVelocity(vx * ct + vy * st, vy * ct - vx * st, _angular(goal, th, settings))
    held_side = av.side if av.side != 0 else state.side
    new_held = av.blocker_id if av.blocker_id != -1 else state.blocker_id
    new_state = PlannerState(speed, cycles + 1, held_side, new_held, goal.x, goal.y, False)
    note = av.note
    if cap_x < sp_max + 1e-9 and cap_x < settings.sp_max:
        note = f"{note}; crash cap" if note else "crash cap"
    return new_state, Decision(
        robot.id, tx, ty, dist, av.blocker_id, av.side, av.ttp_x, av.ttp_y, av.inside_ecr,
        cap_d, cap_t, cap_rule, sp_max, speed, math.atan2(hy, hx), command, False, note,
        cap_a, av.members, av.waiting,
    )  # fmt: skip


def _same_scene(
    a: tuple[tuple[int, float, float], ...], b: tuple[tuple[int, float, float], ...]
) -> bool:
    if len(a) != len(b):
        return False
    lim2 = _MOVED_MM * _MOVED_MM
    for (ia, xa, ya), (ib, xb, yb) in zip(a, b, strict=True):
        if ia != ib or (xa - xb) ** 2 + (ya - yb) ** 2 > lim2:
            return False
    return True


def _plan_path(
    rx: float,
    ry: float,
    measured: float,
    tx: float,
    ty: float,
    goal: Goal,
    obstacles: list[Obstacle],
    zones: Sequence[PenaltyZone],
    virtuals: list[Obstacle],
    field: FieldGeometry,
    settings: PlannerSettings,
    cap_rule: float,
    scene: tuple[tuple[int, float, float], ...],
    t_ns: int,
    velocity: tuple[float, float],
) -> TrackedPath | TimedPath | None:
    """The path of ``track.py`` from the robot to the target: of the candidates drawn with the
    tangent circles ``_SWINGS_MM`` larger than the clearance circles, the clear one with the
    shortest profile time; None when none is clear. When the way bends, the smooth curve of
    ``_timed_path`` instead if it is clear and its profile is shorter still."""
    width = max(settings.pass_width, 2.0 * settings.improved_clearance)
    v_max = min(settings.sp_max, cap_rule)
    circles = [
        (x, y, min(r, math.hypot(tx - x, ty - y) - 1.0, math.hypot(rx - x, ry - y) - 1.0))
        for x, y, r, _e, _oid in obstacles
    ]
    best: tuple[float, list[float], list[float], list[float], list[float]] | None = None
    best_pts: list[tuple[float, float]] = []
    for swing in _SWINGS_MM:
        # a circle holding the target is shrunk to it here (the rules would shrink its tangent
        # circle too), so that its tangent circle is still ``swing`` larger
        wide = [
            (x, y, c, c + swing if e > r else e, oid)
            for (x, y, r, e, oid), (_x, _y, c) in zip(obstacles, circles, strict=True)
        ]
        av = avoid(
            rx, ry, tx, ty, wide, zones=zones, virtuals=virtuals, field=field,
            pass_width=width, hysteresis=0.0,
        )  # fmt: skip
        if av.waiting:
            continue
        points = [(rx, ry)]
        if av.side != 0:
            av = _look_ahead(av, rx, ry, tx, ty, wide, zones, virtuals, field, settings)
            points.append((av.ttp_x, av.ttp_y))
            points.extend(
                route_points(av.ttp_x, av.ttp_y, tx, ty, wide, zones, virtuals, field, width, 12)
            )
        else:
            points.append((tx, ty))
        xs, ys, s, v = rounded_path(
            points, circles, settings.improved_lat_accel, settings.improved_decel, v_max
        )
        if len(xs) < 2 or not path_is_clear(xs, ys, obstacles, zones, tx, ty, rx, ry):
            continue
        cost = profile_time(s, v, measured, settings.improved_accel)
        if best is None or cost < best[0]:
            best = (cost, xs, ys, s, v)
            best_pts = points
        if av.side == 0:
            break  # straight: every swing gives the same path
    if best is None:
        return None
    if len(best_pts) > 2:  # the way bends: a smooth curve may be faster
        timed = _timed_path(
            rx, ry, tx, ty, goal, obstacles, circles, best_pts[1:-1], best[0], zones, field,
            settings, v_max, scene, t_ns, velocity,
        )  # fmt: skip
        if timed is not None:
            return timed
    _, xs, ys, s, v = best
    return TrackedPath(tuple(xs), tuple(ys), tuple(s), tuple(v), goal.x, goal.y, scene)


def _timed_path(
    rx: float,
    ry: float,
    tx: float,
    ty: float,
    goal: Goal,
    obstacles: list[Obstacle],
    circles: list[tuple[float, float, float]],
    corners: list[tuple[float, float]],
    to_beat: float,
    zones: Sequence[PenaltyZone],
    field: FieldGeometry,
    settings: PlannerSettings,
    v_max: float,
    scene: tuple[tuple[int, float, float], ...],
    t_ns: int,
    velocity: tuple[float, float],
) -> TimedPath | None:
    """The cubic Bezier curve to the target with the shortest profile at the robot's
    acceleration as a vector (``track.bezier_path``, ``improved_path_accel``), seeded by the
    rules' path through ``corners``, as a trajectory in time (``track.timed_samples``): None
    when it is not clear of the circles, of the keep-out rectangles and by ``_TEAM_CLEAR_MM`` of
    every teammate (who may start moving this very tick), or its profile is not shorter than
    ``to_beat`` (s). The curve stays on the field unless the robot or the target is off it;
    its profile starts from the part of ``velocity`` (m/s) along it."""
    a = settings.improved_path_accel
    bounds = (
        min(-field.half_length, rx, tx), max(field.half_length, rx, tx),
        min(-field.half_width, ry, ty), max(field.half_width, ry, ty),
    )  # fmt: skip
    bez = bezier_path((rx, ry), (tx, ty), corners, circles, bounds, zones, a, v_max, velocity)
    if bez is None or bez[0] >= min(to_beat, _TIMED_MAX_S):
        return None
    _total, xs, ys, ctrl, v0 = bez
    if not path_is_clear(xs, ys, obstacles, zones, tx, ty, rx, ry):
        return None
    lim2 = _TEAM_CLEAR_MM * _TEAM_CLEAR_MM
    for oid, mx, my in scene:
        if oid >= OWN_ID_OFFSET and any(
            (x - mx) ** 2 + (y - my) ** 2 < lim2 for x, y in zip(xs, ys, strict=True)
        ):
            return None
    s, v, _t = friction_profile(xs, ys, curvatures(xs, ys), a, v_max, v0)
    n = len(xs) - 1
    px, py = timed_samples(xs, ys, s, v, TICK_S, lambda f: bezier_at(ctrl, f / n))
    dt_ns = s_to_ns(TICK_S)
    return TimedPath(tuple(px), tuple(py), t_ns + dt_ns, dt_ns, goal.x, goal.y, scene)


def _follow_path(
    state: PlannerState,
    robot: RobotState,
    goal: Goal,
    scene: tuple[tuple[int, float, float], ...] | None,
    settings: PlannerSettings,
    tx: float,
    ty: float,
    dist: float,
    obstacles: list[Obstacle],
    zones: Sequence[PenaltyZone],
    virtuals: list[Obstacle],
    field: FieldGeometry,
    measured: float,
    last: float,
    cap_rule: float,
    bodies: list[Body],
    t_ns: int,
) -> tuple[PlannerState, Decision] | None:
    """In a standing scene: follow the planned path (``track.py``), planning it when there is
    none or it no longer holds; None when the reactive rules must drive. ``scene``: every
    other robot as (id, x, y) when all of them stand (``_swept``), else None."""
    if scene is None:
        return None  # something moves: the reactive rules
    rx, ry, th = robot.x, robot.y, robot.theta
    path = state.path if isinstance(state, TrackState) else None
    index = state.index if isinstance(state, TrackState) else 0
    finite = math.isfinite(robot.vx) and math.isfinite(robot.vy)
    velocity = (robot.vx, robot.vy) if finite else (0.0, 0.0)
    if path is not None and not (
        math.hypot(path.goal_x - goal.x, path.goal_y - goal.y) <= _GOAL_MOVED_MM
        and _same_scene(path.scene, scene)
    ):
        path = None
    hs = None
    if isinstance(path, TimedPath):
        out = _follow_timed(
            state, robot, velocity, goal, path, settings, tx, ty, dist, cap_rule, bodies, t_ns
        )
        if out is not None:
            return out
        path = None
    if path is not None:
        hs = heading_and_speed(path, rx, ry, measured, index, TICK_S)
    if hs is None:
        if measured > _PLAN_MAX_SPEED or any(e <= r for _x, _y, r, e, _id in obstacles):
            return None  # planned from (nearly) rest and outside every circle, else reactive
        path = _plan_path(
            rx, ry, measured, tx, ty, goal, obstacles, zones, virtuals, field, settings,
            cap_rule, scene, t_ns, velocity,
        )  # fmt: skip
        if path is None:
            return None
        if isinstance(path, TimedPath):
            return _follow_timed(
                state, robot, velocity, goal, path, settings, tx, ty, dist, cap_rule, bodies, t_ns
            )
        hs = heading_and_speed(path, rx, ry, measured, 0, TICK_S)
        if hs is None:
            return None
    hx, hy, v_prof, left, k, _cross = hs
    cap_a = settings.improved_final_gain * dist * 1e-3
    sp_max = min(v_prof, settings.sp_max)
    if min(left, dist) < _FINAL_MM and dist > 1e-6:
        # the last stretch: straight at the target, as the reactive rules close in
        px, py = hx, hy
        hx = (tx - rx) / dist
        hy = (ty - ry) / dist
        lead = dist - _BRAKE_OFFSET_MM - measured * TICK_S * 1e3
        cap_d = math.sqrt(2.0 * settings.improved_decel * max(lead, 0.0) * 1e-3)
        sp_max = min(settings.sp_max, cap_d, cap_a)
        if left > _PROFILE_END_MM and px * hx + py * hy < _BENT_COS:
            # the path still bends into the target: its profile brakes the turn too
            sp_max = min(sp_max, v_prof)
    cap_x = _crash_caps(rx, ry, hx, hy, bodies, settings)
    prev = last if last > 0.0 else 0.0
    floor = prev - settings.improved_brake * TICK_S
    speed = min(max(min(prev + settings.improved_accel * TICK_S, sp_max), floor), cap_x)
    speed = max(min(speed, cap_rule), 0.0)
    sp_max = min(sp_max, cap_x, cap_rule)
    vx = speed * hx
    vy = speed * hy
    ct = math.cos(th)
    st = math.sin(th)
    command = BodyVelocity(vx * ct + vy * st, vy * ct - vx * st, _angular(goal, th, settings))
    cycles = state.cycles if prev > 0.0 else 0
    new_state = TrackState(
        speed, cycles + 1, state.side, state.blocker_id, goal.x, goal.y, False, path, k
    )
    return new_state, Decision(
        robot.id, tx, ty, dist, -1, 0, math.nan, math.nan, False, v_prof, math.inf, cap_rule,
        sp_max, speed, math.atan2(hy, hx), command, False, "path", cap_a, (), False,
    )  # fmt: skip


def _follow_timed(
    state: PlannerState,
    robot: RobotState,
    velocity: tuple[float, float],
    goal: Goal,
    path: TimedPath,
    settings: PlannerSettings,
    tx: float,
    ty: float,
    dist: float,
    cap_rule: float,
    bodies: list[Body],
    t_ns: int,
) -> tuple[PlannerState, Decision] | None:
    """Follow a timed path (``track.timed_command``); None when the robot is off it.
    ``velocity``: the robot's (m/s; 0 when not finite)."""
    vx0, vy0 = velocity
    if isinstance(state, TrackState) and state.path is path:
        lvx, lvy = state.cmd_vx, state.cmd_vy
    else:  # the first tick on it: the robot's velocity stands for the last command
        lvx, lvy = vx0, vy0
    res = timed_command(
        path, t_ns, robot.x, robot.y, vx0, vy0, lvx, lvy, settings.improved_accel, (tx, ty)
    )
    if res is None:
        return None
    cx, cy, v_traj = res
    speed = math.hypot(cx, cy)
    if speed > 1e-9:
        hx, hy = cx / speed, cy / speed
    elif dist > 1e-9:
        hx, hy = (tx - robot.x) / dist, (ty - robot.y) / dist
    else:
        hx, hy = 1.0, 0.0
    cap_x = _crash_caps(robot.x, robot.y, hx, hy, bodies, settings)
    sp_max = min(settings.sp_max, cap_x, cap_rule)
    speed = max(min(speed, sp_max), 0.0)
    vx = speed * hx
    vy = speed * hy
    th = robot.theta
    ct = math.cos(th)
    st = math.sin(th)
    command = BodyVelocity(vx * ct + vy * st, vy * ct - vx * st, _angular(goal, th, settings))
    cap_a = settings.improved_final_gain * dist * 1e-3
    new_state = TrackState(
        speed, state.cycles + 1, state.side, state.blocker_id, goal.x, goal.y, False, path, 0,
        vx, vy,
    )  # fmt: skip
    return new_state, Decision(
        robot.id, tx, ty, dist, -1, 0, math.nan, math.nan, False, v_traj, math.inf, cap_rule,
        sp_max, speed, math.atan2(hy, hx), command, False, "path", cap_a, (), False,
    )  # fmt: skip


def _look_ahead(
    av: Avoidance,
    rx: float,
    ry: float,
    tx: float,
    ty: float,
    obstacles: list[Obstacle],
    zones: Sequence[PenaltyZone],
    virtuals: list[Obstacle],
    field: FieldGeometry,
    settings: PlannerSettings,
) -> Avoidance:
    """Of the two sides of the group ``av`` passes, the one whose whole path to the target
    (``route.route_length``) is shorter."""
    if av.blocker_id in _VIRTUAL_IDS:
        return av
    width = max(settings.pass_width, 2.0 * settings.improved_clearance)
    other = avoid(
        rx, ry, tx, ty, obstacles, zones=zones, virtuals=virtuals, field=field,
        held_id=av.blocker_id, held_side=-av.side, pass_width=width, hysteresis=math.pi,
    )  # fmt: skip
    if other.side != -av.side or other.waiting:
        return av
    costs = []
    for a in (av, other):
        rest = route_length(a.ttp_x, a.ttp_y, tx, ty, obstacles, zones, virtuals, field, width)
        costs.append(math.hypot(a.ttp_x - rx, a.ttp_y - ry) + rest)
    return other if costs[1] < costs[0] else av


def swept_obstacles(
    robot: RobotState,
    world: WorldState,
    limits: Limits,
    settings: PlannerSettings,
    tx: float,
    ty: float,
    speed: float,
    planned: Mapping[int, tuple[float, float]] | None,
    guard_ball: bool = False,
) -> tuple[list[Obstacle], list[Obstacle], list[Body]]:
    """Every other robot as circles (module docstring, 1-3), the ball and the rules' keep-out
    discs as in the paper's mode; and every other robot as a ``Body`` for the crash cap.

    ``speed`` (m/s) is this robot's speed toward the target for the time of closest approach."""
    out, full, bodies, _scene, _units = _swept(
        robot, world, limits, settings, tx, ty, speed, planned, guard_ball
    )
    return out, full, bodies


def _swept(
    robot: RobotState,
    world: WorldState,
    limits: Limits,
    settings: PlannerSettings,
    tx: float,
    ty: float,
    speed: float,
    planned: Mapping[int, tuple[float, float]] | None,
    guard_ball: bool = False,
) -> tuple[
    list[Obstacle],
    list[Obstacle],
    list[Body],
    tuple[tuple[int, float, float], ...] | None,
    list[Unit],
]:
    """``swept_obstacles`` and, in the same pass, the standing scene: every other robot as (id,
    x, y) when all of them stand (slower than ``predict_min_speed``, teammates by their planned
    velocity; a non-finite velocity counts as moving) and neither the ball nor a rule disc is
    avoided, None otherwise; and the obstacles' ``Unit``s (one per robot, ball or disc)."""
    rx = robot.x
    ry = robot.y
    clear = settings.improved_clearance
    extra = settings.improved_tangent_extra
    horizon = settings.predict_horizon_s
    vmin = settings.predict_min_speed
    m_t = settings.predict_margin_per_s
    m_v = settings.speed_margin_s * 1e3
    d_goal = math.hypot(tx - rx, ty - ry)
    if d_goal >= 1.0:
        sux = (tx - rx) / d_goal * speed
        suy = (ty - ry) / d_goal * speed
        horizon = min(horizon, d_goal / (speed * 1e3))
    else:
        sux = suy = 0.0
        horizon = 0.0
    team_horizon = min(horizon, settings.team_horizon_s)
    isfinite = math.isfinite
    out: list[Obstacle] = []
    full: list[Obstacle] = []
    bodies: list[Body] = []
    units: list[Unit] = []
    scene: list[tuple[int, float, float]] | None = None
    if limits.avoid_ball_mm <= 0.0 and not limits.keep_out:
        scene = []
    vmin2 = vmin * vmin
    hypot = math.hypot
    add = out.append
    crash_speed = settings.crash_speed
    me = robot.id
    teammates = planned if planned else None
    for robots, offset in ((world.opponents, 0), (world.own, OWN_ID_OFFSET)):
        for o in robots:
            x = o.x
            y = o.y
            if (offset and o.id == me) or not (isfinite(x) and isfinite(y)):
                continue
            oid = offset + o.id
            vx = o.vx
            vy = o.vy
            if offset and teammates is not None and o.id in teammates:
                vx, vy = teammates[o.id]
            if scene is not None:
                if vx * vx + vy * vy <= vmin2:  # NaN counts as moving
                    scene.append((oid, x, y))
                else:
                    scene = None
            if not (isfinite(vx) and isfinite(vy)):
                vx = vy = 0.0
            v = hypot(vx, vy)
            bodies.append((x, y, vx, vy, 0.0 if offset else crash_speed))
            r0 = clear + m_v * v
            d0 = hypot(x - rx, y - ry)
            first = len(out)
            if d0 < r0:  # inside its circle: never closer than now, leave along the tangent
                add((x, y, max(d0 - 1.0, 0.0), max(d0 - 1.0, 0.0), oid))
                full.append((x, y, r0, r0, oid))  # for the heading guard
                units.append((first, first + 1, x, y, 0.0, r0))
                continue
            until = team_horizon if offset else horizon
            if v <= vmin or until <= 0.0:
                add((x, y, r0, r0 + extra, oid))
                units.append((first, first + 1, x, y, 0.0, r0))
                continue
            # time of closest approach (s) of the two straight lines, within [0, horizon]
            wx = vx - sux
            wy = vy - suy
            w2 = wx * wx + wy * wy
            t = 0.0
            if w2 > 1e-12:
                t = ((rx - x) * wx + (ry - y) * wy) / w2 * 1e-3
                t = min(max(t, 0.0), until)
            n = min(_MAX_TRACK, math.ceil(v * t * 1e3 / _TRACK_STEP_MM))
            add((x, y, r0, r0 + extra, oid))
            for k in range(1, n + 1):
                tk = t * k / n
                rk = r0 + m_t * tk
                px = x + vx * tk * 1e3
                py = y + vy * tk * 1e3
                dk = hypot(px - rx, py - ry)
                if dk < rk:
                    rk = max(dk - 1.0, 0.0)
                    add((px, py, rk, rk, oid))
                else:
                    add((px, py, rk, rk + extra, oid))
            # the track's circles lie on the segment from (x, y) to its end
            hx = 0.5 * vx * t * 1e3
            hy = 0.5 * vy * t * 1e3
            units.append((first, len(out), x + hx, y + hy, hypot(hx, hy), r0 + m_t * t))
    ball = world.ball
    e_extra = settings.e_cr - settings.r_cr
    br = 0.0
    b_extra = e_extra
    guarded = False
    bvx = bvy = v = 0.0
    if ball is not None and isfinite(ball.x) and isfinite(ball.y):
        if isfinite(ball.vx) and isfinite(ball.vy):
            bvx, bvy = ball.vx, ball.vy
            v = hypot(bvx, bvy)
        if limits.avoid_ball_mm > 0.0:
            # the rules' disc round the ball; a rolling ball swept along its track as a robot
            # is (a robot heading for the disc's edge met a ball rolling at it inside the disc)
            br = limits.avoid_ball_mm + world.field.robot_radius
        elif guard_ball and v < _GUARD_SPEED and hypot(ball.x - rx, ball.y - ry) < _GUARD_RANGE_MM:
            # a robot not handling the ball keeps off a slow ball near it (module docstring)
            br = world.field.robot_radius + world.field.ball_radius + _GUARD_AIR_MM
            b_extra = settings.improved_tangent_extra
            guarded = True
            scene = None
    if br > 0.0 and ball is not None:
        bx, by = ball.x, ball.y
        first = len(out)
        d0 = hypot(bx - rx, by - ry)
        if guarded and d0 < br:  # inside: never closer than now (the tick drops the rules' disc)
            out.append((bx, by, max(d0 - 1.0, 0.0), max(d0 - 1.0, 0.0), BALL_ID))
        else:
            out.append((bx, by, br, br + b_extra, BALL_ID))
        t = 0.0
        if v > vmin and horizon > 0.0:
            wx = bvx - sux
            wy = bvy - suy
            w2 = wx * wx + wy * wy
            if w2 > 1e-12:
                t = ((rx - bx) * wx + (ry - by) * wy) / w2 * 1e-3
                t = min(max(t, 0.0), horizon)
            n = min(_MAX_TRACK, math.ceil(v * t * 1e3 / _TRACK_STEP_MM))
            for k in range(1, n + 1):
                tk = t * k / n
                rk = br + m_t * tk
                px = bx + bvx * tk * 1e3
                py = by + bvy * tk * 1e3
                dk = hypot(px - rx, py - ry)
                if dk < rk:
                    rk = max(dk - 1.0, 0.0)
                    out.append((px, py, rk, rk, BALL_ID))
                else:
                    out.append((px, py, rk, rk + b_extra, BALL_ID))
        hx = 0.5 * bvx * t * 1e3
        hy = 0.5 * bvy * t * 1e3
        units.append((first, len(out), bx + hx, by + hy, hypot(hx, hy), br + m_t * t))
    for k, (x, y, kr) in enumerate(limits.keep_out):
        units.append((len(out), len(out) + 1, x, y, 0.0, kr))
        out.append((x, y, kr, kr + e_extra, KEEP_OUT_ID - k))
    return out, full, bodies, None if scene is None else tuple(scene), units


def _contested(
    obstacles: list[Obstacle], bx: float, by: float, settings: PlannerSettings
) -> tuple[list[Obstacle], list[Obstacle]]:
    """Contesting the ball (``contest_clearance``, as in the paper's mode): the circles of robots
    within ``contest_range`` of the ball shrunk to ``contest_clearance`` (the tangent circle
    ``improved_tangent_extra`` larger), and the obstacles other than those (the target is not
    pushed off them; the closing and crash caps still slow the approach)."""
    return contested(obstacles, bx, by, settings, settings.improved_tangent_extra)


def _chain_candidates(
    rx: float,
    ry: float,
    tx: float,
    ty: float,
    obstacles: list[Obstacle],
    units: list[Unit],
    width: float,
) -> list[Obstacle]:
    """The obstacles (order kept) of the units holding the first circle the DPL meets (rule 1
    of ``avoid``, and any circle within 1e-6 mm of it), and of every unit linked to those (some
    centre of one within ``width`` of some centre of the other), followed from unit to unit;
    none when no circle blocks. ``avoid`` on them gives what it gives on all of ``obstacles``:
    the first blocking circle is among them, and so is its neighbour chain (a superset of it:
    ``avoid`` finds the chain again from the blocker, in the same order), so only the chain's
    work over the units far from it is saved. Every test errs toward keeping a unit (by
    ``_UNIT_SLACK_MM`` for units, 1e-6 mm for circles)."""
    dx = tx - rx
    dy = ty - ry
    dist = math.hypot(dx, dy)
    if dist < 1.0:
        return obstacles  # avoid goes straight
    c = dx / dist
    s = dy / dist
    slack = _UNIT_SLACK_MM
    n = len(units)
    picked = [False] * n
    todo: list[int] = []
    for i, (_a, _b, cx, cy, spread, rmax) in enumerate(units):
        ux = cx - rx
        uy = cy - ry
        xr = ux * c + uy * s
        reach = spread + slack
        if xr <= -reach or xr > dist + reach:
            continue
        yr = uy * c - ux * s
        if yr >= reach + rmax or yr <= -reach - rmax:
            continue
        todo.append(i)
    # rule 1 on the circles of those units: the entry along the DPL of each blocking one
    sqrt = math.sqrt
    tiny = 1e-6
    # (a circle within 1e-6 mm of blocking counts too; the first entry is among the others)
    entries: list[tuple[float, int]] = []
    first = math.inf
    for i in todo:
        for k in range(units[i][0], units[i][1]):
            ox, oy, r, _e, _id = obstacles[k]
            ux = ox - rx
            uy = oy - ry
            xr = ux * c + uy * s
            if xr <= -tiny or xr > dist + tiny:
                continue
            yr = uy * c - ux * s
            rr = r + tiny
            if yr >= rr or yr <= -rr:
                continue
            qx = tx - ox
            qy = ty - oy
            q2 = qx * qx + qy * qy
            if q2 < r * r:  # the target inside: the circle shrinks to its distance
                r = max(sqrt(q2) - 1.0, 0.0)
                rr = r + tiny
                if yr >= rr or yr <= -rr:
                    continue
            entry = xr - sqrt(max(r * r - yr * yr, 0.0))
            entries.append((entry, i))
            if entry < first and 0.0 < xr <= dist and -r < yr < r:
                first = entry
    if not entries:
        return []
    first += tiny
    todo = []
    for e, i in entries:
        if e <= first and not picked[i]:
            picked[i] = True
            todo.append(i)
    link = width + slack
    link2 = link * link
    found = len(todo)
    while todo and found < n:
        i = todo.pop()
        a0, a1, xi, yi, si, _ri = units[i]
        for j in range(n):
            if picked[j]:
                continue
            b0, b1, xj, yj, sj, _rj = units[j]
            lim = link + si + sj
            if (xi - xj) * (xi - xj) + (yi - yj) * (yi - yj) >= lim * lim:
                continue
            if (si > 0.0 or sj > 0.0) and not _units_touch(obstacles, a0, a1, b0, b1, link2):
                continue
            picked[j] = True
            todo.append(j)
            found += 1
    if found == n:
        return obstacles
    out: list[Obstacle] = []
    for i, (a, b, _x, _y, _s, _r) in enumerate(units):
        if picked[i]:
            out.extend(obstacles[a:b])
    return out


def _units_touch(
    obstacles: list[Obstacle], a0: int, a1: int, b0: int, b1: int, link2: float
) -> bool:
    """True when some centre of obstacles[a0:a1] is closer than sqrt(link2) to some centre of
    obstacles[b0:b1]."""
    for k in range(a0, a1):
        xa, ya = obstacles[k][0], obstacles[k][1]
        for m in range(b0, b1):
            ox = obstacles[m][0] - xa
            oy = obstacles[m][1] - ya
            if ox * ox + oy * oy < link2:
                return True
    return False


def _brake_now(
    rx: float,
    ry: float,
    vx: float,
    vy: float,
    measured: float,
    bodies: list[Body],
    settings: PlannerSettings,
) -> bool:
    """The safety net: True when the velocity's own ray meets a standing robot's touch circle
    (``_TOUCH_MM``) within the braking distance at ``improved_decel`` plus one tick of travel.
    A zero command then brakes the robot straight along its velocity, at its full deceleration."""
    ux = vx / measured
    uy = vy / measured
    reach = measured * measured / (2.0 * settings.improved_decel) * 1e3 + measured * TICK_S * 1e3
    vmin2 = settings.predict_min_speed**2
    r2 = _TOUCH_MM * _TOUCH_MM
    for x, y, ovx, ovy, at_contact in bodies:
        dx = x - rx
        dy = y - ry
        if ovx * ovx + ovy * ovy > vmin2:
            if at_contact > 0.0:
                continue
            # a moving teammate: along the relative velocity
            wx = vx - ovx
            wy = vy - ovy
            w = math.hypot(wx, wy)
            if w < 0.3:
                continue
            wux = wx / w
            wuy = wy / w
            wreach = w * w / (2.0 * settings.improved_decel) * 1e3 + w * TICK_S * 1e3
            along = dx * wux + dy * wuy
            if along <= 0.0 or along - _TOUCH_MM > wreach:
                continue
            across = dx * wuy - dy * wux
            if across * across < r2 and along - math.sqrt(r2 - across * across) < wreach:
                return True
            continue
        along = dx * ux + dy * uy
        if along <= 0.0 or along - _TOUCH_MM > reach or dx * dx + dy * dy < r2:
            continue  # behind, beyond reach, or already inside (the heading guard keeps out)
        across = dx * uy - dy * ux
        if across * across >= r2:
            continue
        if along - math.sqrt(r2 - across * across) < reach:
            return True
    return False


def _hysteresis(
    rx: float,
    ry: float,
    measured: float,
    held_id: int,
    obstacles: list[Obstacle],
    settings: PlannerSettings,
) -> float:
    """The side hysteresis (rad): pi (the held side is kept while it is open) against a
    teammate, and against any robot the robot could no longer brake short of (its circle within
    the braking distance from the measured speed plus the clearance); else the paper's."""
    if held_id >= OWN_ID_OFFSET:
        return math.pi
    if held_id < 0:
        return settings.side_hysteresis
    reach = (
        measured * measured / (2.0 * settings.improved_decel) * 1e3 + settings.improved_clearance
    )
    for x, y, r, _e, oid in obstacles:
        if oid == held_id and math.hypot(x - rx, y - ry) - r < reach:
            return math.pi
    return settings.side_hysteresis


def _turn_cap(
    rx: float,
    ry: float,
    side: int,
    ttp_x: float,
    ttp_y: float,
    tx: float,
    ty: float,
    settings: PlannerSettings,
) -> float:
    """The speed (m/s) from which the robot can still brake to the corner speed at the TTP: the
    bend beta there, taken on the radius R whose arc deviates ``turn_swing_mm`` from the corner
    (R (1/cos(beta/2) - 1) = swing), at sqrt(a_lat R); inf when going straight."""
    if side == 0 or not settings.turning_cap:
        return math.inf
    ax = ttp_x - rx
    ay = ttp_y - ry
    bx = tx - ttp_x
    by = ty - ttp_y
    la = math.hypot(ax, ay)
    lb = math.hypot(bx, by)
    if la < 1e-6 or lb < 1e-6:
        return math.inf
    cos_b = (ax * bx + ay * by) / (la * lb)
    half = math.sqrt(max((1.0 + cos_b) * 0.5, 1e-9))  # cos(beta / 2)
    if half >= 1.0 - 1e-9:
        return math.inf
    radius = settings.turn_swing_mm / (1.0 / half - 1.0)
    corner = max(math.sqrt(settings.improved_lat_accel * radius * 1e-3), settings.turning_cap_floor)
    lead = max(la - settings.improved_clearance, 0.0)
    return math.sqrt(corner * corner + 2.0 * settings.improved_decel * lead * 1e-3)


def _crash_caps(
    rx: float,
    ry: float,
    hx: float,
    hy: float,
    bodies: list[Body],
    settings: PlannerSettings,
) -> float:
    """The crash cap along the unit heading (hx, hy); with ``paper_crash_cap`` (on in matches)
    against every opponent however far: at 2.5 m/s toward an opponent coming the other way the
    robot could no longer brake once it came within ``crash_range`` (two crashes of ours in
    one bench match, the robot still at 2 m/s 380 mm from the opponent)."""
    return crash_cap(rx, ry, hx, hy, bodies, settings, settings.paper_crash_cap)


def crash_cap(
    rx: float,
    ry: float,
    hx: float,
    hy: float,
    bodies: list[Body],
    settings: PlannerSettings,
    far_opponents: bool = False,
) -> float:
    """The crash rule (module docstring, 5): the highest speed (m/s) along the unit heading
    (hx, hy) that keeps the closing component toward every robot within ``crash_range`` under
    sqrt(crash_speed^2 + 2 a gap); 0 when one closes in faster than that on its own.
    ``far_opponents``: every opponent, however far (the bound only binds where the closing
    speed is more than the robot can brake from before the touch)."""
    reach = settings.crash_range
    far = math.inf if far_opponents else reach * reach
    two_a = 2.0 * settings.improved_decel * 1e-3
    cap = math.inf
    vmin2 = settings.predict_min_speed**2
    for x, y, vx, vy, at_contact in bodies:
        ux = x - rx
        uy = y - ry
        d2 = ux * ux + uy * uy
        if d2 >= (far if at_contact > 0.0 else reach * reach) or d2 < 1e-6:
            continue
        if vx * vx + vy * vy <= vmin2 and abs(ux * hy - uy * hx) > _STANDING_MISS_MM:
            continue  # a standing robot the heading's ray passes clear of: no touch possible
        d = math.sqrt(d2)
        ux /= d
        uy /= d
        along = hx * ux + hy * uy
        if along <= 0.0:
            continue
        if at_contact > 0.0:
            allowed = math.sqrt(at_contact * at_contact + two_a * max(d - CONTACT_MM, 0.0))
        else:
            allowed = math.sqrt(two_a * max(d - CONTACT_MM - _TEAM_GAP_MM, 0.0))
        s = (allowed + vx * ux + vy * uy) / along
        if s < cap:
            cap = s
    return max(cap, 0.0)
