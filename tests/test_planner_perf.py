"""The planner's speed-ups change nothing: every fast path gives bit-for-bit what the plain rule
gives. No timing here (speed is measured by ``susano-ai bench planner``).

The oracle ``reference_avoid`` is the straightforward form of the avoidance rules (as the
planner computed them before it was optimised): one DPL-frame transform per use, every TTP from
``_ttp``, every keep-out rectangle clipped, every field line tested, every obstacle scanned by
the closing cap.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_field_profile
from susano_ai.field import FieldGeometry, Rect
from susano_ai.planner.avoidance import (
    _WRAP_LIMIT,
    Avoidance,
    Obstacle,
    _line_closes,
    _neighbour_chain,
    _ttp,
    avoid,
    braking_horizon,
    closing_cap,
    guard_heading_near,
    virtual_obstacles,
)
from susano_ai.planner.penalty import PenaltyZone, penalty_rule, penalty_zones, segment_hits_rect
from susano_ai.planner.types import Limits
from susano_ai.settings import PlannerSettings

S = PlannerSettings()
F26 = load_field_profile("div-a-2026")
F19 = load_field_profile("div-a-2019")


def reference_group(allobs: Sequence[Obstacle], n_real: int, start: int, pw: float) -> list[int]:
    """The neighbour chain, breadth first, in index order."""
    members = [start]
    free = [j for j in range(n_real) if j != start]
    k = 0
    while k < len(members):
        xi, yi = allobs[members[k]][0], allobs[members[k]][1]
        k += 1
        rest = []
        for j in free:
            ox, oy = allobs[j][0], allobs[j][1]
            if (ox - xi) * (ox - xi) + (oy - yi) * (oy - yi) < pw * pw:
                members.append(j)
            else:
                rest.append(j)
        free = rest
    return members


def reference_avoid(
    rx: float,
    ry: float,
    tx: float,
    ty: float,
    obstacles: Sequence[Obstacle],
    zones: Sequence[PenaltyZone],
    virtuals: Sequence[Obstacle],
    play: Rect,
    held_id: int,
    held_side: int,
    pass_width: float,
    hysteresis: float,
) -> tuple[object, ...]:
    """``avoid`` without its shortcuts; returns the Avoidance fields as a tuple."""
    dx = tx - rx
    dy = ty - ry
    dist = math.hypot(dx, dy)
    if dist < 1.0:
        return tuple(Avoidance())
    c = dx / dist
    s = dy / dist
    n_real = len(obstacles)
    allobs = list(obstacles) + list(virtuals)

    def local(m: int) -> tuple[float, float, float]:
        ox, oy, r, e, _ = allobs[m]
        ux, uy = ox - rx, oy - ry
        q2 = (tx - ox) * (tx - ox) + (ty - oy) * (ty - oy)
        if q2 < r * r:
            e = max(math.sqrt(q2) - 1.0, 0.0) + (e - r)
        return ux * c + uy * s, uy * c - ux * s, e

    def to_field(lx: float, ly: float) -> tuple[float, float]:
        return rx + lx * c - ly * s, ry + lx * s + ly * c

    best, best_entry = -1, math.inf
    for i, (ox, oy, r, _e, _id) in enumerate(allobs):
        ux, uy = ox - rx, oy - ry
        xr = ux * c + uy * s
        yr = uy * c - ux * s
        if xr <= 0.0 or xr > dist or yr >= r or yr <= -r:
            continue
        q2 = (tx - ox) * (tx - ox) + (ty - oy) * (ty - oy)
        if q2 < r * r:
            r = max(math.sqrt(q2) - 1.0, 0.0)
            if yr >= r or yr <= -r:
                continue
        entry = xr - math.sqrt(r * r - yr * yr)
        if entry < best_entry:
            best_entry, best = entry, i
    for k, zone in enumerate(zones):
        rule = penalty_rule(rx, ry, tx, ty, zone)
        if rule is not None and rule[0] * dist < best_entry:
            best_entry = rule[0] * dist
            best = n_real + 2 * k + (0 if rule[1] > 0 else 1)
    if best < 0:
        return tuple(Avoidance())
    bx, by, be = local(best)
    if best >= n_real:
        zone = zones[(best - n_real) // 2]
        gx = 1.0 if zone.own else -1.0
        rise = (ty - ry) * gx
        if abs(rise) >= 1.0:
            side = -1 if rise > 0.0 else 1
        else:
            gy = 1.0 if (best - n_real) % 2 == 0 else -1.0
            vx, vy = bx * c - by * s, bx * s + by * c
            side = 1 if vx * gy - vy * gx >= 0.0 else -1
        vid = allobs[best][4]
        angle, lx, ly, inside = _ttp(bx, by, be, side)
        px, py = to_field(lx, ly)
        return (vid, side, angle, px, py, inside, (vid,), False, "penalty area")
    members = reference_group(allobs, n_real, best, pass_width)
    left_a, right_a, left_m, right_m = -math.inf, math.inf, -1, -1
    for m in members:
        xr, yr, e = local(m)
        d2 = xr * xr + yr * yr
        if d2 <= e * e:
            if m != best:
                continue
            la, ra = math.atan2(yr + e, xr), math.atan2(yr - e, xr)
        else:
            t1, t2 = math.asin(e / math.sqrt(d2)), math.atan2(yr, xr)
            la, ra = t2 + t1, t2 - t1
        if la > left_a:
            left_a, left_m = la, m
        if ra < right_a:
            right_a, right_m = ra, m
    ids = tuple(allobs[m][4] for m in members)
    cand: dict[int, tuple[float, float, float, bool]] = {}
    notes = []
    for side, m in ((1, left_m), (-1, right_m)):
        if m < 0:
            continue
        xr, yr, e = local(m)
        angle, lx, ly, inside = _ttp(xr, yr, e, side)
        if abs(angle) > _WRAP_LIMIT:
            continue
        px, py = to_field(lx, ly)
        name = "left" if side > 0 else "right"
        if _line_closes(allobs[m], e, c, s, angle, side, play):
            notes.append(f"{name} closed by a field line")
            continue
        if any(segment_hits_rect(rx, ry, px, py, z) for z in zones):
            notes.append(f"{name} closed by a penalty area")
            continue
        cand[side] = (angle, lx, ly, inside and m == best)
    if not cand:
        wait = "both sides closed: wait"
        return (allobs[best][4], 0, 0.0, math.nan, math.nan, False, ids, True, wait)
    if held_side in cand and held_id in ids:
        side = held_side
        other = cand.get(-held_side)
        if other is not None and abs(other[0]) + hysteresis < abs(cand[held_side][0]):
            side = -held_side
    elif len(cand) == 2:
        side = 1 if abs(cand[1][0]) <= abs(cand[-1][0]) else -1
    else:
        side = next(iter(cand))
    angle, lx, ly, inside = cand[side]
    px, py = to_field(lx, ly)
    return (allobs[best][4], side, angle, px, py, inside, ids, False, "; ".join(notes))


def same(a: Sequence[object], b: Sequence[object]) -> bool:
    """Equal field by field, nan equal to nan (bit for bit for floats)."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if isinstance(x, float) and isinstance(y, float):
            if not (x == y or (math.isnan(x) and math.isnan(y))):
                return False
        elif x != y:
            return False
    return True


def random_world(
    rnd: random.Random, field: FieldGeometry = F26
) -> tuple[float, float, float, float, list[Obstacle]]:
    """A robot, a target and obstacles biased toward the DPL, the field lines and each other."""
    hl, hw = field.length / 2.0 + 300.0, field.width / 2.0 + 300.0
    rx, ry = rnd.uniform(-hl, hl), rnd.uniform(-hw, hw)
    tx, ty = rnd.uniform(-hl, hl), rnd.uniform(-hw, hw)
    obs: list[Obstacle] = []
    for i in range(rnd.randint(0, 14)):
        u = rnd.random()
        if u < 0.4:
            t = rnd.random()
            ox = rx + (tx - rx) * t + rnd.uniform(-400.0, 400.0)
            oy = ry + (ty - ry) * t + rnd.uniform(-400.0, 400.0)
        elif u < 0.55 and obs:
            ox = obs[-1][0] + rnd.uniform(-500.0, 500.0)
            oy = obs[-1][1] + rnd.uniform(-500.0, 500.0)
        elif u < 0.65:
            ox, oy = rx + rnd.uniform(-320.0, 320.0), ry + rnd.uniform(-320.0, 320.0)
        elif u < 0.7:
            ox, oy = tx + rnd.uniform(-260.0, 260.0), ty + rnd.uniform(-260.0, 260.0)
        else:
            ox, oy = rnd.uniform(-hl, hl), rnd.uniform(-hw, hw)
        r = S.r_cr if rnd.random() < 0.9 else rnd.uniform(50.0, 700.0)
        obs.append((ox, oy, r, r + (S.e_cr - S.r_cr), i))
    return rx, ry, tx, ty, obs


@pytest.mark.parametrize("field", [F26, F19], ids=["2026", "2019"])
@pytest.mark.parametrize("pass_width", [0.0, 500.0, 900.0])
def test_avoid_matches_the_reference_bit_for_bit(field: FieldGeometry, pass_width: float) -> None:
    rnd = random.Random(int(pass_width) + len(field.name))
    for _ in range(1500):
        rx, ry, tx, ty, obs = random_world(rnd, field)
        keeper = rnd.random() < 0.2
        zones = penalty_zones(field, keeper, Limits(), S)
        virt = virtual_obstacles(zones, S.r_cr, S.e_cr)
        held = (rnd.choice([-1, -2, -5, 0, 1, 2, 3]), rnd.choice([-1, 0, 1]))
        args = (rx, ry, tx, ty, obs, zones, virt, field.playing_area(), held[0], held[1])
        got = avoid(
            rx, ry, tx, ty, obs, zones=zones, virtuals=virt, field=field,
            held_id=held[0], held_side=held[1], pass_width=pass_width, hysteresis=S.side_hysteresis,
        )  # fmt: skip
        want = reference_avoid(*args, pass_width, S.side_hysteresis)
        assert same(tuple(got), want), (args, got, want)


def test_the_reference_sweep_reaches_every_rule() -> None:
    """The worlds above exercise every outcome, so the comparison means something."""
    rnd = random.Random(7)
    notes: set[str] = set()
    inside = groups = 0
    for _ in range(3000):
        rx, ry, tx, ty, obs = random_world(rnd)
        zones = penalty_zones(F26, False, Limits(), S)
        virt = virtual_obstacles(zones, S.r_cr, S.e_cr)
        a = avoid(
            rx, ry, tx, ty, obs, zones=zones, virtuals=virt, field=F26,
            pass_width=500.0, hysteresis=0.35,
        )  # fmt: skip
        notes.add(a.note.split(";")[0])
        inside += a.inside_ecr
        groups += len(a.members) > 1
    assert {
        "",
        "penalty area",
        "both sides closed: wait",
        "left closed by a field line",
        "right closed by a field line",
        "left closed by a penalty area",
        "right closed by a penalty area",
    } <= notes
    assert inside > 20 and groups > 100


def test_group_matches_breadth_first_chain() -> None:
    rnd = random.Random(3)
    for _ in range(2000):
        n = rnd.randint(1, 14)
        pts = [(rnd.uniform(0, 3000), rnd.uniform(0, 2000), 250.0, 300.0, i) for i in range(n)]
        if rnd.random() < 0.2:
            pts.append(pts[0])  # a duplicate position
        pw = rnd.choice([0.0, 300.0, 500.0, 800.0])
        start = rnd.randrange(len(pts))
        assert _neighbour_chain(pts, len(pts), start, pw) == reference_group(
            pts, len(pts), start, pw
        )


coord = st.floats(-7000.0, 7000.0, allow_nan=False)


@settings(max_examples=400, deadline=None)
@given(
    rx=coord,
    ry=coord,
    tx=coord,
    ty=coord,
    pts=st.lists(
        st.tuples(st.floats(-600.0, 600.0), st.floats(-600.0, 600.0), st.floats(1.0, 700.0)),
        max_size=12,
    ),
    angles=st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=3),
    decel=st.sampled_from([0.5, 2.4, 10.0, 50.0]),
    top=st.sampled_from([0.5, 3.0, 6.0]),
)
def test_closing_cap_on_the_near_list_equals_the_full_scan(
    rx: float,
    ry: float,
    tx: float,
    ty: float,
    pts: list[tuple[float, float, float]],
    angles: list[float],
    decel: float,
    top: float,
) -> None:
    # obstacles around the robot, some it is inside, radii from tiny (a ball) to large
    obs: list[Obstacle] = [
        (rx + dx * (1 + i % 4), ry + dy * (1 + i % 4), r, r + 50.0, i)
        for i, (dx, dy, r) in enumerate(pts)
    ]
    dirs = [(math.cos(a), math.sin(a)) for a in angles]
    hx, hy = dirs[0]
    horizon = braking_horizon(decel, top)
    _, _, near = guard_heading_near(rx, ry, hx, hy, tx, ty, obs, horizon)
    kept = []
    for o in obs:
        ux, uy, reach = o[0] - rx, o[1] - ry, horizon + o[2]
        if ux * ux + uy * uy < reach * reach:
            kept.append(o)
    assert near == kept
    full = closing_cap(rx, ry, dirs, tx, ty, obs, decel, top)
    assert closing_cap(rx, ry, dirs, tx, ty, near, decel, top) == full


@settings(max_examples=400, deadline=None)
@given(
    x0=coord,
    y0=coord,
    x1=coord,
    y1=coord,
    box=st.tuples(coord, st.floats(1.0, 4000.0), coord, st.floats(1.0, 4000.0)),
)
def test_bounding_box_shortcuts_only_skip_misses(
    x0: float, y0: float, x1: float, y1: float, box: tuple[float, float, float, float]
) -> None:
    """A segment whose bounding box does not reach into a rectangle does not hit it, and a DPL
    whose box stays more than 1 mm off a keep-out rectangle triggers no penalty rule."""
    r = Rect(box[0], box[0] + box[1], box[2], box[2] + box[3])
    lo_x, hi_x = min(x0, x1), max(x0, x1)
    lo_y, hi_y = min(y0, y1), max(y0, y1)
    if hi_x <= r.x_min or lo_x >= r.x_max or hi_y <= r.y_min or lo_y >= r.y_max:
        assert not segment_hits_rect(x0, y0, x1, y1, r)
    for zone in penalty_zones(F26, False, Limits(), S) + penalty_zones(F19, False, Limits(), S):
        if (
            hi_x < zone.x_min - 1.0
            or lo_x > zone.x_max + 1.0
            or hi_y < zone.y_min - 1.0
            or lo_y > zone.y_max + 1.0
        ):
            assert penalty_rule(x0, y0, x1, y1, zone) is None
