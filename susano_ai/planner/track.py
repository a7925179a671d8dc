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
6. A smooth curve in time (``TimedPath``), where the way bends. ``bezier_path``: the cubic
   Bezier curve from the robot to the target, its two inner control points searched, with the
   shortest time-optimal profile at the robot's acceleration taken as a vector (along and
   across the path together: ``friction_profile``) that keeps out of every clearance circle;
   ``timed_samples``: where the robot is at every tick along it. ``timed_command`` drives it in
   time: the trajectory's velocity over the tick the command acts in, plus a small correction
   toward where the trajectory is (a velocity-commanded robot follows a feasible trajectory
   nearly exactly, so no margin for tracking is left in the path or the profile).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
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

# Samples of a Bezier curve (``bezier_path``): while searching, and the one driven.
_BEZ_SEARCH = 32
_BEZ_FINAL = 240
# The coarse search keeps this much (mm) more than the clearance (its samples lie further apart).
_BEZ_SEARCH_SLACK_MM = 6.0
# The search's seeds: control points at these multiples of the distance to the corners.
_BEZ_SEEDS = (0.7, 1.0, 1.3, 1.6, 2.0)
# Control-point search steps (mm): coarsest, finest.
_BEZ_STEP0_MM = 400.0
_BEZ_STEP_MIN_MM = 12.0
# Timed tracking: position error gain (1/s); a timed path is dropped when the robot is this far
# (mm) from where it should be.
_TIME_GAIN = 2.0
_TIME_OFF_MM = 100.0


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
class TimedPath:
    """A planned trajectory: the robot's position (mm) at every tick from ``t0_ns`` (the tick
    after planning, when the first command acts) to the target; the goal and scene it was
    planned for, as ``TrackedPath``."""

    px: tuple[float, ...]
    py: tuple[float, ...]
    t0_ns: int
    dt_ns: int
    goal_x: float
    goal_y: float
    scene: tuple[tuple[int, float, float], ...]


@dataclass(frozen=True, slots=True)
class TrackState(PlannerState):
    """The planner state with the improved mode's path (None: none), the sample the robot
    was nearest last tick and the velocity (m/s) it was commanded last tick."""

    path: TrackedPath | TimedPath | None = None
    index: int = 0
    cmd_vx: float = 0.0
    cmd_vy: float = 0.0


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
    discs: list[tuple[float, float, float]] = []
    for ox, oy, r, _e, _id in obstacles:
        r = min(r, math.hypot(tx - ox, ty - oy) - 1.0)
        start = math.hypot(start_x - ox, start_y - oy)
        if start < r + _START_SLACK_MM:  # a robot starting inside: may not close in much more
            r = start - _START_SLACK_MM
        discs.append((ox, oy, (r - 1.0) * (r - 1.0) if r > 1.0 else 0.0))
    return _samples_clear(xs, ys, discs, zones)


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


def bezier_at(p: Sequence[Point], u: float) -> Point:
    """The cubic Bezier curve p0..p3 at the parameter ``u``."""
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = p
    w = 1.0 - u
    b0 = w * w * w
    b1 = 3.0 * u * w * w
    b2 = 3.0 * u * u * w
    b3 = u * u * u
    return b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3, b0 * y0 + b1 * y1 + b2 * y2 + b3 * y3


def bezier(p: Sequence[Point], n: int) -> tuple[list[float], list[float]]:
    """``n + 1`` samples (uniform in the parameter) of the cubic Bezier curve p0..p3."""
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = p
    weights = _BERNSTEIN.get(n)
    if weights is None:
        weights = _BERNSTEIN[n] = tuple(_bernstein(i / n) for i in range(n + 1))
    xs = [b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3 for b0, b1, b2, b3 in weights]
    ys = [b0 * y0 + b1 * y1 + b2 * y2 + b3 * y3 for b0, b1, b2, b3 in weights]
    return xs, ys


def _bernstein(u: float) -> tuple[float, float, float, float]:
    w = 1.0 - u
    return w * w * w, 3.0 * u * w * w, 3.0 * u * u * w, u * u * u


# The cubic Bernstein weights at n + 1 samples, by n (``bezier`` samples few sizes).
_BERNSTEIN: dict[int, tuple[tuple[float, float, float, float], ...]] = {}


def curvatures(xs: Sequence[float], ys: Sequence[float]) -> list[float]:
    """The curvature (1/mm) at every sample: of the circle through it and its two neighbours
    (0 at the ends)."""
    n = len(xs)
    out = [0.0] * n
    for k in range(1, n - 1):
        ax = xs[k] - xs[k - 1]
        ay = ys[k] - ys[k - 1]
        bx = xs[k + 1] - xs[k]
        by = ys[k + 1] - ys[k]
        den = math.hypot(ax, ay) * math.hypot(bx, by) * math.hypot(ax + bx, ay + by)
        if den > 1e-12:
            out[k] = abs(2.0 * (ax * by - ay * bx)) / den
    return out


def friction_profile(
    xs: Sequence[float],
    ys: Sequence[float],
    curv: Sequence[float],
    accel: float,
    v_max: float,
    v0: float,
) -> tuple[list[float], list[float], float]:
    """(s mm, v m/s, time s): the time-optimal speed along the samples for a robot whose
    acceleration is at most ``accel`` (m/s^2) as a vector (along the path and across it
    together: a friction circle), at most ``v_max``, from ``v0`` to rest at the end."""
    n = len(xs)
    hypot = math.hypot
    sqrt = math.sqrt
    ds = [hypot(xs[k + 1] - xs[k], ys[k + 1] - ys[k]) * 2e-3 for k in range(n - 1)]  # 2 ds, m
    a2 = accel * accel
    kap = [c * 1e3 for c in curv]  # 1/m
    top = v_max * v_max
    # in squared speeds: the lateral acceleration w kappa, the rest of the circle along the path
    w = [top if c * top <= accel else accel / c for c in kap]
    w[-1] = 0.0
    w[0] = min(w[0], v0 * v0)
    for k in range(n - 2, -1, -1):
        nxt = w[k + 1]
        lat = nxt * kap[k + 1]
        lim = nxt + ds[k] * sqrt(a2 - lat * lat if lat < accel else 0.0)
        if lim < w[k]:
            w[k] = lim
    for k in range(1, n):
        prev = w[k - 1]
        lat = prev * kap[k - 1]
        lim = prev + ds[k - 1] * sqrt(a2 - lat * lat if lat < accel else 0.0)
        if lim < w[k]:
            w[k] = lim
    v = [sqrt(x) for x in w]
    total = 0.0
    s = [0.0] * n
    for k in range(1, n):
        d = ds[k - 1] * 0.5
        s[k] = s[k - 1] + d * 1e3
        mean = 0.5 * (v[k] + v[k - 1])
        total += d / mean if mean > 1e-9 else math.inf
    return s, v, total


def timed_samples(
    xs: Sequence[float],
    ys: Sequence[float],
    s: Sequence[float],
    v: Sequence[float],
    dt_s: float,
    at_index: Callable[[float], Point] | None = None,
) -> tuple[list[float], list[float]]:
    """The position (mm) at every tick of ``dt_s`` along the profile (s, v), from the first
    sample to the last (included). Between two samples the acceleration along the path is
    constant."""
    n = len(xs)
    times = [0.0] * n
    for k in range(1, n):
        mean = 0.5 * (v[k] + v[k - 1])
        times[k] = times[k - 1] + ((s[k] - s[k - 1]) * 1e-3 / mean if mean > 1e-9 else 0.0)
    px = [xs[0]]
    py = [ys[0]]
    k = 0
    j = 1
    end = times[-1]
    while j * dt_s < end:
        t = j * dt_s
        while k < n - 2 and times[k + 1] < t:
            k += 1
        seg_t = times[k + 1] - times[k]
        if seg_t <= 1e-12:
            u = 1.0
        else:
            tau = t - times[k]
            # constant acceleration on the segment: the distance covered after tau
            dv = v[k + 1] - v[k]
            ds = v[k] * tau + 0.5 * dv / seg_t * tau * tau
            seg_s = s[k + 1] - s[k]
            u = min(max(ds * 1e3 / seg_s, 0.0), 1.0) if seg_s > 1e-9 else 1.0
        if at_index is None:
            px.append(xs[k] + u * (xs[k + 1] - xs[k]))
            py.append(ys[k] + u * (ys[k + 1] - ys[k]))
        else:
            x, y = at_index(k + u)
            px.append(x)
            py.append(y)
        j += 1
    px.append(xs[-1])
    py.append(ys[-1])
    return px, py


def bezier_path(
    start: Point,
    target: Point,
    corners: Sequence[Point],
    circles: Sequence[tuple[float, float, float]],
    bounds: tuple[float, float, float, float],
    zones: Sequence[PenaltyZone],
    accel: float,
    v_max: float,
    velocity: tuple[float, float],
) -> tuple[float, list[float], list[float], tuple[Point, Point, Point, Point], float] | None:
    """The cubic Bezier curve from ``start`` to ``target`` with the shortest friction-circle
    profile (``friction_profile``) that keeps out of every circle (x, y, r), inside ``bounds``
    (x_min, x_max, y_min, y_max) and out of the keep-out rectangles: (time s, xs, ys, control
    points, start speed m/s), or None when no curve tried is clear.

    ``corners``, the corners of the rules' path, seed the search: control points on the lines
    from the ends through the first and the last corner, at ``_BEZ_SEEDS`` times their
    distance. Then the four control coordinates are searched one at a time (on ``_BEZ_SEARCH``
    samples, the clearance grown by ``_BEZ_SEARCH_SLACK_MM`` where the ends leave room), the
    step halving from ``_BEZ_STEP0_MM`` to ``_BEZ_STEP_MIN_MM``; the result on ``_BEZ_FINAL``
    samples. The profile starts at the part of ``velocity`` (m/s) along the curve."""
    sx, sy = start
    tx, ty = target
    vx, vy = velocity
    # the coarse search's slack, less where a circle comes nearer the start or target
    coarse = [
        (ox, oy, r + max(min(_BEZ_SEARCH_SLACK_MM, math.hypot(sx - ox, sy - oy) - r - 0.5,
                             math.hypot(tx - ox, ty - oy) - r - 0.5), 0.0))
        for ox, oy, r in circles
    ]  # fmt: skip
    k1 = corners[0] if corners else target
    k2 = corners[-1] if corners else start

    def curve(q: Sequence[float]) -> tuple[Point, Point, Point, Point]:
        return (sx, sy), (sx + q[0], sy + q[1]), (tx + q[2], ty + q[3]), (tx, ty)

    def start_speed(q: Sequence[float]) -> float:
        norm = math.hypot(q[0], q[1])
        return max((vx * q[0] + vy * q[1]) / norm, 0.0) if norm > 1e-9 else 0.0

    def cost(q: Sequence[float], n: int, check: Sequence[tuple[float, float, float]]) -> float:
        pts = curve(q)
        xs, ys = bezier(pts, n)
        # the curve lies inside the box of its control points: only what meets it is checked
        x0 = min(p[0] for p in pts)
        x1 = max(p[0] for p in pts)
        y0 = min(p[1] for p in pts)
        y1 = max(p[1] for p in pts)
        near = [c for c in check if x0 - c[2] < c[0] < x1 + c[2] and y0 - c[2] < c[1] < y1 + c[2]]
        rects = [
            z for z in zones if z.x_min < x1 and z.x_max > x0 and z.y_min < y1 and z.y_max > y0
        ]
        if not _clear(xs, ys, near, bounds, rects):
            return math.inf
        return friction_profile(xs, ys, curvatures(xs, ys), accel, v_max, start_speed(q))[2]

    q: list[float] = []
    best = math.inf
    for lam in _BEZ_SEEDS:
        seed = [lam * (k1[0] - sx), lam * (k1[1] - sy), lam * (k2[0] - tx), lam * (k2[1] - ty)]
        c = cost(seed, _BEZ_SEARCH, coarse)
        if c < best:
            best, q = c, seed
    if not q:
        return None
    step = _BEZ_STEP0_MM
    while step >= _BEZ_STEP_MIN_MM:
        moved = False
        for i in range(4):
            for d in (step, -step):
                trial = list(q)
                trial[i] += d
                c = cost(trial, _BEZ_SEARCH, coarse)
                if c < best:
                    best, q, moved = c, trial, True
        if not moved:
            step *= 0.5
    total = cost(q, _BEZ_FINAL, circles)
    if not math.isfinite(total):
        return None
    pts = curve(q)
    xs, ys = bezier(pts, _BEZ_FINAL)
    return total, xs, ys, pts, start_speed(q)


def _clear(
    xs: Sequence[float],
    ys: Sequence[float],
    circles: Sequence[tuple[float, float, float]],
    bounds: tuple[float, float, float, float],
    zones: Sequence[PenaltyZone],
) -> bool:
    """True when every sample keeps out of every circle (x, y, r), inside ``bounds`` and every
    segment out of every keep-out rectangle."""
    x_min, x_max, y_min, y_max = bounds
    for x, y in zip(xs, ys, strict=True):
        if x < x_min or x > x_max or y < y_min or y > y_max:
            return False
    return _samples_clear(xs, ys, [(ox, oy, r * r) for ox, oy, r in circles], zones)


def _samples_clear(
    xs: Sequence[float],
    ys: Sequence[float],
    discs: Sequence[tuple[float, float, float]],
    zones: Sequence[PenaltyZone],
) -> bool:
    """True when no sample lies inside a disc (x, y, squared radius) and no segment between
    samples meets a keep-out rectangle."""
    for ox, oy, r2 in discs:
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


def timed_command(
    path: TimedPath,
    t_ns: int,
    x: float,
    y: float,
    vx: float,
    vy: float,
    last_vx: float,
    last_vy: float,
    accel: float,
    target: Point,
) -> tuple[float, float, float] | None:
    """(command vx, vy m/s, the trajectory's own speed m/s) at time ``t_ns`` for a robot at
    (x, y) (mm) moving at (vx, vy) (m/s) whose last command was (last_vx, last_vy), or None when
    the robot is further than ``_TIME_OFF_MM`` from where the trajectory is now.

    The command acts a tick late: it is the trajectory's velocity over the tick after next plus
    ``_TIME_GAIN`` times the error between where the trajectory is at the next tick and where the
    robot will be then (its velocity turned toward the last command at ``accel``, m/s^2). Past
    the trajectory's end the error is to ``target``: a goal moved by a few mm keeps its path."""
    px, py = path.px, path.py
    last = len(px) - 1
    dt = path.dt_ns * 1e-9
    j = max(round((t_ns - path.t0_ns) / path.dt_ns), -1)
    now = min(max(j, 0), last)
    if math.hypot(px[now] - x, py[now] - y) > _TIME_OFF_MM:
        return None
    # where the robot will be at the next tick
    dvx = last_vx - vx
    dvy = last_vy - vy
    dn = math.hypot(dvx, dvy)
    lim = accel * dt
    if dn > lim:
        dvx *= lim / dn
        dvy *= lim / dn
    nx = x + (vx + dvx) * dt * 1e3
    ny = y + (vy + dvy) * dt * 1e3
    # sample i is where the robot should be at t0 + i dt: at the next tick sample j + 1
    i0 = min(max(j + 1, 0), last)
    i1 = min(i0 + 1, last)
    fx = (px[i1] - px[i0]) / dt * 1e-3
    fy = (py[i1] - py[i0]) / dt * 1e-3
    # past the end, toward the target as it is now (a goal moved a little keeps its path)
    ax, ay = target if i0 >= last else (px[i0], py[i0])
    cx = fx + _TIME_GAIN * (ax - nx) * 1e-3
    cy = fy + _TIME_GAIN * (ay - ny) * 1e-3
    return cx, cy, math.hypot(fx, fy)
