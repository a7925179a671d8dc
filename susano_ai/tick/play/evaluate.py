"""Scored evaluation of shots, passes and supporter spots, many candidates at once (numpy).

- :func:`best_shot`: the widest run of open target points on the opponent goal mouth (a target
  is open when no opponent's disc meets the ball's line to it), and its angle seen from the ball.
- :func:`pass_margin`: for each candidate receiver point, how much sooner (s) the ball gets to
  every point of its line than the quickest opponent does; above 0 nobody reaches it first.
- :func:`shot_leads`: the same lead for shots at the points of the goal mouth: a keeper that
  moves counts where it can get to, not only where it stands.
- :func:`spot_scores`: supporter spots scored by open goal angle and pass safety.
"""

from __future__ import annotations

import functools

import numpy as np

from ...field import FieldGeometry

MOUTH_POINTS = 15
LINE_POINTS = 8
LINE_SHARES = np.linspace(0.15, 1.0, LINE_POINTS)  # along a pass line (the start: the passer's)
OPEN_MARGIN_MM = 20.0  # air kept between the ball's line and an opponent's disc


@functools.lru_cache(maxsize=8)
def goal_targets(field: FieldGeometry) -> tuple[float, np.ndarray]:
    """The x of the opponent goal line and the target y values along its mouth (read only)."""
    h = field.goal_width / 2.0 - field.ball_radius - 40.0
    ty = np.linspace(-h, h, MOUTH_POINTS)
    ty.flags.writeable = False
    return field.half_length, ty


def open_mask(
    sx: np.ndarray, sy: np.ndarray, tx: float, ty: np.ndarray, opp: np.ndarray, clear: float
) -> np.ndarray:
    """(S, T) booleans: the line from source s to target (tx, ty[t]) passes no opponent disc."""
    if opp.shape[0] == 0:
        return np.ones((sx.shape[0], ty.shape[0]), dtype=bool)
    dx = tx - sx[:, None]  # (S, 1)
    dy = ty[None, :] - sy[:, None]  # (S, T)
    ll = dx * dx + dy * dy + 1e-9
    return _open(sx[:, None], sy[:, None], dx, dy, ll, opp, clear)


def _open(
    sx2: np.ndarray,
    sy2: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    ll: np.ndarray,
    opp: np.ndarray,
    clear: float,
) -> np.ndarray:
    """:func:`open_mask` from the lines' parts, shaped (S, 1), (S, 1), (S, 1), (S, T), (S, T).
    The opponents are the first axis (N, S, T): the least over them is then a few elementwise
    minima, not a reduction of every row. A line is open when its least squared distance is
    above ``clear``'s square (NaN: closed, as before). The clip of the projection to [0, 1] is a
    maximum and a minimum: they differ from ``np.clip`` only in the sign of a zero, which no
    square below sees."""
    ox = opp[:, 0, None, None] - sx2  # (N, S, 1)
    oy = opp[:, 1, None, None] - sy2
    # the operations of s = min(max((ox dx + oy dy) / ll, 0), 1), ex = ox - s dx,
    # ey = oy - s dy and d2 = ex ex + ey ey, each into an array of its own (N, S, T) or made
    # before: the arrays are the most of this function's time, and a sum is the same either way
    s = oy * dy
    s += ox * dx
    s /= ll
    np.maximum(s, 0.0, out=s)
    np.minimum(s, 1.0, out=s)
    ex = s * dx
    np.subtract(ox, ex, out=ex)
    ey = s * dy
    np.subtract(oy, ey, out=ey)
    ex *= ex
    ey *= ey
    ex += ey  # d2, (N, S, T)
    return np.asarray(ex.min(axis=0) > clear * clear)


def widest_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each row of ``mask``: the start index and length of its longest run of True (the
    first of equal runs)."""
    c = mask.cumsum(axis=1)
    reset = np.maximum.accumulate(np.where(mask, 0, c), axis=1)
    run = c - reset  # the length of the run ending at each column
    end = run.argmax(axis=1)
    length = run[np.arange(mask.shape[0]), end]
    return end - length + 1, length


def shot_angles(
    sx: np.ndarray, sy: np.ndarray, opp: np.ndarray, field: FieldGeometry
) -> tuple[np.ndarray, np.ndarray]:
    """For each source point: the open angle (rad) of its widest free run on the goal mouth
    and the y of the run's middle."""
    gx, ty = goal_targets(field)
    clear = field.robot_radius + field.ball_radius + OPEN_MARGIN_MM
    start, length = widest_runs(open_mask(sx, sy, gx, ty, opp, clear))
    return _run_angles(sx, sy, gx, ty, start, length)


def _run_angles(
    sx: np.ndarray,
    sy: np.ndarray,
    gx: float,
    ty: np.ndarray,
    start: np.ndarray,
    length: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The angle (rad) of each source's run of the goal mouth and the y of its middle."""
    lo = ty[np.clip(start, 0, len(ty) - 1)]
    hi = ty[np.clip(start + length - 1, 0, len(ty) - 1)]
    a_lo = np.arctan2(lo - sy, gx - sx)
    a_hi = np.arctan2(hi - sy, gx - sx)
    # a single open point still has the width of one step
    step = (ty[1] - ty[0]) / np.maximum(np.hypot(gx - sx, 0.0), 1.0)
    angle = np.where(length > 0, np.abs(a_hi - a_lo) + step, 0.0)
    return angle, (lo + hi) / 2.0


def best_shot(
    bx: float, by: float, opp: np.ndarray, field: FieldGeometry
) -> tuple[float, float, float]:
    """The shot from the ball: target (x, y) and the open angle (rad; 0: no open line) of the
    widest free run of the goal mouth. The target is the point of that run farthest, in angle
    seen from the ball, from every opponent ahead of the ball (a keeper has the most to move)."""
    gx, ty = goal_targets(field)
    clear = field.robot_radius + field.ball_radius + OPEN_MARGIN_MM
    if opp.shape[0] == 0:
        row = [True] * ty.shape[0]
    else:
        dx = np.array([[gx - bx]])
        dy = (ty - by)[None, :]
        ll = dx * dx + dy * dy + 1e-9
        row = _open(np.array([[bx]]), np.array([[by]]), dx, dy, ll, opp, clear)[0].tolist()
    # widest_runs of the one row: the first longest run of open targets
    n, end, run = 0, 0, 0
    for t, ok in enumerate(row):
        run = run + 1 if ok else 0
        if run > n:
            n, end = run, t
    start = end - n + 1
    if n == 0:  # _run_angles' middle: ty[start] is ty[1], ty[start + n - 1] is ty[0]
        return gx, float((ty[1] + ty[0]) / 2.0), 0.0
    lo, hi = ty[start : start + 1], ty[end : end + 1]
    mid = float((lo[0] + hi[0]) / 2.0)
    ahead = opp[opp[:, 0] > bx - 100.0] if opp.shape[0] else opp
    # _run_angles' angle: its step is hypot(gx - bx, 0) = |gx - bx|, at least 1 mm
    a = np.arctan2(np.concatenate((lo, hi)) - by, np.array([gx - bx, gx - bx]))
    angle = float(abs(a[1] - a[0]) + (ty[1] - ty[0]) / max(abs(gx - bx), 1.0))
    if ahead.shape[0] == 0:
        return gx, mid, angle
    run_y = ty[start : start + n]
    a_t = np.arctan2(run_y - by, gx - bx)
    d_o = np.maximum(np.hypot(ahead[:, 0] - bx, ahead[:, 1] - by), clear)
    a_o = np.arctan2(ahead[:, 1] - by, ahead[:, 0] - bx)
    r_o = np.arcsin(np.minimum(clear / d_o, 1.0))
    margin = (np.abs(a_t - a_o[:, None]) - r_o[:, None]).min(axis=0)  # (M, n) -> (n,)
    return gx, float(run_y[int(margin.argmax())]), angle


def pass_margin(
    bx: float,
    by: float,
    px: np.ndarray,
    py: np.ndarray,
    opp: np.ndarray,
    ball_speed: float | np.ndarray,
    robot_speed: float,
    reach_mm: float,
    accel: float = 0.0,
) -> np.ndarray:
    """For each receiver point: the smallest lead (s) the ball, at an average ``ball_speed``
    (m/s; one per point, or one for all), has over the quickest opponent (at ``robot_speed``,
    reaching ``reach_mm`` around it; with ``accel`` > 0 (m/s^2) starting from rest, else at
    full speed at once) at the points of the line ball -> receiver. inf without opponents."""
    if opp.shape[0] == 0:
        return np.full(px.shape, np.inf)
    f = LINE_SHARES[:, None]
    lx = bx + (px - bx) * f  # (L, C): the reductions run over the first axes, elementwise
    ly = by + (py - by) * f
    t_ball = np.hypot(lx - bx, ly - by) / (ball_speed * 1e3)
    # the quickest opponent is the nearest: the time from the distance is monotone (each
    # rounded step of it is), so its least over the opponents is the time of the least distance
    ox = opp[:, 0, None, None]
    oy = opp[:, 1, None, None]
    d = np.hypot(lx - ox, ly - oy).min(axis=0) - reach_mm  # (N, L, C) -> (L, C)
    d = np.maximum(d, 0.0)
    if accel > 0.0:  # from rest: sqrt(2 d / a) up to full speed, then at it
        ramp_mm = robot_speed * robot_speed / (2.0 * accel) * 1e3
        t_opp = (
            np.where(
                d <= ramp_mm,
                np.sqrt(2.0 * d * 1e-3 / accel),
                robot_speed / accel + (d - ramp_mm) / (robot_speed * 1e3),
            )
            + 0.1
        )
    else:
        t_opp = d / (robot_speed * 1e3) + 0.1
    return np.asarray((t_opp - t_ball).min(axis=0))


def shot_leads(
    bx: float,
    by: float,
    opp: np.ndarray,
    field: FieldGeometry,
    ball_speed: float,
    robot_speed: float,
    accel: float = 0.0,
) -> tuple[float, np.ndarray, np.ndarray]:
    """The goal line's x, the target y values along the mouth and, for each, the lead (s) a
    shot at ``ball_speed`` has over the quickest opponent (:func:`pass_margin`, ``accel`` as
    there), taken as the least over the target and its neighbours so that a small aim error
    keeps the lead."""
    gx, ty = goal_targets(field)
    reach = field.robot_radius + field.ball_radius
    tx = np.full(ty.shape, gx)
    lead = pass_margin(bx, by, tx, ty, opp, ball_speed, robot_speed, reach, accel)
    padded = np.concatenate((lead[:1], lead, lead[-1:]))
    robust = np.minimum(np.minimum(padded[:-2], padded[1:-1]), padded[2:])
    return gx, ty, robust


def support_axes(field: FieldGeometry, own_half_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """The x and the y values of the supporter grid (:func:`support_grid`)."""
    hl, hw = field.half_length, field.half_width
    x_hi = -700.0 if own_half_only else hl - field.penalty_depth - 500.0
    xs = np.arange(-hl + field.penalty_depth + 800.0, x_hi + 1.0, 700.0)
    ys = np.arange(-hw + 500.0, hw - 499.0, 700.0)
    return xs, ys


def support_grid(field: FieldGeometry, own_half_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """Candidate supporter spots: a grid over the field (own half only for a kick-off); point
    ``i`` is at ``xs[i // len(ys)], ys[i % len(ys)]`` of :func:`support_axes`."""
    xs, ys = support_axes(field, own_half_only)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return gx.ravel(), gy.ravel()


class SpotScorer:
    """:func:`spot_scores` of fixed spots (a share of the supporter grid), bit for bit: what
    depends on the spots and the field only is computed once, in the same operations."""

    __slots__ = ("_geom", "_goal", "_gxs", "_rows", "_step", "_ty", "field", "px", "py")

    def __init__(self, px: np.ndarray, py: np.ndarray, field: FieldGeometry) -> None:
        gx, ty = goal_targets(field)
        px = np.ascontiguousarray(px, dtype=float)
        py = np.ascontiguousarray(py, dtype=float)
        self.px, self.py, self.field, self._ty = px, py, field, ty
        dx = gx - px[:, None]
        dy = ty[None, :] - py[:, None]
        ll = dx * dx + dy * dy + 1e-9
        self._geom = (px[:, None], py[:, None], dx, dy, ll)
        self._gxs = gx - px
        self._step = (ty[1] - ty[0]) / np.maximum(np.hypot(gx - px, 0.0), 1.0)
        self._goal = 0.6 * (np.hypot(field.half_length - px, py) / field.length)
        self._rows = np.arange(px.shape[0])

    def scores(self, bx: float, by: float, opp: np.ndarray, robot_speed: float) -> np.ndarray:
        """``spot_scores(px, py, bx, by, opp, field, robot_speed)``."""
        f = self.field
        px, py, ty = self.px, self.py, self._ty
        clear = f.robot_radius + f.ball_radius + OPEN_MARGIN_MM
        if opp.shape[0] == 0:
            mask = np.ones((px.shape[0], ty.shape[0]), dtype=bool)
        else:
            mask = _open(*self._geom, opp, clear)
        # widest_runs: start and length of each row's first longest run (always within ty)
        c = mask.cumsum(axis=1)
        run = c - np.maximum.accumulate(np.where(mask, 0, c), axis=1)
        end = run.argmax(axis=1)
        length = run[self._rows, end]
        # _run_angles: lo = ty[start], hi = ty[start + length - 1], that is ty[end] (no point
        # open: start 1, length 0, end 0); the clips there never change an index
        lo = ty[end - length + 1]
        hi = ty[end]
        a_lo = np.arctan2(lo - py, self._gxs)
        a_hi = np.arctan2(hi - py, self._gxs)
        angle = np.where(length > 0, np.abs(a_hi - a_lo) + self._step, 0.0)
        reach = f.robot_radius + f.ball_radius
        margin = pass_margin(bx, by, px, py, opp, 2.5, robot_speed, reach)
        # np.clip as a maximum and a minimum: the margin is never -0.0 (at least 0.1 - t_ball)
        safe = np.minimum(np.maximum(margin, -0.5), 0.5)
        fair = np.abs(np.hypot(px - bx, py - by) - 2500.0) / -2500.0
        return np.asarray(3.0 * angle + safe - self._goal + 0.3 * fair)


def spot_scores(
    px: np.ndarray,
    py: np.ndarray,
    bx: float,
    by: float,
    opp: np.ndarray,
    field: FieldGeometry,
    robot_speed: float,
) -> np.ndarray:
    """Score of each supporter spot (higher is better): its open goal angle, whether a pass
    from the ball gets there first, closeness to the goal, a fair distance from the ball."""
    return SpotScorer(px, py, field).scores(bx, by, opp, robot_speed)
