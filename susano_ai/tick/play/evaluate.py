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
    ox = opp[:, 0][None, None, :] - sx[:, None, None]  # (S, 1, N)
    oy = opp[:, 1][None, None, :] - sy[:, None, None]
    s = np.clip((ox * dx[..., None] + oy * dy[..., None]) / ll[..., None], 0.0, 1.0)
    ex = ox - s * dx[..., None]
    ey = oy - s * dy[..., None]
    d2 = ex * ex + ey * ey  # (S, T, N)
    return np.asarray(np.all(d2 > clear * clear, axis=2))


def widest_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each row of ``mask``: the start index and length of its longest run of True (the
    first of equal runs)."""
    c = np.cumsum(mask, axis=1)
    reset = np.maximum.accumulate(np.where(mask, 0, c), axis=1)
    run = c - reset  # the length of the run ending at each column
    end = np.argmax(run, axis=1)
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
    sx, sy = np.array([bx]), np.array([by])
    start, length = widest_runs(open_mask(sx, sy, gx, ty, opp, clear))
    angle, mid = _run_angles(sx, sy, gx, ty, start, length)
    n = int(length[0])
    if n == 0:
        return gx, float(mid[0]), 0.0
    run = ty[int(start[0]) : int(start[0]) + n]
    ahead = opp[opp[:, 0] > bx - 100.0] if opp.shape[0] else opp
    if ahead.shape[0] == 0:
        return gx, float(mid[0]), float(angle[0])
    a_t = np.arctan2(run - by, gx - bx)
    d_o = np.maximum(np.hypot(ahead[:, 0] - bx, ahead[:, 1] - by), clear)
    a_o = np.arctan2(ahead[:, 1] - by, ahead[:, 0] - bx)
    r_o = np.arcsin(np.minimum(clear / d_o, 1.0))
    margin = (np.abs(a_t[:, None] - a_o[None, :]) - r_o[None, :]).min(axis=1)
    return gx, float(run[int(np.argmax(margin))]), float(angle[0])


def pass_margin(
    bx: float,
    by: float,
    px: np.ndarray,
    py: np.ndarray,
    opp: np.ndarray,
    ball_speed: float,
    robot_speed: float,
    reach_mm: float,
) -> np.ndarray:
    """For each receiver point: the smallest lead (s) the ball, at an average ``ball_speed``
    (m/s), has over the quickest opponent (at ``robot_speed``, reaching ``reach_mm`` around
    it) at the points of the line ball -> receiver. inf without opponents."""
    if opp.shape[0] == 0:
        return np.full(px.shape, np.inf)
    f = LINE_SHARES
    lx = bx + (px[:, None] - bx) * f[None, :]  # (C, L)
    ly = by + (py[:, None] - by) * f[None, :]
    t_ball = np.hypot(lx - bx, ly - by) / (ball_speed * 1e3)
    d = np.hypot(lx[..., None] - opp[:, 0], ly[..., None] - opp[:, 1]) - reach_mm  # (C, L, N)
    t_opp = np.maximum(d, 0.0) / (robot_speed * 1e3) + 0.1
    lead = t_opp.min(axis=2) - t_ball
    return np.asarray(lead.min(axis=1))


def shot_leads(
    bx: float,
    by: float,
    opp: np.ndarray,
    field: FieldGeometry,
    ball_speed: float,
    robot_speed: float,
) -> tuple[float, np.ndarray, np.ndarray]:
    """The goal line's x, the target y values along the mouth and, for each, the lead (s) a
    shot at ``ball_speed`` has over the quickest opponent (:func:`pass_margin`), taken as the
    least over the target and its neighbours so that a small aim error keeps the lead."""
    gx, ty = goal_targets(field)
    reach = field.robot_radius + field.ball_radius
    lead = pass_margin(bx, by, np.full(ty.shape, gx), ty, opp, ball_speed, robot_speed, reach)
    padded = np.concatenate((lead[:1], lead, lead[-1:]))
    robust = np.minimum(np.minimum(padded[:-2], padded[1:-1]), padded[2:])
    return gx, ty, robust


def support_grid(field: FieldGeometry, own_half_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """Candidate supporter spots: a grid over the field (own half only for a kick-off)."""
    hl, hw = field.half_length, field.half_width
    x_hi = -700.0 if own_half_only else hl - field.penalty_depth - 500.0
    xs = np.arange(-hl + field.penalty_depth + 800.0, x_hi + 1.0, 700.0)
    ys = np.arange(-hw + 500.0, hw - 499.0, 700.0)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return gx.ravel(), gy.ravel()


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
    angle, _ = shot_angles(px, py, opp, field)
    margin = pass_margin(
        bx, by, px, py, opp, 2.5, robot_speed, field.robot_radius + field.ball_radius
    )
    safe = np.clip(margin, -0.5, 0.5)
    to_goal = np.hypot(field.half_length - px, py) / field.length
    d_ball = np.hypot(px - bx, py - by)
    fair = -np.abs(d_ball - 2500.0) / 2500.0
    return np.asarray(3.0 * angle + 1.0 * safe - 0.6 * to_goal + 0.3 * fair)
