"""Penalty-area (defense area) avoidance, paper section 3.1 "Penalty Area Avoidance", Fig. 11.

Each area the robot may not enter (the own area unless the robot is the keeper, the opponent area
always) is a keep-out rectangle: the area grown by ``penalty_margin`` (the opponent area by at
least ``Limits.avoid_opponent_area_mm``). Two virtual obstacles +P and -P stand
``virtual_obstacle_inset`` (100 mm) inside the area's front corners, e.g. (-4900, +-1100) on the
2019 Division A field. When the DPL crosses the front line and one side line of the keep-out
rectangle, the TTP goes on the E_CR circle of the virtual obstacle at that side line; when it
crosses both side lines, on the virtual obstacle nearer the robot. The TTP lies on the side of the
virtual obstacle away from the area. A target inside the rectangle is moved out to its nearest
edge (front or side line, never behind the goal line).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..field import FieldGeometry, Rect
from ..settings import PlannerSettings
from .types import Limits

# Ids of the virtual obstacles in decisions (real obstacles have ids >= 0).
OWN_POS_ID = -2
OWN_NEG_ID = -3
OPP_POS_ID = -4
OPP_NEG_ID = -5


class PenaltyZone(NamedTuple):
    """One area the robot keeps out of: its keep-out rectangle (the area grown by the margin; the
    robot centre stays outside) and its two virtual obstacles. A NamedTuple: built every tick."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    front_x: float  # x of the keep-out rectangle's front line
    own: bool
    pos_x: float  # the virtual obstacle +P (positive y corner)
    pos_y: float
    pos_id: int
    neg_x: float  # the virtual obstacle -P (negative y corner)
    neg_y: float
    neg_id: int

    @property
    def keep_out(self) -> Rect:
        return Rect(self.x_min, self.x_max, self.y_min, self.y_max)


# The zones of the last field, settings and opponent-area margin (identity of the two frozen
# values, the margin by value and sign): (field, settings, margin, the keeper's zones, the others').
# Every robot of a tick asks for the same ones.
_zones_memo: list[
    tuple[FieldGeometry, PlannerSettings, float, tuple[PenaltyZone, ...], tuple[PenaltyZone, ...]]
] = []


def penalty_zones(
    field: FieldGeometry, keeper: bool, limits: Limits, settings: PlannerSettings
) -> tuple[PenaltyZone, ...]:
    """The keep-out zones for one robot: the own area unless ``keeper``, the opponent area
    (none for our ball placer: ``keeper`` and ``limits.enter_opponent_area``)."""
    if keeper and limits.enter_opponent_area:
        return ()
    opp_mm = limits.avoid_opponent_area_mm
    memo = _zones_memo
    if memo:
        f, st, mm, keeper_zones, zones = memo[0]
        if (
            f is field
            and st is settings
            and mm == opp_mm
            and math.copysign(1.0, mm) == math.copysign(1.0, opp_mm)
        ):
            return keeper_zones if keeper else zones
    keeper_zones, zones = _penalty_zones(field, opp_mm, settings)
    memo[:] = [(field, settings, opp_mm, keeper_zones, zones)]
    return keeper_zones if keeper else zones


def _penalty_zones(
    field: FieldGeometry, opp_mm: float, settings: PlannerSettings
) -> tuple[tuple[PenaltyZone, ...], tuple[PenaltyZone, ...]]:
    """The zones of a keeper (the opponent area) and of the others (the own area too)."""
    inset = settings.virtual_obstacle_inset
    hl = field.length / 2.0
    h = field.penalty_width / 2.0
    depth = field.penalty_depth
    m = max(settings.penalty_margin, opp_mm)
    front = hl - depth
    opp = PenaltyZone(
        front - m, hl + m, -h - m, h + m, front - m, False,
        front + inset, h - inset, OPP_POS_ID, front + inset, -h + inset, OPP_NEG_ID,
    )  # fmt: skip
    m = settings.penalty_margin
    own = PenaltyZone(
        -hl - m, -front + m, -h - m, h + m, -front + m, True,
        -front - inset, h - inset, OWN_POS_ID, -front - inset, -h + inset, OWN_NEG_ID,
    )  # fmt: skip
    return (opp,), (own, opp)


def move_target_out(x: float, y: float, zones: tuple[PenaltyZone, ...]) -> tuple[float, float]:
    """A target inside a keep-out rectangle moved to the nearest front or side edge (1 mm out)."""
    for z in zones:
        if not (z.x_min < x < z.x_max and z.y_min < y < z.y_max):
            continue
        front = z.front_x + (1.0 if z.own else -1.0)
        options = (
            (abs(front - x), front, y),
            (abs(z.y_max - y), x, z.y_max + 1.0),
            (abs(y - z.y_min), x, z.y_min - 1.0),
        )
        _, x, y = min(options)
    return x, y


def penalty_rule(
    rx: float, ry: float, tx: float, ty: float, zone: PenaltyZone
) -> tuple[float, int] | None:
    """Paper Fig. 11: which virtual obstacle the DPL from (rx, ry) to (tx, ty) must go round.

    Returns (t_entry, +1 for +P or -1 for -P), t_entry in [0, 1] being where the DPL first
    enters the keep-out rectangle, or None when the rule does not apply."""
    r = zone
    dx = tx - rx
    dy = ty - ry
    t_pos = t_neg = t_front = 2.0
    if (ry - r.y_max) * (ty - r.y_max) < 0.0:
        t = (r.y_max - ry) / dy
        if r.x_min <= rx + t * dx <= r.x_max:
            t_pos = t
    if (ry - r.y_min) * (ty - r.y_min) < 0.0:
        t = (r.y_min - ry) / dy
        if r.x_min <= rx + t * dx <= r.x_max:
            t_neg = t
    fx = zone.front_x
    if (rx - fx) * (tx - fx) < 0.0:
        t = (fx - rx) / dx
        if r.y_min <= ry + t * dy <= r.y_max:
            t_front = t
    pos = t_pos <= 1.0
    neg = t_neg <= 1.0
    if pos and neg:
        d_pos = (zone.pos_x - rx) ** 2 + (zone.pos_y - ry) ** 2
        d_neg = (zone.neg_x - rx) ** 2 + (zone.neg_y - ry) ** 2
        return min(t_pos, t_neg), (1 if d_pos <= d_neg else -1)
    if t_front <= 1.0 and pos:
        return min(t_front, t_pos), 1
    if t_front <= 1.0 and neg:
        return min(t_front, t_neg), -1
    return None


def segment_hits_rect(x0: float, y0: float, x1: float, y1: float, r: Rect | PenaltyZone) -> bool:
    """True when the segment from (x0, y0) to (x1, y1) passes through the inside of ``r``
    (Liang-Barsky clipping; touching an edge does not count)."""
    return _entry(x0, y0, x1, y1, r) is not None


def _entry(x0: float, y0: float, x1: float, y1: float, r: Rect | PenaltyZone) -> float | None:
    """Where (as a fraction 0..1) the segment from (x0, y0) to (x1, y1) first enters the inside
    of ``r`` (0 when it starts inside), or None when it never does."""
    t0 = 0.0
    t1 = 1.0
    dx = x1 - x0
    dy = y1 - y0
    for p, q in ((-dx, x0 - r.x_min), (dx, r.x_max - x0), (-dy, y0 - r.y_min), (dy, r.y_max - y0)):
        if p == 0.0:
            if q <= 0.0:
                return None
            continue
        t = q / p
        if p < 0.0:
            if t > t1:
                return None
            t0 = max(t0, t)
        else:
            if t < t0:
                return None
            t1 = min(t1, t)
    return t0 if t1 - t0 > 1e-9 else None


def zones_to_keep(
    zones: tuple[PenaltyZone, ...], rx: float, ry: float, gx: float, gy: float, field: FieldGeometry
) -> tuple[PenaltyZone, ...]:
    """``zones`` less those the robot stands in and is leaving: its goal is outside the zone and
    its straight way there does not enter the area itself later (it may start inside it). Such a
    robot (a keeper that lost its role, one pushed in) drives out by the shortest way; one that
    slips into the margin on its way round the area (its way crosses the area) keeps the zone."""
    for z in zones:
        if z.x_min < rx < z.x_max and z.y_min < ry < z.y_max:
            break
    else:
        return zones
    kept = []
    for z in zones:
        inside = z.x_min < rx < z.x_max and z.y_min < ry < z.y_max
        if inside and not (z.x_min < gx < z.x_max and z.y_min < gy < z.y_max):
            area = field.own_penalty_area() if z.own else field.opponent_penalty_area()
            t = _entry(rx, ry, gx, gy, area)
            if t is None or t <= 0.0:
                continue
        kept.append(z)
    return tuple(kept)
