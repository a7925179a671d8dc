"""The rules as hard constraints: the game state turned into what each robot may do (pure).

:func:`constraints_for` builds, for one robot and one tick, a :class:`Constraints`: a stop, a
speed cap, keep-out shapes (discs, capsules, boxes) and keep-in regions, each with the name of the
rule it comes from (docs/rules.md lists them). :func:`legal_goal` moves a goal that breaks any of
them to the nearest point that satisfies all of them at once (and stays on the field), or says
there is none (the robot is then told to stop). A robot that stands inside a keep-out shape leaves
it by the shortest way first. Goal sources never need to know a rule: the tick puts this layer
between them and the planner, and the planner treats the keep-out shapes as obstacles.

Every distance the rules give is measured from the robot's nearest side (RULES.md): a robot
keeps ``rule distance + robot radius + rules.margin_mm`` between its centre and the thing.
Frame: the project's (own goal at negative x), mm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..field import FieldGeometry
from ..settings import RulesSettings
from .game import GameState

EPS = 1.0  # a projected point lands this far inside the legal side of a boundary (mm)
WALL_MM = 20.0  # the air a robot keeps from the field's walls
GOAL_WALL_MM = 20.0  # the goal frame's side walls are this thick (RULES.md: 20 mm)
INF = math.inf

# The rules' own distances (RULES.md): mm from the robot's nearest side.
STOP_BALL_MM = 500.0
DEFENSE_AREA_MM = 200.0
PENALTY_BEHIND_MM = 1000.0
# A ball in play inside our defense area is the keeper's: every other robot keeps this much air
# to it (mm; a defender touching it from entirely inside is a penalty, DEFENDER_IN_DEFENSE_AREA)
KEEPER_BALL_MM = 150.0
NO_TOUCH_MM = 50.0  # a kicker waiting for NORMAL_START keeps this much air to the ball
ESCAPE_ON_MM = 300.0  # a robot leaving a keep-out shape aims this far past its edge
# ... where that point keeps this far from every other robot (centre to centre, mm: the
# planner's expanded circle; a goal inside a crowd leaves the planner no way), else elsewhere
ESCAPE_CLEAR_MM = 300.0
# ... and the straight way there passes this far from every robot ahead on it (centre to
# centre, mm: two radii and some air; out of a disc the robot drives that way, tick/escape.py)
ESCAPE_PASS_MM = 220.0
# The ways out tried, in order: this far past the edge (mm), and out of a disc also this much
# round it (rad: opponents keeping their own distance ring the ball, with gaps)
ESCAPE_STEPS_MM = (ESCAPE_ON_MM, 150.0)
ESCAPE_TURNS = (0.0, 0.3, -0.3, 0.6, -0.6, 0.9, -0.9, 1.2, -1.2)
# A ball rolling faster than this (m/s) has its way ahead kept clear as well (ball_ahead)
BALL_PATH_MIN_SPEED = 0.25


@dataclass(frozen=True, slots=True)
class Disc:
    """Keep-out: the centre stays at least ``r`` from (x, y)."""

    name: str
    x: float
    y: float
    r: float


@dataclass(frozen=True, slots=True)
class Capsule:
    """Keep-out: the centre stays at least ``r`` from the segment (ax, ay)-(bx, by)."""

    name: str
    ax: float
    ay: float
    bx: float
    by: float
    r: float


@dataclass(frozen=True, slots=True)
class Box:
    """An axis-aligned box (a keep-out, or one region of a keep-in); infinite sides allowed."""

    name: str
    x_min: float
    x_max: float
    y_min: float
    y_max: float


@dataclass(frozen=True, slots=True)
class Circle:
    """A keep-in region: the centre stays within ``r`` of (x, y)."""

    name: str
    x: float
    y: float
    r: float


KeepOut = Disc | Capsule | Box
Region = Box | Circle


@dataclass(frozen=True, slots=True)
class KeepIn:
    """The centre stays inside one of ``regions`` (a union)."""

    name: str
    regions: tuple[Region, ...]


@dataclass(frozen=True, slots=True)
class Constraints:
    """What one robot may do this tick. ``names`` lists every active constraint."""

    names: tuple[str, ...]
    stop: bool = False
    speed_cap: float = INF
    keep_out: tuple[KeepOut, ...] = ()
    keep_in: tuple[KeepIn, ...] = ()
    may_enter_own_area: bool = False  # the keeper (and our ball placer)
    opponent_area_mm: float = 0.0  # centre distance the planner keeps from the opponent area
    goal_override: tuple[float, float] | None = None  # where the rules send it (leaving the field)
    field_inset: float | None = None  # how far inside the field lines the centre stays (None: r)
    on_surface: bool = False  # may use the boundary as well: surface_box
    may_enter_opponent_area: bool = False  # our placer (RULES.md §7)
    may_touch_ball: bool = True  # False: the kicker and the dribbler are disarmed
    escape_margin: float = 0.0  # a robot deeper than this inside a keep-out shape leaves it first


# ---------------------------------------------------------------------------------------------
# Building the constraints


def constraints_for(
    game: GameState,
    robot_id: int,
    *,
    kicker: bool,
    excess_rank: int | None,
    ball: tuple[float, float] | None,
    field: FieldGeometry,
    rules: RulesSettings,
    stop_speed: float,
    ball_to: tuple[float, float] | None = None,
) -> Constraints:
    """The constraints of one robot. ``kicker``: the goal source names this robot as the one
    that takes our restart (kick-off, free kick, penalty, ball placement). ``excess_rank``: its
    rank among our robots above ``max_allowed_bots`` (None: it may play). ``ball_to``: where
    a rolling ball will be ``rules.ball_path_s`` from now (:func:`ball_ahead`; None: at rest),
    so that the ball's 500 mm also covers the way it rolls."""
    rr, m = field.robot_radius, rules.margin_mm
    keeper = robot_id == game.keeper_id
    names: list[str] = []
    out: list[KeepOut] = []
    keep_in: list[KeepIn] = []
    cap = INF
    may_enter = keeper
    opp_mm = 0.0
    state = game.state

    if state == "halt":
        return Constraints(("halt",), stop=True, speed_cap=0.0)
    if excess_rank is not None:
        return _leave_field(excess_rank, field)

    stopped = state in ("stop", "timeout")
    if stopped:
        names.append("referee_silent" if game.referee_silent else state)
        cap = stop_speed
        names.append("stop_speed")
    if ball is not None and (stopped or state == "free_kick_theirs"):
        out.append(Disc("ball_500", ball[0], ball[1], STOP_BALL_MM + rr + m))
        if ball_to is not None:
            # a rolling ball reaches a robot that keeps its distance from where the ball is
            # (traced: STOP fouls of robots standing, or waiting to kick, on the ball's way)
            out.append(Capsule("ball_path_500", *ball, *ball_to, STOP_BALL_MM + rr + m))
    if stopped or state in ("free_kick_theirs", "free_kick_ours"):
        opp_mm = DEFENSE_AREA_MM + rr + m
        names.append("opponent_area_200")
    if state.startswith("kickoff") and not game.ball_in_play:
        _kickoff(state, kicker, ball, field, rules, names, out, keep_in)
    inset = None
    placer = False
    if state.startswith("penalty"):
        _penalty(game, keeper, kicker, ball, field, rules, names, out, keep_in)
        if any(k.name == "keeper_on_goal_line" for k in keep_in):
            inset = 0.0  # the keeper stands on its goal line, half outside the field
    if state.startswith("placement") and ball is not None:
        target = game.designated or ball
        if state == "placement_theirs" or not kicker:
            out.append(Capsule("placement_500", ball[0], ball[1], *target, STOP_BALL_MM + rr + m))
        else:
            may_enter = True
            names.append("placer")
            placer = True
    touch = _may_touch(state, game.ball_in_play, kicker)
    if not may_enter:
        a = field.own_penalty_area()
        g = rr + m
        out.append(Box("own_defense_area", a.x_min - INF, a.x_max + g, a.y_min - g, a.y_max + g))
        if touch and ball is not None and a.contains(*ball):
            # the keeper's ball: a robot pushed into the area with it at its dribbler (traced:
            # an opponent drove one in) touched it from entirely inside; it steps away, disarmed
            out.append(Disc("keeper_ball", ball[0], ball[1], KEEPER_BALL_MM + rr + m))
            touch = False
    if opp_mm > 0.0:
        a = field.opponent_penalty_area()
        out.append(
            Box(
                "opponent_area_200",
                a.x_min - opp_mm,
                a.x_max + INF,
                a.y_min - opp_mm,
                a.y_max + opp_mm,
            )
        )
    elif not placer:
        # an attacker touching the ball while partly inside their defense area commits a foul
        # (RULES.md): the centre keeps the radius and the margin from it
        a = field.opponent_penalty_area()
        g = rr + m
        out.append(
            Box("opponent_defense_area", a.x_min - g, a.x_max + INF, a.y_min - g, a.y_max + g)
        )
    if inset is None:
        out += _goal_frames(field)
    names += [s.name for s in out if s.name not in names]
    names += [k.name for k in keep_in]
    if not touch:
        names.append("no_ball_handling")
    return Constraints(
        tuple(dict.fromkeys(names)),
        speed_cap=cap,
        keep_out=tuple(out),
        keep_in=tuple(keep_in),
        may_enter_own_area=may_enter,
        opponent_area_mm=opp_mm,
        field_inset=inset,
        # robots may cross the field lines (RULES.md has no rule against it): the boundary is
        # room to get behind a ball in a corner or to leave the ball's disc by a line; only a
        # rule that puts a robot on a line (the penalty keeper) keeps it to the field box
        on_surface=inset is None,
        may_enter_opponent_area=placer,
        escape_margin=m,
        may_touch_ball=touch,
    )


def _goal_frames(field: FieldGeometry) -> list[KeepOut]:
    """Keep-out boxes round both goals behind their lines: a robot may use the boundary
    (:func:`surface_box`), but not the goal itself or the space behind it, which the frame
    closes off from the field (its centre stays the radius in front of the goal line there,
    as inside the field box, and a radius and ``GOAL_WALL_MM`` clear of the side walls)."""
    memo = _goal_frames_memo
    if memo and memo[0][0] is field:
        return memo[0][1]
    rr = field.robot_radius
    hl = field.half_length
    w = field.goal_width / 2.0 + GOAL_WALL_MM + rr
    frames: list[KeepOut] = [
        Box("goal_frames", -INF, -hl + rr, -w, w),
        Box("goal_frames", hl - rr, INF, -w, w),
    ]
    memo[:] = [(field, frames)]
    return frames


_goal_frames_memo: list[tuple[FieldGeometry, list[KeepOut]]] = []


def in_goal_frame(field: FieldGeometry, x: float, y: float) -> bool:
    """(x, y) is where no robot's centre may be for the goal frames (``goal_frames``): in or
    behind either goal, or within a radius in front of its line there."""
    return any(_inside_out(s, x, y) for s in _goal_frames(field))


def _may_touch(state: str, in_play: bool, kicker: bool) -> bool:
    """Whether a robot may kick or dribble: while the ball is in play (running), and the kicker
    at our restart once the kick is allowed (after NORMAL_START, or at a free kick); nobody
    before NORMAL_START, in a stoppage or at their restart before the ball is in play."""
    if state == "running":
        return True
    if state in ("kickoff_ours", "penalty_ours", "free_kick_ours", "placement_ours"):
        return kicker
    return in_play and state in ("kickoff_theirs", "penalty_theirs", "free_kick_theirs")


def _kickoff(
    state: str,
    kicker: bool,
    ball: tuple[float, float] | None,
    field: FieldGeometry,
    rules: RulesSettings,
    names: list[str],
    out: list[KeepOut],
    keep_in: list[KeepIn],
) -> None:
    rr, m = field.robot_radius, rules.margin_mm
    own_half = Box("own_half", -INF, -(rr + m), -INF, INF)
    ours = state.startswith("kickoff_ours")
    if ours and kicker:
        circle = Circle("centre_circle", 0.0, 0.0, field.center_circle_radius)
        keep_in.append(KeepIn("own_half_or_circle", (own_half, circle)))
        if state.endswith("_prepare") and ball is not None:
            out.append(Disc("no_touch_before_start", ball[0], ball[1], _touch_r(field)))
        return
    keep_in.append(KeepIn("own_half", (own_half,)))
    out.append(Disc("centre_circle", 0.0, 0.0, field.center_circle_radius + rr + m))


def _penalty(
    game: GameState,
    keeper: bool,
    kicker: bool,
    ball: tuple[float, float] | None,
    field: FieldGeometry,
    rules: RulesSettings,
    names: list[str],
    out: list[KeepOut],
    keep_in: list[KeepIn],
) -> None:
    rr, m = field.robot_radius, rules.margin_mm
    theirs = "theirs" in game.state
    spot = ball if ball is not None else game.restart_spot
    if theirs and keeper:
        if not game.ball_in_play:
            hl = field.half_length
            y = max(field.goal_width / 2.0 - rr - m, 0.0)
            line = Box("keeper_on_goal_line", -hl - rr / 2.0, -hl + rr / 2.0, -y, y)
            keep_in.append(KeepIn("keeper_on_goal_line", (line,)))
        return
    if not theirs and kicker:
        if game.state.endswith("_prepare") and spot is not None:
            out.append(Disc("no_touch_before_start", spot[0], spot[1], _touch_r(field)))
        return
    if spot is None:
        return
    if ball is not None:  # not interfering: clear of the ball on their way behind it
        out.append(Disc("clear_of_ball", ball[0], ball[1], _touch_r(field) + m))
    behind = PENALTY_BEHIND_MM + rr + m
    if theirs:  # they attack our goal (-x): behind their ball is +x
        region = Box("behind_ball_1000", spot[0] + behind, INF, -INF, INF)
    else:
        region = Box("behind_ball_1000", -INF, spot[0] - behind, -INF, INF)
    keep_in.append(KeepIn("behind_ball_1000", (region,)))


def _touch_r(field: FieldGeometry) -> float:
    return field.robot_radius + field.ball_radius + NO_TOUCH_MM


def _leave_field(rank: int, field: FieldGeometry) -> Constraints:
    """A robot above the allowed count: off the field by the touch line at the halfway line,
    on our side of it, and stopped there."""
    rr = field.robot_radius
    y = -(field.half_width + min(field.boundary_width - rr, rr + 40.0))
    x = -(2.0 * rr + 40.0) * (rank + 1)
    zone = Box("leave_field", x - rr, x + rr, y - 30.0, y + 30.0)
    return Constraints(
        ("max_allowed_bots", "leave_field"),
        keep_in=(KeepIn("leave_field", (zone,)),),
        goal_override=(x, y),
    )


def ball_ahead(
    x: float, y: float, vx: float, vy: float, rules: RulesSettings
) -> tuple[float, float] | None:
    """Where a ball at (x, y) mm rolling at (vx, vy) m/s will be ``rules.ball_path_s`` from now,
    straight on at that speed (no slowing: the longer way is the safe one); None when it rolls
    slower than ``BALL_PATH_MIN_SPEED`` (a ball at rest, or tracking noise), or the look-ahead is
    off, or the velocity is not finite."""
    horizon = rules.ball_path_s
    speed2 = vx * vx + vy * vy
    if not horizon > 0.0 or not BALL_PATH_MIN_SPEED**2 < speed2 < INF:
        return None
    return x + vx * horizon * 1e3, y + vy * horizon * 1e3


def capsule_discs(s: Capsule) -> list[tuple[float, float, float]]:
    """A capsule as a chain of discs (x, y, r) the planner can avoid: spaced at most r / 2
    apart, so the chain's outline is within 3 % of r of the capsule's."""
    length = math.hypot(s.bx - s.ax, s.by - s.ay)
    n = max(1, math.ceil(length / (s.r / 2.0))) if s.r > 0.0 else 1
    return [(s.ax + (s.bx - s.ax) * k / n, s.ay + (s.by - s.ay) * k / n, s.r) for k in range(n + 1)]


def excess_ranks(
    robot_ids: Sequence[int], keeper_id: int, allowed: int | None, order: str
) -> dict[int, int]:
    """Which of our robots must leave (``max_allowed_bots``), each with its rank: the keeper
    stays; the others are kept in id order (``lowest_ids``: the lowest leave first)."""
    if allowed is None or len(robot_ids) <= allowed:
        return {}
    first_out = sorted((r for r in robot_ids if r != keeper_id), reverse=order == "highest_ids")
    leave = first_out[: len(robot_ids) - max(allowed, 0)]
    return {rid: rank for rank, rid in enumerate(leave)}


# ---------------------------------------------------------------------------------------------
# Checking and moving goals


def field_box(field: FieldGeometry, inset: float | None = None) -> Box:
    """Where a robot's centre may be on the field: the playing area less ``inset`` (its radius
    unless a rule puts it on a line)."""
    memo = _field_box_memo
    if memo:
        f, i, box = memo[0]
        if f is field and (i is inset or (i is not None and inset is not None and _same(i, inset))):
            return box
    r = field.robot_radius if inset is None else inset
    box = Box(
        "field",
        -field.half_length + r,
        field.half_length - r,
        -field.half_width + r,
        field.half_width - r,
    )
    memo[:] = [(field, inset, box)]
    return box


def robot_box(c: Constraints, field: FieldGeometry) -> Box | None:
    """Where the robot's centre may be under ``c``: the whole surface (:func:`surface_box`),
    the field box (:func:`field_box`) when a rule puts it on a line, anywhere (None) when the
    rules send it off the field."""
    if c.goal_override is not None:
        return None
    return surface_box(field) if c.on_surface else field_box(field, c.field_inset)


def surface_box(field: FieldGeometry) -> Box:
    """Where a robot's centre may be off the lines: the whole field surface, boundary included,
    its side ``WALL_MM`` from the walls (a ball lying against a wall is still fetched)."""
    memo = _surface_box_memo
    if memo and memo[0][0] is field:
        return memo[0][1]
    g = field.outer_area()
    r = field.robot_radius + WALL_MM
    box = Box("field", g.x_min + r, g.x_max - r, g.y_min + r, g.y_max - r)
    memo[:] = [(field, box)]
    return box


_surface_box_memo: list[tuple[FieldGeometry, Box]] = []


# The last field box, with the field (identity: frozen) and inset it was built for: every robot of a
# tick asks for the same one.
_field_box_memo: list[tuple[FieldGeometry, float | None, Box]] = []


def _same(a: float, b: float) -> bool:
    """``a`` and ``b`` are the same number, sign of zero included (NaN is never the same)."""
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def violated(x: float, y: float, c: Constraints, field: Box | None) -> list[str]:
    """The names of the constraints (x, y) breaks (``field`` None: off-field is allowed)."""
    bad = [s.name for s in c.keep_out if _inside_out(s, x, y)]
    bad += [k.name for k in c.keep_in if not any(_in_region(g, x, y) for g in k.regions)]
    if field is not None and not _in_box(field, x, y):
        bad.append("field")
    return bad


def legal_goal(
    goal: tuple[float, float],
    robot: tuple[float, float],
    c: Constraints,
    field: FieldGeometry,
    others: Sequence[tuple[float, float]] = (),
) -> tuple[float, float] | None:
    """Where the robot should go: ``goal`` if it breaks nothing, else the nearest point that
    breaks nothing; when the robot stands inside a keep-out shape, the nearest point that gets
    it out (the shortest way), a little further on where that stays clear of ``others`` (the
    centres of the other robots; a point equal to ``robot`` is the robot itself, skipped)."""
    fbox = robot_box(c, field)
    if c.goal_override is not None:
        goal = c.goal_override
    rx, ry = robot
    d = c.escape_margin
    escape = any(_inside_shrunk(s, d, rx, ry) for s in c.keep_out)
    if escape:
        goal = robot  # leave first: the nearest legal point to where it stands
    best = _nearest_legal(goal, c, fbox)
    if escape and best is not None:
        # that point lies just past the shape's edge: a goal so near would have the planner
        # crawl out (its speed cap falls with the distance to the goal); the same way on, a
        # little further (kept on the field: by a line the way out runs along it), if that
        # is legal too and neither it nor the straight way there is in among other robots
        # (:func:`_escape_gap`; out of a disc the robot drives that way, tick/escape.py; the
        # planner found no way through a crowd), else as far out round a disc to either side
        # (opponents keeping their own distance ring the ball, with gaps), else nearer the
        # edge (:func:`_escape_points`); the one clearest of them when each is crowded
        ux, uy = best[0] - rx, best[1] - ry
        n = math.hypot(ux, uy)
        if n > EPS:
            disc = escaping_disc(robot, c)
            chosen, room = best, -INF
            for fx, fy in _escape_points(best, (ux / n, uy / n), disc):
                if fbox is not None:
                    fx = min(max(fx, fbox.x_min), fbox.x_max)
                    fy = min(max(fy, fbox.y_min), fbox.y_max)
                if (fx, fy) != best and violated(fx, fy, c, fbox):
                    continue
                gap = _escape_gap(robot, (fx, fy), others)
                if gap >= 0.0:
                    return fx, fy
                if gap > room:
                    chosen, room = (fx, fy), gap
            return chosen
    return best


def escaping_disc(robot: tuple[float, float], c: Constraints) -> Disc | None:
    """The keep-out disc the robot stands in deeper than ``c.escape_margin`` (the rule's own
    distance), which it is to leave first; None when it stands in none. Inside the rolling
    ball's way (``ball_path_500``), the disc about the way's nearest point to the robot."""
    rx, ry = robot
    d = c.escape_margin
    for s in c.keep_out:
        if isinstance(s, Disc) and _inside_shrunk(s, d, rx, ry):
            return s
        if isinstance(s, Capsule) and s.name == "ball_path_500" and _inside_shrunk(s, d, rx, ry):
            px, py = _segment_point(s, rx, ry)
            return Disc(s.name, px, py, s.r)
    return None


def _escape_gap(
    robot: tuple[float, float], point: tuple[float, float], others: Sequence[tuple[float, float]]
) -> float:
    """How clear a way out to ``point`` is (mm; >= 0: clear): the least of the point's distance
    to the other robots over ``ESCAPE_CLEAR_MM`` and the straight way's distance to the robots
    ahead on it (not those it leaves behind) over ``ESCAPE_PASS_MM``."""
    rx, ry = robot
    px, py = point
    ux, uy = px - rx, py - ry
    length2 = ux * ux + uy * uy
    gap = INF
    for ox, oy in others:
        if (ox, oy) == robot:
            continue
        gap = min(gap, math.hypot(px - ox, py - oy) - ESCAPE_CLEAR_MM)
        along = (ox - rx) * ux + (oy - ry) * uy
        if along <= 0.0 or length2 < EPS:
            continue  # behind the robot as it goes: left behind
        t = min(along / length2, 1.0)
        gap = min(gap, math.hypot(rx + ux * t - ox, ry + uy * t - oy) - ESCAPE_PASS_MM)
    return gap


def _escape_points(
    best: tuple[float, float], u: tuple[float, float], disc: Disc | None
) -> list[tuple[float, float]]:
    """The goals a robot leaving a keep-out shape tries, in order (:func:`legal_goal`): from
    the nearest legal point ``best`` on its edge, ``ESCAPE_STEPS_MM`` further along the way
    out ``u`` (a unit vector), out of a ``disc`` also as far out at ``ESCAPE_TURNS`` round it;
    ``best`` itself last."""
    out: list[tuple[float, float]] = []
    for step in ESCAPE_STEPS_MM:
        if disc is None:
            out.append((best[0] + u[0] * step, best[1] + u[1] * step))
            continue
        r = math.hypot(best[0] - disc.x, best[1] - disc.y) + step
        a0 = math.atan2(best[1] - disc.y, best[0] - disc.x)
        out += [
            (disc.x + r * math.cos(a0 + t), disc.y + r * math.sin(a0 + t)) for t in ESCAPE_TURNS
        ]
    out.append(best)
    return out


def _nearest_legal(
    goal: tuple[float, float], c: Constraints, fbox: Box | None
) -> tuple[float, float] | None:
    """``goal`` if it breaks nothing, else the nearest point that breaks nothing (None: none)."""
    bad = violated(*goal, c, fbox)
    if not bad:
        return goal
    if len(bad) == 1:  # one shape broken: its own nearest legal point is the nearest, if legal
        p = _single_fix(goal, bad[0], c, fbox)
        if p is not None and not violated(*p, c, fbox):
            return p
    best: tuple[float, float] | None = None
    best_d = INF
    for p in _candidates(goal, c, fbox):
        if violated(*p, c, fbox):
            continue
        d = math.hypot(p[0] - goal[0], p[1] - goal[1])
        if d < best_d:
            best, best_d = p, d
    return best


def _inside_shrunk(s: KeepOut, d: float, x: float, y: float) -> bool:
    """True when (x, y) is inside keep-out shape ``s`` less ``d`` all round (the rule's own
    distance without the margin)."""
    if d <= 0.0:
        return _inside_out(s, x, y)
    if isinstance(s, Disc):
        return math.hypot(x - s.x, y - s.y) < s.r - d
    if isinstance(s, Capsule):
        px, py = _segment_point(s, x, y)
        return math.hypot(x - px, y - py) < s.r - d
    return s.x_min + d < x < s.x_max - d and s.y_min + d < y < s.y_max - d


def _single_fix(
    goal: tuple[float, float], name: str, c: Constraints, fbox: Box | None
) -> tuple[float, float] | None:
    """The nearest point that satisfies the one constraint called ``name``."""
    for s in c.keep_out:
        if s.name == name and _inside_out(s, *goal):
            return _push_out(s, *goal)
    for k in c.keep_in:
        if k.name == name:
            return min((_pull_in(g, *goal) for g in k.regions), key=lambda q: _dist(q, goal))
    if name == "field" and fbox is not None:
        return _pull_in(fbox, *goal)
    return None


def _candidates(
    goal: tuple[float, float], c: Constraints, fbox: Box | None
) -> list[tuple[float, float]]:
    """Points to try: the goal pushed through every violated shape in turn (a few rounds), its
    projection on each boundary, and points around every boundary."""
    shapes: list[tuple[KeepOut | Region, bool]] = [(s, False) for s in c.keep_out]
    shapes += [(g, True) for k in c.keep_in for g in k.regions]
    if fbox is not None:
        shapes.append((fbox, True))
    out: list[tuple[float, float]] = []
    p = goal
    for _ in range(6):  # alternating projections: converges where the shapes allow
        for s in c.keep_out:
            if _inside_out(s, *p):
                p = _push_out(s, *p)
        for k in c.keep_in:
            if not any(_in_region(g, *p) for g in k.regions):
                p = min((_pull_in(g, *p) for g in k.regions), key=lambda q: _dist(q, p))
        if fbox is not None and not _in_box(fbox, *p):
            p = _pull_in(fbox, *p)
        out.append(p)
    for shape, keep_in in shapes:
        out += _boundary(shape, keep_in, goal)
    return out


def _dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _in_box(b: Box, x: float, y: float) -> bool:
    return b.x_min <= x <= b.x_max and b.y_min <= y <= b.y_max


def _in_region(g: Region, x: float, y: float) -> bool:
    if isinstance(g, Box):
        return _in_box(g, x, y)
    return math.hypot(x - g.x, y - g.y) <= g.r


def _segment_point(s: Capsule, x: float, y: float) -> tuple[float, float]:
    dx, dy = s.bx - s.ax, s.by - s.ay
    n2 = dx * dx + dy * dy
    t = 0.0 if n2 <= 0.0 else max(0.0, min(1.0, ((x - s.ax) * dx + (y - s.ay) * dy) / n2))
    return s.ax + t * dx, s.ay + t * dy


def _inside_out(s: KeepOut, x: float, y: float) -> bool:
    """True when (x, y) is inside keep-out shape ``s`` (where it must not be)."""
    if isinstance(s, Disc):
        return math.hypot(x - s.x, y - s.y) < s.r
    if isinstance(s, Capsule):
        px, py = _segment_point(s, x, y)
        return math.hypot(x - px, y - py) < s.r
    return s.x_min < x < s.x_max and s.y_min < y < s.y_max


def _radial(cx: float, cy: float, r: float, x: float, y: float) -> tuple[float, float]:
    dx, dy = x - cx, y - cy
    d = math.hypot(dx, dy)
    if d < 1e-9:
        dx, dy, d = 1.0, 0.0, 1.0
    return cx + dx / d * r, cy + dy / d * r


def _push_out(s: KeepOut, x: float, y: float) -> tuple[float, float]:
    """The nearest point outside keep-out shape ``s``."""
    if isinstance(s, Disc):
        return _radial(s.x, s.y, s.r + EPS, x, y)
    if isinstance(s, Capsule):
        px, py = _segment_point(s, x, y)
        if math.hypot(x - px, y - py) < 1e-9:  # on the segment: out sideways
            dx, dy = s.bx - s.ax, s.by - s.ay
            n = math.hypot(dx, dy) or 1.0
            return px - dy / n * (s.r + EPS), py + dx / n * (s.r + EPS)
        return _radial(px, py, s.r + EPS, x, y)
    options = [
        (x - s.x_min, s.x_min - EPS, y),
        (s.x_max - x, s.x_max + EPS, y),
        (y - s.y_min, x, s.y_min - EPS),
        (s.y_max - y, x, s.y_max + EPS),
    ]
    _, px, py = min(o for o in options if math.isfinite(o[0]))
    return px, py


def _pull_in(g: Region, x: float, y: float) -> tuple[float, float]:
    """The nearest point inside region ``g``."""
    if isinstance(g, Circle):
        if math.hypot(x - g.x, y - g.y) <= g.r:
            return x, y
        return _radial(g.x, g.y, max(g.r - EPS, 0.0), x, y)
    return (
        min(max(x, g.x_min + EPS if math.isfinite(g.x_min) else x), g.x_max - EPS),
        min(max(y, g.y_min + EPS if math.isfinite(g.y_min) else y), g.y_max - EPS),
    )


def _boundary(
    s: KeepOut | Region, keep_in: bool, goal: tuple[float, float]
) -> list[tuple[float, float]]:
    """Points just on the legal side of the boundary of ``s`` (inside a keep-in region, outside
    a keep-out shape): its nearest point to the goal and points all round it."""
    gx, gy = goal
    if isinstance(s, Disc | Circle):
        r = s.r + EPS if isinstance(s, Disc) else max(s.r - EPS, 0.0)
        pts = [_radial(s.x, s.y, r, gx, gy)]
        pts += [(s.x + r * math.cos(a), s.y + r * math.sin(a)) for a in _ANGLES]
        return pts
    if isinstance(s, Capsule):
        r = s.r + EPS
        pts = [_push_out(s, gx, gy)] if _inside_out(s, gx, gy) else []
        for a in _ANGLES:
            for cx, cy in ((s.ax, s.ay), (s.bx, s.by)):
                pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
        dx, dy = s.bx - s.ax, s.by - s.ay
        n = math.hypot(dx, dy) or 1.0
        nx, ny = -dy / n * r, dx / n * r
        for i in range(9):
            t = i / 8.0
            px, py = s.ax + t * dx, s.ay + t * dy
            pts += [(px + nx, py + ny), (px - nx, py - ny)]
        return pts
    e = -EPS if keep_in else EPS
    xs = [v for v in (s.x_min - e, s.x_max + e) if math.isfinite(v)]
    ys = [v for v in (s.y_min - e, s.y_max + e) if math.isfinite(v)]
    pts = [(x, y) for x in xs for y in ys]
    cx = min(max(gx, s.x_min - e), s.x_max + e)
    cy = min(max(gy, s.y_min - e), s.y_max + e)
    pts += [(x, cy) for x in xs] + [(cx, y) for y in ys]
    if keep_in:
        pts.append(_pull_in(s, gx, gy))
    else:
        pts.append(_push_out(s, gx, gy))
    return pts


_ANGLES = tuple(2.0 * math.pi * k / 32.0 for k in range(32))
