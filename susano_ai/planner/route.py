"""The improved mode's paths by the avoidance rules themselves (issue 14), ``avoid`` as the one
step. Pure.

``route_points`` follows the rules from a point: each step goes to the tangent point the rules
name, until the line to the target is free (at most ``steps`` steps, then the target).
``route_length`` is the length of that path: the improved mode chooses the side of the first
group by it (the whole way round, not the first bend alone). A step that would not move (the
point already on its blocker's tangent circle) goes round that circle by ``_ARC_STEP``
instead; a point whose sides are both closed costs ``_WAIT_COST``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..field import FieldGeometry
from .avoidance import Avoidance, Obstacle, avoid
from .penalty import PenaltyZone

# An impassable place (both sides closed) counts as this much extra path (mm).
_WAIT_COST = 5000.0
# Round a circle the look-ahead moves by this angle (rad) when a step would not move the point.
_ARC_STEP = 0.5
_MIN_STEP_MM = 20.0


def route_length(
    px: float,
    py: float,
    tx: float,
    ty: float,
    obstacles: Sequence[Obstacle],
    zones: Sequence[PenaltyZone],
    virtuals: Sequence[Obstacle],
    field: FieldGeometry,
    pass_width: float,
    steps: int = 4,
) -> float:
    """The length (mm) of the rules' path from (px, py) to (tx, ty) (module docstring), the
    straight rest after ``steps`` steps included."""
    total = 0.0
    by_id = {o[4]: o for o in obstacles}
    for _ in range(steps):
        av = avoid(
            px, py, tx, ty, obstacles, zones=zones, virtuals=virtuals, field=field,
            pass_width=pass_width, hysteresis=0.0,
        )  # fmt: skip
        if av.waiting:
            return total + math.hypot(tx - px, ty - py) + _WAIT_COST
        if av.side == 0:
            break
        qx, qy = _next_point(px, py, av, by_id)
        total += math.hypot(qx - px, qy - py)
        px, py = qx, qy
    return total + math.hypot(tx - px, ty - py)


def _next_point(
    px: float, py: float, av: Avoidance, by_id: dict[int, Obstacle]
) -> tuple[float, float]:
    """The tangent point, or (when it is where the point already is) a step round the blocker's
    circle in the chosen side's direction."""
    qx, qy = av.ttp_x, av.ttp_y
    if math.hypot(qx - px, qy - py) >= _MIN_STEP_MM or not math.isfinite(qx):
        return qx, qy
    ob = by_id.get(av.blocker_id)
    if ob is None:
        return qx, qy
    cx, cy, _r, e, _id = ob
    a = math.atan2(py - cy, px - cx) - av.side * _ARC_STEP
    return cx + e * math.cos(a), cy + e * math.sin(a)


def route_points(
    px: float,
    py: float,
    tx: float,
    ty: float,
    obstacles: Sequence[Obstacle],
    zones: Sequence[PenaltyZone],
    virtuals: Sequence[Obstacle],
    field: FieldGeometry,
    pass_width: float,
    steps: int = 3,
) -> list[tuple[float, float]]:
    """The rules' path from (px, py) as its corners after p, ending at the target (module
    docstring): at most ``steps`` corners, then straight to the target."""
    out: list[tuple[float, float]] = []
    by_id = {o[4]: o for o in obstacles}
    for _ in range(steps):
        av = avoid(
            px, py, tx, ty, obstacles, zones=zones, virtuals=virtuals, field=field,
            pass_width=pass_width, hysteresis=0.0,
        )  # fmt: skip
        if av.side == 0 or av.waiting:
            break
        px, py = _next_point(px, py, av, by_id)
        out.append((px, py))
    out.append((tx, ty))
    return out
