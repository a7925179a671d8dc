"""The improved mode in a standing scene (issue 14): the whole path planned once, its corners
rounded, a time-optimal speed profile along it, and the robot kept on it. Pure and
deterministic: the path lives in the planner state (``TrackState``).

1. Path. The avoidance rules' own path from the robot to the target (``route.route_points``:
   tangent points round the groups, the side of the first group chosen by the whole way round),
   drawn on tangent circles ``swing`` larger than the clearance circles.
2. Corners. Each corner of angle beta is rounded by the arc of radius R = swing / (sec(beta/2)
   - 1): its apex cuts at most ``swing`` into the corner, so the rounded path never comes closer
   than the clearance circle to the robot it bends round; an arc takes at most half of a leg
   between two corners and all of the last leg (less 1 mm). The rounded path is checked
   against every robot's clearance circle and the keep-out rectangles; a path that fails is
   not used (the reactive rules drive instead).
3. Profile. On an arc the speed is at most sqrt(a_lat R); from the target (0) back, at most
   sqrt(v^2 + 2 a d) (the braking curve at ``improved_decel``); the command ramps up at
   ``improved_accel`` toward it, read one tick ahead (the command acts a tick late).
4. Tracking. The heading is the path's direction one tick ahead, turned toward the path by
   atan(k e / v) for a cross-track error e (k = ``_CROSS_GAIN``). ``nearest`` finds the point
   of the path nearest the robot, skipping blocks of samples that lie further than the best.
5. Validity. A path holds while the goal is the same, every robot stands (slower than
   ``predict_min_speed``) within ``_MOVED_MM`` of where it stood when the path was planned, no
   ball or rule disc is avoided, and the robot is within ``_OFF_PATH_MM`` of the path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .avoidance import Obstacle
from .penalty import PenaltyZone, segment_hits_rect
from .types import PlannerState

Point = tuple[float, float]
# Samples along the path: straight parts at most this far apart (mm), arcs this many rad.
_STEP_MM = 100.0
_ARC_RAD = 0.15
# A robot that moved further than this (mm) since the path was planned invalidates it.
_MOVED_MM = 30.0
# The robot further than this (mm) from its path: the path is dropped.
_OFF_PATH_MM = 120.0
# Cross-track gain (1/s): the heading turns by atan(k e / v) toward the path.
_CROSS_GAIN = 3.0
# Legs shorter than this (mm) are the steps of a wrap round one circle: one corner.
_MERGE_MM = 600.0
# A corner's arc keeps this much (mm) of its room to the nearest clearance circle.
_ROOM_MARGIN_MM = 5.0
# A path from inside a clearance circle may come this much (mm) closer than its start.
_START_SLACK_MM = 10.0
# On an arc at least this share of the deceleration is left for braking along the path.
_MIN_ALONG = 0.3
# How far (samples) the nearest point is searched ahead of the last one.
_SEARCH = 30
# ``nearest`` skips a block of this many segments when the circle holding them lies further
# than the nearest point found so far (the result is the same as searching every segment).
_BLOCK = 5


@dataclass(frozen=True, slots=True)
class TrackedPath:
    """A planned path: samples (mm), their arc length (mm) and profile speed (m/s); the target
    and goal it leads to; the robots (id, x, y) it was planned round."""

    xs: tuple[float, ...]
    ys: tuple[float, ...]
    s: tuple[float, ...]
    v: tuple[float, ...]
    goal_x: float
    goal_y: float
    scene: tuple[tuple[int, float, float], ...]
    # per segment k (samples k -> k + 1): start x, y, vector x, y and its squared length;
    # per block of ``_BLOCK`` segments from k = _BLOCK j: a circle (x, y, r) holding them.
    # Computed from the samples (``__post_init__``): ``nearest`` reads them every tick.
    segs: tuple[tuple[float, float, float, float, float], ...] = ()
    blocks: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        xs, ys = self.xs, self.ys
        segs = []
        for k in range(len(xs) - 1):
            bx = xs[k + 1] - xs[k]
            by = ys[k + 1] - ys[k]
            segs.append((xs[k], ys[k], bx, by, bx * bx + by * by))
        blocks = []
        for j in range(0, len(segs), _BLOCK):
            px = xs[j : j + _BLOCK + 1]
            py = ys[j : j + _BLOCK + 1]
            cx = 0.5 * (min(px) + max(px))
            cy = 0.5 * (min(py) + max(py))
            r2 = max((a - cx) * (a - cx) + (b - cy) * (b - cy) for a, b in zip(px, py, strict=True))
            blocks.append((cx, cy, math.sqrt(r2) + 1e-6))
        object.__setattr__(self, "segs", tuple(segs))
        object.__setattr__(self, "blocks", tuple(blocks))


@dataclass(frozen=True, slots=True)
class TrackState(PlannerState):
    """The planner state with the improved mode's path (None: none) and the sample the robot
    was nearest last tick."""

    path: TrackedPath | None = None
    index: int = 0


def merged_corners(points: Sequence[Point], min_leg: float) -> list[Point]:
    """``points`` with every leg shorter than ``min_leg`` (the steps of a wrap round one circle)
    folded into one corner: where the leg before it and the leg after it meet."""
    pts = [points[0]]
    for p in points[1:]:
        if math.dist(p, pts[-1]) > 1.0:
            pts.append(p)
    changed = True
    while changed and len(pts) > 3:
        changed = False
        for i in range(1, len(pts) - 2):
            if math.dist(pts[i], pts[i + 1]) >= min_leg:
                continue
            k = _meet(pts[i - 1], pts[i], pts[i + 1], pts[i + 2])
            if k is None:
                continue
            pts[i : i + 2] = [k]
            changed = True
            break
    return pts


def _meet(a: Point, b: Point, c: Point, d: Point) -> Point | None:
    """Where the line a->b (beyond b) meets the line d->c (beyond c); None when they do not
    meet ahead of both within 3 m."""
    ux, uy = b[0] - a[0], b[1] - a[1]
    wx, wy = c[0] - d[0], c[1] - d[1]
    den = ux * wy - uy * wx
    if abs(den) < 1e-9:
        return None
    qx, qy = d[0] - a[0], d[1] - a[1]
    t = (qx * wy - qy * wx) / den
    u = (qx * uy - qy * ux) / den
    if t < 1.0 or u < 1.0:
        return None
    k = (a[0] + ux * t, a[1] + uy * t)
    if math.dist(k, b) > 3000.0 or math.dist(k, c) > 3000.0:
        return None
    return k


def rounded_path(
    points: Sequence[Point],
    obstacles: Sequence[tuple[float, float, float]],
    a_lat: float,
    decel: float,
    v_max: float,
) -> tuple[list[float], list[float], list[float], list[float]]:
    """Samples (xs, ys, s, v) of the polyline ``points`` with its corners rounded and its speed
    profile (module docstring, 2 and 3). A corner's arc cuts into it at most as far as its
    room: the corner's distance to the nearest clearance circle of ``obstacles`` (x, y, r).
    ``a_lat``, ``decel`` m/s^2, ``v_max`` m/s."""
    pts = merged_corners(points, _MERGE_MM)
    n = len(pts)
    legs = [math.dist(pts[i], pts[i + 1]) for i in range(n - 1)]
    units = [
        ((pts[i + 1][0] - pts[i][0]) / legs[i], (pts[i + 1][1] - pts[i][1]) / legs[i])
        for i in range(n - 1)
    ]
    # per interior vertex: (tangent length t, radius R, turn sign, beta)
    arcs: list[tuple[float, float, float, float]] = [(0.0, math.inf, 0.0, 0.0)]
    for i in range(1, n - 1):
        (ux, uy), (wx, wy) = units[i - 1], units[i]
        cos_b = max(min(ux * wx + uy * wy, 1.0), -1.0)
        beta = math.acos(cos_b)
        if beta < 1e-3:
            arcs.append((0.0, math.inf, 0.0, 0.0))
            continue
        tan_h = math.tan(0.5 * beta)
        kx, ky = pts[i]
        room = min((math.hypot(kx - ox, ky - oy) - r for ox, oy, r in obstacles), default=1e4)
        room = max(room - _ROOM_MARGIN_MM, 0.0)
        radius = room / max(1.0 / math.cos(0.5 * beta) - 1.0, 1e-9)
        # an arc takes at most half of a leg between two corners, all of the last one
        after = legs[i] - 1.0 if i == n - 2 else 0.5 * legs[i]
        radius = min(radius, min(0.5 * legs[i - 1], after) / tan_h)
        sign = 1.0 if ux * wy - uy * wx > 0.0 else -1.0
        # a circle off the corner's bisector may come nearer the arc than the apex: shrink
        for _ in range(6):
            if _arc_clear(kx, ky, ux, uy, sign, beta, radius, obstacles):
                break
            radius *= 0.6
        else:
            radius = 0.0
        arcs.append((radius * tan_h, radius, sign, beta))
    arcs.append((0.0, math.inf, 0.0, 0.0))
    xs: list[float] = []
    ys: list[float] = []
    lim: list[float] = []
    curv: list[float] = []  # curvature (1/mm) of the piece that ends at each sample

    def add(x: float, y: float, v: float, c: float = 0.0) -> None:
        xs.append(x)
        ys.append(y)
        lim.append(v)
        curv.append(c)

    add(pts[0][0], pts[0][1], v_max)
    for i in range(n - 1):
        ux, uy = units[i]
        t0 = arcs[i][0]
        t1 = arcs[i + 1][0]
        x0, y0 = pts[i][0] + ux * t0, pts[i][1] + uy * t0
        length = max(legs[i] - t0 - t1, 0.0)
        k = max(math.ceil(length / _STEP_MM), 1)
        for j in range(1, k + 1):
            add(x0 + ux * length * j / k, y0 + uy * length * j / k, v_max)
        t, radius, sign, beta = arcs[i + 1]
        if t <= 0.0 or i + 1 >= n - 1:
            continue
        # the arc from the end of this leg round the vertex: centre on the turn's side
        sx, sy = xs[-1], ys[-1]
        cx, cy = sx - sign * uy * radius, sy + sign * ux * radius
        a0 = math.atan2(sy - cy, sx - cx)
        m = max(math.ceil(beta / _ARC_RAD), 1)
        v_arc = min(math.sqrt(a_lat * radius * 1e-3), v_max)
        lim[-1] = min(lim[-1], v_arc)
        for j in range(1, m + 1):
            a = a0 + sign * beta * j / m
            add(cx + radius * math.cos(a), cy + radius * math.sin(a), v_arc, 1.0 / radius)
    s = [0.0]
    for k in range(1, len(xs)):
        s.append(s[-1] + math.hypot(xs[k] - xs[k - 1], ys[k] - ys[k - 1]))
    v = list(lim)
    v[-1] = 0.0
    for k in range(len(v) - 2, -1, -1):
        # on an arc the turn takes its share of the deceleration (a friction circle)
        lat = v[k + 1] * v[k + 1] * curv[k + 1] * 1e3
        along = math.sqrt(max(decel * decel - lat * lat, (_MIN_ALONG * decel) ** 2))
        v[k] = min(v[k], math.sqrt(v[k + 1] * v[k + 1] + 2e-3 * along * (s[k + 1] - s[k])))
    return xs, ys, s, v


def _arc_clear(
    kx: float,
    ky: float,
    ux: float,
    uy: float,
    sign: float,
    beta: float,
    radius: float,
    obstacles: Sequence[tuple[float, float, float]],
) -> bool:
    """True when the arc of ``radius`` rounding the corner (kx, ky) (incoming unit direction
    (ux, uy), turn ``sign``, angle ``beta``) keeps out of every clearance circle."""
    t = radius * math.tan(0.5 * beta)
    sx, sy = kx - ux * t, ky - uy * t
    cx, cy = sx - sign * uy * radius, sy + sign * ux * radius
    a0 = math.atan2(sy - cy, sx - cx)
    m = max(math.ceil(beta / _ARC_RAD), 1)
    for j in range(m + 1):
        a = a0 + sign * beta * j / m
        px, py = cx + radius * math.cos(a), cy + radius * math.sin(a)
        for ox, oy, r in obstacles:
            if math.hypot(px - ox, py - oy) < r:
                return False
    return True


def profile_time(s: Sequence[float], v: Sequence[float], v0: float, accel: float) -> float:
    """The time (s) to drive a profile from speed ``v0`` (m/s), speeding up at ``accel``
    (m/s^2) where the profile allows: the cost by which candidate paths are compared."""
    two_a = 2.0 * accel * 1e-3
    cur = min(v0, v[0]) if v else 0.0
    total = 0.0
    for k in range(1, len(s)):
        ds = s[k] - s[k - 1]
        nxt = min(v[k], math.sqrt(cur * cur + two_a * ds))
        mean = 0.5 * (cur + nxt)
        total += ds * 1e-3 / mean if mean > 1e-6 else math.inf
        cur = nxt
    return total


def path_is_clear(
    xs: Sequence[float],
    ys: Sequence[float],
    obstacles: Sequence[Obstacle],
    zones: Sequence[PenaltyZone],
    tx: float,
    ty: float,
    start_x: float,
    start_y: float,
) -> bool:
    """True when every sample keeps out of every clearance circle (shrunk, as the rules shrink
    them, to the target's distance minus 1 mm, or to the start's less ``_START_SLACK_MM``) and
    every segment out of every keep-out rectangle."""
    for ox, oy, r, _e, _id in obstacles:
        r = min(r, math.hypot(tx - ox, ty - oy) - 1.0)
        start = math.hypot(start_x - ox, start_y - oy)
        if start < r + _START_SLACK_MM:  # a robot starting inside: may not close in much more
            r = start - _START_SLACK_MM
        r2 = (r - 1.0) * (r - 1.0) if r > 1.0 else 0.0
        for x, y in zip(xs, ys, strict=True):
            dx = x - ox
            dy = y - oy
            if dx * dx + dy * dy < r2:
                return False
    for z in zones:
        for k in range(len(xs) - 1):
            if segment_hits_rect(xs[k], ys[k], xs[k + 1], ys[k + 1], z):
                return False
    return True


def nearest(path: TrackedPath, x: float, y: float, start: int) -> tuple[int, float, float]:
    """(segment index k, arc length of the nearest point, signed cross-track error mm; + when
    the robot is left of the path) on the segments from ``start`` on (at most ``_SEARCH``)."""
    xs, ys, s = path.xs, path.ys, path.s
    segs, blocks = path.segs, path.blocks
    last = len(xs) - 1
    best = (start, s[min(start, last)], math.inf)
    best_d2 = math.inf
    best_d = math.inf
    k = max(start, 0)
    hi = min(start + _SEARCH, last)
    while k < hi:
        if k % _BLOCK == 0 and best_d < math.inf:
            cx, cy, r = blocks[k // _BLOCK]
            if math.hypot(x - cx, y - cy) - r > best_d + 1e-6:
                k += _BLOCK  # every segment of the block is further than the best
                continue
        ax, ay, bx, by, l2 = segs[k]
        u = 0.0 if l2 < 1e-9 else max(min(((x - ax) * bx + (y - ay) * by) / l2, 1.0), 0.0)
        px, py = ax + u * bx - x, ay + u * by - y
        d2 = px * px + py * py
        if d2 < best_d2:
            best_d2 = d2
            best_d = math.sqrt(d2)
            length = math.sqrt(l2)
            cross = (bx * (y - ay) - by * (x - ax)) / length if length > 1e-9 else 0.0
            best = (k, s[k] + u * length, cross)
        k += 1
    if best_d2 == math.inf:
        k = min(start, last)
        return k, s[k], math.hypot(xs[k] - x, ys[k] - y)
    return best


def at(path: TrackedPath, k: int, s_at: float) -> tuple[float, float, float, float]:
    """(x, y, unit direction x, y) and the profile speed at arc length ``s_at`` (searching on
    from segment k); the end of the path beyond it."""
    xs, ys, s, v = path.xs, path.ys, path.s, path.v
    last = len(xs) - 1
    while k < last - 1 and s[k + 1] < s_at:
        k += 1
    k = min(k, last - 1)
    seg = s[k + 1] - s[k]
    u = 0.0 if seg < 1e-9 else max(min((s_at - s[k]) / seg, 1.0), 0.0)
    dx = xs[k + 1] - xs[k]
    dy = ys[k + 1] - ys[k]
    norm = math.hypot(dx, dy)
    if norm < 1e-9:
        return 1.0, 0.0, v[k], 0.0
    return dx / norm, dy / norm, v[k] + u * (v[k + 1] - v[k]), s[last] - s_at


def heading_and_speed(
    path: TrackedPath, x: float, y: float, speed: float, index: int, tick_s: float
) -> tuple[float, float, float, float, int, float] | None:
    """(unit heading x, y, profile speed m/s, path left mm, segment index, cross-track mm) for
    a robot at (x, y) moving at ``speed`` m/s, or None when it is off its path."""
    k, s_near, cross = nearest(path, x, y, index)
    if abs(cross) > _OFF_PATH_MM:
        return None
    ahead = max(speed, 0.2) * tick_s * 1e3
    ux, uy, _v1, _left = at(path, k, s_near + ahead)
    _ux2, _uy2, v_prof, left = at(path, k, s_near + 2.0 * ahead)
    turn = -math.atan(_CROSS_GAIN * cross / (max(speed, 0.2) * 1e3))
    c = math.cos(turn)
    sn = math.sin(turn)
    return ux * c - uy * sn, ux * sn + uy * c, v_prof, left, k, cross
