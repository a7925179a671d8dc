"""Obstacle avoidance in the DPL frame (paper section 3.1, Eqs. 9-16, Figs. 6-11).

An obstacle is ``(x, y, r, e, id)``: centre (mm, field frame), collision radius R_CR, expanded
radius E_CR, id. Rules, in the order they are applied each tick:

1. An obstacle blocks when its R_CR circle meets the DPL segment ahead of the robot: its centre
   projects onto the DPL between the robot and the target (0 < X_R <= X_T; obstacles beyond the
   target are not checked, as in the paper) and |Y_R| < R_CR. When the target itself lies inside
   an obstacle's R_CR circle, that obstacle's radii shrink to the target's distance (minus 1 mm),
   so the robot may reach the target but never passes closer to the obstacle than the target is.
2. The penalty rule (``penalty.py``) may name a virtual obstacle, entering at the point where the
   DPL enters the keep-out rectangle. The blocker is whichever the robot meets first on the DPL.
3. Neighbour chain: the blocker's group is every obstacle linked to it by centre-to-centre
   distances under ``pass_width`` (500 mm), followed from neighbour to neighbour. The group is
   passed as a whole: on each side the candidate TTP is the tangent point (on the E_CR circle,
   Eq. 15 with E_CR, as NOTES.md says) of the member with the widest tangent on that side. For a
   single obstacle that is the paper's alpha_p / alpha_n choice; a narrow gap inside the group is
   never used, a wide gap separates two groups, and the robot passes through it.
4. A side is closed when its TTP member's E_CR circle crosses a touch or goal line lying on that
   side of the path, when the line from the robot to its TTP enters a keep-out rectangle, or when
   the group wraps round the robot (tangent more than 0.95 pi off the DPL).
5. Side choice: the open side with the smaller deviation from the DPL. Hysteresis: a side held
   from earlier ticks (for an obstacle that is still in the group) is kept while it is open,
   unless the other side is cheaper by more than ``hysteresis`` rad. Both sides closed: the robot
   stops and waits (``waiting``), holding its side memory, until a side opens.
6. Inside E_CR (Eq. 16): when the robot is inside the blocker's E_CR circle the TTP is
   (X_R, Y_R +- E_CR) in the DPL frame, sign by the side; the side away from the centre is the
   default. A virtual obstacle is passed with its area on the inside of the turn: the robot goes
   round the area's front, toward the target's side (for a target level with the robot: on the
   side the corner's outward diagonal points to, seen along the line to the virtual obstacle).
7. ``guard_heading``: while the robot is inside an obstacle's E_CR circle, the component of the
   heading toward that obstacle's centre is removed (never closer than the target is).

Speed (``susano-ai bench planner``): the shortcuts here only skip work whose outcome is known
(a bounding box that misses a rectangle, a circle beyond the braking horizon, a TTP already found
by the tangent sweep); tests/test_planner_perf.py checks them bit for bit against the plain rules.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from ..field import FieldGeometry, Rect
from .penalty import PenaltyZone, penalty_rule, segment_hits_rect

Obstacle = tuple[float, float, float, float, int]

_WRAP_LIMIT = 0.95 * math.pi


class Avoidance(NamedTuple):
    """The outcome of the avoidance rules for one tick. ``angle`` is the direction of travel
    relative to the DPL (rad, + to the left); the TTP is in field coordinates. A NamedTuple:
    built every tick."""

    blocker_id: int = -1
    side: int = 0
    angle: float = 0.0
    ttp_x: float = math.nan
    ttp_y: float = math.nan
    inside_ecr: bool = False
    members: tuple[int, ...] = ()
    waiting: bool = False
    note: str = ""


STRAIGHT = Avoidance()


def virtual_obstacles(zones: Sequence[PenaltyZone], r: float, e: float) -> list[Obstacle]:
    """The virtual obstacles +P and -P of every zone, in zone order (+P, -P, +P, -P...)."""
    out: list[Obstacle] = []
    for z in zones:
        out.append((z.pos_x, z.pos_y, r, e, z.pos_id))
        out.append((z.neg_x, z.neg_y, r, e, z.neg_id))
    return out


# One call's DPL (Eq. 9) as every step below unpacks it: the robot (rx, ry), the target (tx, ty),
# the unit vector (c, s) from the robot to the target, their distance X_T (mm). A plain tuple:
# built every tick and unpacked by each step (a NamedTuple costs several times more for both).
Dpl = tuple[float, float, float, float, float, float, float]
# A candidate TTP of one side: (angle off the DPL, x, y in the DPL frame, Eq. 16 used)
_Candidate = tuple[float, float, float, bool]
# The widest tangent on one side: (member index, angle off the DPL, the member's circle in the
# DPL frame: x, y, E_CR, squared distance); member -1: none
_Tangent = tuple[int, float, float, float, float, float]


def avoid(
    rx: float,
    ry: float,
    tx: float,
    ty: float,
    obstacles: Sequence[Obstacle],
    *,
    zones: Sequence[PenaltyZone],
    virtuals: Sequence[Obstacle],
    field: FieldGeometry,
    held_id: int = -1,
    held_side: int = 0,
    pass_width: float,
    hysteresis: float,
) -> Avoidance:
    """Apply the avoidance rules (module docstring) from the robot (rx, ry) toward the target
    (tx, ty), round ``obstacles`` and the keep-out ``zones`` (``virtuals``: their virtual
    obstacles, from ``virtual_obstacles``) on ``field``. ``held_id`` and ``held_side`` are the
    side memory of earlier ticks (-1 and 0: none)."""
    dx = tx - rx
    dy = ty - ry
    dist = math.hypot(dx, dy)
    if dist < 1.0:
        return STRAIGHT
    c = dx / dist
    s = dy / dist
    dpl = (rx, ry, tx, ty, c, s, dist)
    n_real = len(obstacles)
    allobs = list(obstacles)
    allobs.extend(virtuals)
    best, entry = _first_blocking_circle(dpl, allobs)  # rule 1
    best = _penalty_blocker(dpl, zones, n_real, best, entry)  # rule 2
    if best < 0:
        return STRAIGHT
    if best >= n_real:
        k = best - n_real
        return _pass_virtual_obstacle(dpl, allobs[best], zones[k // 2], k % 2 == 0)  # rule 6
    members = _neighbour_chain(allobs, n_real, best, pass_width)  # rule 3
    if len(members) == 1:
        ids: tuple[int, ...] = (allobs[best][4],)
    else:
        ids = tuple([allobs[m][4] for m in members])
    left, right = _widest_tangents(dpl, allobs, members, best)  # rule 3
    # rule 4; the playing area is built only here, on the ticks a real obstacle blocks
    cand, notes = _open_sides(dpl, allobs, best, left, right, zones, field.playing_area())
    if not cand:
        return Avoidance(
            allobs[best][4], 0, 0.0, math.nan, math.nan, False, ids, True, "both sides closed: wait"
        )
    side = _choose_side(cand, held_id, held_side, ids, hysteresis)  # rule 5
    angle, lx, ly, inside = cand[side]
    return Avoidance(
        allobs[best][4], side, angle, rx + lx * c - ly * s, ry + lx * s + ly * c, inside, ids,
        False, "; ".join(notes) if notes else "",
    )  # fmt: skip


def _first_blocking_circle(dpl: Dpl, allobs: Sequence[Obstacle]) -> tuple[int, float]:
    """Rule 1: the index of the obstacle whose R_CR circle (shrunk when it holds the target) the
    robot enters first along the DPL, and the distance to that entry; (-1, inf) for none."""
    rx, ry, tx, ty, c, s, dist = dpl
    sqrt = math.sqrt
    best = -1
    best_entry = math.inf
    for i, (ox, oy, r, _e, _id) in enumerate(allobs):
        ux = ox - rx
        uy = oy - ry
        xr = ux * c + uy * s
        if xr <= 0.0 or xr > dist:
            continue
        yr = uy * c - ux * s
        if yr >= r or yr <= -r:
            continue
        qx = tx - ox
        qy = ty - oy
        q2 = qx * qx + qy * qy
        if q2 < r * r:  # the target lies inside this collision circle: shrink to its distance
            r = max(sqrt(q2) - 1.0, 0.0)
            if yr >= r or yr <= -r:
                continue
        entry = xr - sqrt(r * r - yr * yr)
        if entry < best_entry:
            best_entry = entry
            best = i
    return best, best_entry


def _penalty_blocker(
    dpl: Dpl, zones: Sequence[PenaltyZone], n_real: int, best: int, best_entry: float
) -> int:
    """Rule 2: the blocker ``best`` (entered at ``best_entry`` along the DPL), or the virtual
    obstacle the penalty rule names (index ``n_real + 2 k`` for +P of zone k, ``+ 1`` for -P)
    when the DPL enters that zone's keep-out rectangle before."""
    rx, ry, tx, ty, _c, _s, dist = dpl
    # the penalty rule needs the DPL to cross a side line of the keep-out rectangle: with sane
    # coordinates (rounding far below 1 mm) a DPL whose bounding box stays more than 1 mm off
    # the rectangle cannot
    lo_x, hi_x = (rx, tx) if rx <= tx else (tx, rx)
    lo_y, hi_y = (ry, ty) if ry <= ty else (ty, ry)
    sane = -1e9 < lo_x <= hi_x < 1e9 and -1e9 < lo_y <= hi_y < 1e9
    for k, zone in enumerate(zones):
        if sane and (
            hi_x < zone.x_min - 1.0
            or lo_x > zone.x_max + 1.0
            or hi_y < zone.y_min - 1.0
            or lo_y > zone.y_max + 1.0
        ):
            continue
        rule = penalty_rule(rx, ry, tx, ty, zone)
        if rule is not None and rule[0] * dist < best_entry:
            best_entry = rule[0] * dist
            best = n_real + 2 * k + (0 if rule[1] > 0 else 1)
    return best


def _pass_virtual_obstacle(dpl: Dpl, ob: Obstacle, zone: PenaltyZone, positive: bool) -> Avoidance:
    """Rule 6 for a virtual obstacle ``ob`` (+P of ``zone`` when ``positive``, else -P): its TTP
    on the side that keeps the area on the inside of the turn."""
    rx, ry, _tx, ty, c, s, _dist = dpl
    bx, by, be = _local(ob, dpl)
    gx = 1.0 if zone.own else -1.0  # the area's front faces +x (own) or -x (opponent)
    rise = (ty - ry) * gx
    if abs(rise) >= 1.0:
        # round the area's front, counter-clockwise for the own area when the target is at
        # larger y: the area is then on the robot's left, the TTP on the right (-1)
        side = -1 if rise > 0.0 else 1
    else:
        # the corner's outward diagonal, as seen along the line robot -> virtual obstacle
        gy = 1.0 if positive else -1.0
        vx = bx * c - by * s
        vy = bx * s + by * c
        side = 1 if vx * gy - vy * gx >= 0.0 else -1
    vid = ob[4]
    angle, lx, ly, inside = _ttp(bx, by, be, side)
    return Avoidance(
        vid, side, angle, rx + lx * c - ly * s, ry + lx * s + ly * c, inside, (vid,), False,
        "penalty area",
    )  # fmt: skip


def _widest_tangents(
    dpl: Dpl, allobs: Sequence[Obstacle], members: Sequence[int], best: int
) -> tuple[_Tangent, _Tangent]:
    """Rule 3: over the group, the widest tangent on the left and on the right (Eq. 15 with
    E_CR; Eq. 16 directions for the blocker ``best`` when the robot is inside its E_CR; another
    member the robot is inside is skipped)."""
    rx, ry, tx, ty, c, s, _dist = dpl
    left_a = -math.inf
    right_a = math.inf
    left: _Tangent = (-1, left_a, 0.0, 0.0, 0.0, 0.0)
    right: _Tangent = (-1, right_a, 0.0, 0.0, 0.0, 0.0)
    sqrt = math.sqrt
    asin = math.asin
    atan2 = math.atan2
    for m in members:
        ox, oy, r, e, _ = allobs[m]
        ux = ox - rx
        uy = oy - ry
        qx = tx - ox
        qy = ty - oy
        q2 = qx * qx + qy * qy
        if q2 < r * r:
            e = max(sqrt(q2) - 1.0, 0.0) + (e - r)
        xr = ux * c + uy * s
        yr = uy * c - ux * s
        d2 = xr * xr + yr * yr
        if d2 <= e * e:
            if m != best:
                continue
            la = atan2(yr + e, xr)  # Eq. 16 directions for the blocker
            ra = atan2(yr - e, xr)
        else:
            t1 = asin(e / sqrt(d2))
            t2 = atan2(yr, xr)
            la = t2 + t1
            ra = t2 - t1
        if la > left_a:
            left_a = la
            left = (m, la, xr, yr, e, d2)
        if ra < right_a:
            right_a = ra
            right = (m, ra, xr, yr, e, d2)
    return left, right


def _open_sides(
    dpl: Dpl,
    allobs: Sequence[Obstacle],
    best: int,
    left: _Tangent,
    right: _Tangent,
    zones: Sequence[PenaltyZone],
    play: Rect,
) -> tuple[dict[int, _Candidate], list[str]]:
    """Rule 4: the TTP of each side that is open (+1 left, -1 right), and a note for each side
    closed by a field line or a penalty area (a side that wraps round the robot has none)."""
    rx, ry, _tx, _ty, c, s, _dist = dpl
    sqrt = math.sqrt
    cand: dict[int, _Candidate] = {}
    notes: list[str] = []
    for side, (m, angle, xr, yr, e, d2) in ((1, left), (-1, right)):
        if m < 0 or abs(angle) > _WRAP_LIMIT:
            continue
        # the TTP of this member's circle (as ``_ttp``; the angle is the one found above)
        if d2 <= e * e:
            lx = xr
            ly = yr + side * e
            inside = True
        else:
            length = sqrt(d2 - e * e)
            lx = length * math.cos(angle)
            ly = length * math.sin(angle)
            inside = False
        ob = allobs[m]
        ox = ob[0]
        oy = ob[1]
        if (
            ox - play.x_min < e or play.x_max - ox < e or oy - play.y_min < e or play.y_max - oy < e
        ) and _line_closes(ob, e, c, s, angle, side, play):
            notes.append(f"{'left' if side > 0 else 'right'} closed by a field line")
            continue
        px = rx + lx * c - ly * s
        py = ry + lx * s + ly * c
        # the segment robot -> TTP: a rectangle its bounding box does not reach cannot be hit
        lo_x, hi_x = (rx, px) if rx <= px else (px, rx)
        lo_y, hi_y = (ry, py) if ry <= py else (py, ry)
        hit = False
        for z in zones:
            if (
                hi_x > z.x_min
                and lo_x < z.x_max
                and hi_y > z.y_min
                and lo_y < z.y_max
                and segment_hits_rect(rx, ry, px, py, z)
            ):
                hit = True
                break
        if hit:
            notes.append(f"{'left' if side > 0 else 'right'} closed by a penalty area")
            continue
        cand[side] = (angle, lx, ly, inside and m == best)
    return cand, notes


def _choose_side(
    cand: dict[int, _Candidate],
    held_id: int,
    held_side: int,
    ids: tuple[int, ...],
    hysteresis: float,
) -> int:
    """Rule 5: the held side while it is open and its blocker is in the group ``ids``, unless
    the other side is cheaper by more than ``hysteresis``; else the open side with the smaller
    deviation from the DPL (a tie goes to the left)."""
    if held_side in cand and held_id in ids:
        other = cand.get(-held_side)
        if other is not None and abs(other[0]) + hysteresis < abs(cand[held_side][0]):
            return -held_side
        return held_side
    if len(cand) == 2:
        return 1 if abs(cand[1][0]) <= abs(cand[-1][0]) else -1
    return next(iter(cand))


def _local(ob: Obstacle, dpl: Dpl) -> tuple[float, float, float]:
    """Obstacle ``ob`` in the DPL frame, with its (possibly shrunk) E_CR radius."""
    rx, ry, tx, ty, c, s, _dist = dpl
    ox, oy, r, e, _ = ob
    ux = ox - rx
    uy = oy - ry
    qx = tx - ox
    qy = ty - oy
    q2 = qx * qx + qy * qy
    if q2 < r * r:
        e = max(math.sqrt(q2) - 1.0, 0.0) + (e - r)
    return ux * c + uy * s, uy * c - ux * s, e


def _ttp(xr: float, yr: float, e: float, side: int) -> tuple[float, float, float, bool]:
    """TTP of one circle in the DPL frame: (angle, x, y, inside). Outside E_CR: the tangent point
    on the E_CR circle (Eqs. 11-15, with E_CR); inside it: Eq. 16."""
    d2 = xr * xr + yr * yr
    if d2 <= e * e:
        ly = yr + side * e
        return math.atan2(ly, xr), xr, ly, True
    t1 = math.asin(e / math.sqrt(d2))
    a = math.atan2(yr, xr) + side * t1
    length = math.sqrt(d2 - e * e)
    return a, length * math.cos(a), length * math.sin(a), False


def _neighbour_chain(
    allobs: Sequence[Obstacle], n_real: int, start: int, pass_width: float
) -> list[int]:
    """The neighbour chain: real obstacles linked to ``start`` by centre distances < pass_width."""
    pw2 = pass_width * pass_width
    members = [start]
    # the blocker's own neighbours, in one pass over the others
    xi, yi = allobs[start][0], allobs[start][1]
    free = []
    for j in range(n_real):
        ox, oy, _r, _e, _id = allobs[j]
        if (ox - xi) * (ox - xi) + (oy - yi) * (oy - yi) < pw2:
            if j != start:
                members.append(j)
        elif j != start:
            free.append(j)
    k = 1
    while k < len(members) and free:
        xi, yi = allobs[members[k]][0], allobs[members[k]][1]
        k += 1
        rest = []
        for j in free:
            ob = allobs[j]
            ox = ob[0]
            oy = ob[1]
            if (ox - xi) * (ox - xi) + (oy - yi) * (oy - yi) < pw2:
                members.append(j)
            else:
                rest.append(j)
        free = rest
    return members


def _line_closes(
    ob: Obstacle, e: float, c: float, s: float, angle: float, side: int, play: Rect
) -> bool:
    """True when ``ob``'s E_CR circle crosses a touch or goal line that lies on the ``side`` of
    the path (the travel direction along the tangent at ``angle`` from the DPL)."""
    ox, oy = ob[0], ob[1]
    ca = math.cos(angle)
    sa = math.sin(angle)
    ux = c * ca - s * sa  # travel direction in the field
    uy = s * ca + c * sa
    # outward normals (nx, ny) of the four lines and the obstacle's distance to each
    for nx, ny, gap in (
        (-1.0, 0.0, ox - play.x_min),
        (1.0, 0.0, play.x_max - ox),
        (0.0, -1.0, oy - play.y_min),
        (0.0, 1.0, play.y_max - oy),
    ):
        if gap < e and side * (nx * -uy + ny * ux) > 0.0:
            return True
    return False


def guard_heading(
    rx: float,
    ry: float,
    hx: float,
    hy: float,
    tx: float,
    ty: float,
    obstacles: Sequence[Obstacle],
) -> tuple[float, float]:
    """Remove from the unit heading (hx, hy) its component toward the centre of every obstacle
    whose E_CR circle the robot is inside (never closer than the target is to that obstacle).
    Boxed in from all sides, the robot backs straight away from the nearest such obstacle."""
    hx, hy, _ = guard_heading_near(rx, ry, hx, hy, tx, ty, obstacles, 0.0)
    return hx, hy


def guard_heading_near(
    rx: float,
    ry: float,
    hx: float,
    hy: float,
    tx: float,
    ty: float,
    obstacles: Sequence[Obstacle],
    horizon: float,
) -> tuple[float, float, list[Obstacle]]:
    """``guard_heading``, and in the same pass the obstacles (order kept) whose R_CR circle
    comes within ``horizon`` of the robot: given ``closing_cap``'s braking horizon, they are
    the only ones that can cap it (every other one fails its first test; a circle met before
    only shrinks the reach of that test, and one the robot is inside caps at 0 anyway)."""
    nearest = math.inf
    away_x = away_y = 0.0
    touched = False
    near: list[Obstacle] = []
    for ob in obstacles:
        ox, oy, r, e, _id = ob
        ux = ox - rx
        uy = oy - ry
        d2 = ux * ux + uy * uy
        reach = horizon + r
        if d2 < reach * reach:
            near.append(ob)
        if d2 >= e * e or d2 < 1e-12:
            continue
        qx = tx - ox
        qy = ty - oy
        keep = min(e, math.sqrt(qx * qx + qy * qy) - 1.0)
        if d2 >= keep * keep:
            continue
        d = math.sqrt(d2)
        wx = ux / d
        wy = uy / d
        if d < nearest:
            nearest = d
            away_x, away_y = -wx, -wy
        dot = hx * wx + hy * wy
        if dot > 0.0:
            hx -= dot * wx
            hy -= dot * wy
            touched = True
    if not touched:
        return hx, hy, near
    norm = math.hypot(hx, hy)
    if norm < 0.2:
        return away_x, away_y, near
    return hx / norm, hy / norm, near


def braking_horizon(decel: float, top_speed: float) -> float:
    """The braking distance (mm) from ``top_speed`` (m/s) at ``decel`` (m/s^2, > 0): no circle
    further than that from the robot can cap the speed in ``closing_cap``."""
    return top_speed * top_speed / (2.0 * decel) * 1000.0


def closing_cap(
    rx: float,
    ry: float,
    directions: Sequence[tuple[float, float]],
    tx: float,
    ty: float,
    obstacles: Sequence[Obstacle],
    decel: float,
    top_speed: float = 3.0,
) -> float:
    """A speed cap (m/s) so that the robot could brake to rest before any R_CR circle that a ray
    along one of the unit ``directions`` runs into: sqrt(2 decel L), L the distance along the
    ray to the circle (m). Circles holding the target shrink as in ``avoid``; ``inf`` when every
    ray is free."""
    if decel <= 0.0:
        return math.inf
    sqrt = math.sqrt
    # circles further than the braking distance from top speed cannot cap anything
    horizon = braking_horizon(decel, top_speed)
    shortest = horizon
    for ox, oy, r, _e, _id in obstacles:
        ux = ox - rx
        uy = oy - ry
        reach = shortest + r
        if ux * ux + uy * uy >= reach * reach:
            continue
        shrunk = False
        for hx, hy in directions:
            along = ux * hx + uy * hy
            if along <= 0.0 or along - r >= shortest:
                continue
            across = ux * hy - uy * hx
            if across >= r or across <= -r:
                continue
            if not shrunk:
                shrunk = True
                qx = tx - ox
                qy = ty - oy
                q2 = qx * qx + qy * qy
                if q2 < r * r:
                    r = max(sqrt(q2) - 1.0, 0.0)
                    if across >= r or across <= -r:
                        continue
            entry = along - sqrt(r * r - across * across)
            if entry < shortest:
                shortest = entry
    if shortest >= horizon:
        return math.inf
    return sqrt(2.0 * decel * 0.001 * shortest) if shortest > 0.0 else 0.0
