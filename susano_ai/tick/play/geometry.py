"""Small pure helpers of the game layer: angles, the ball's rolling path, kick and chip speeds.

Units: mm, m/s (numerically mm/ms), s, rad. The ball model is the simulator's two-phase one
(docs/simulator.md: it slides at 3 m/s^2 until it rolls at 5/7 of the kick speed, then rolls at
``decel``), good enough to choose a kick speed and an interception point.
"""

from __future__ import annotations

import math

import numpy as np

SLIDE_DECEL = 3.0  # m/s^2, the sliding phase of a kicked ball
ROLL_SWITCH = 5.0 / 7.0  # it rolls at this share of the kick speed
G = 9.81

T_GRID = np.arange(0.0, 4.0, 0.04)  # interception times tried (s)


def wrap(a: float) -> float:
    """The angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def unit(dx: float, dy: float) -> tuple[float, float]:
    n = math.hypot(dx, dy)
    return (1.0, 0.0) if n < 1e-9 else (dx / n, dy / n)


def rolled_mm(speed: float, decel: float, t: np.ndarray) -> np.ndarray:
    """Distance (mm) a ball rolling at ``speed`` (m/s) covers in ``t`` (s), decelerating at
    ``decel`` (m/s^2) until it rests."""
    if decel <= 0.0:
        return np.asarray(speed * t * 1e3)
    t_stop = speed / decel
    tt = np.minimum(t, t_stop)
    return np.asarray((speed * tt - 0.5 * decel * tt * tt) * 1e3)


def rest_distance_mm(speed: float, decel: float) -> float:
    return math.inf if decel <= 0.0 else speed * speed / (2.0 * decel) * 1e3


def intercept(
    rx: float,
    ry: float,
    bx: float,
    by: float,
    bvx: float,
    bvy: float,
    robot_speed: float,
    decel: float,
    reach_mm: float,
) -> tuple[float, float, float]:
    """Where a robot at (rx, ry) first reaches the rolling ball: ``(x, y, t)``, the ball's
    position at the first time ``t`` the robot (at ``robot_speed``, plus 0.2 s to start) can be
    within ``reach_mm`` of it; the ball's resting point when it never can before."""
    speed = math.hypot(bvx, bvy)
    if speed < 1e-6:
        d = max(math.hypot(bx - rx, by - ry) - reach_mm, 0.0)
        return bx, by, d / (robot_speed * 1e3) + 0.2
    ux, uy = bvx / speed, bvy / speed
    s = rolled_mm(speed, decel, T_GRID)
    px = bx + ux * s
    py = by + uy * s
    gap = np.maximum(np.hypot(px - rx, py - ry) - reach_mm, 0.0)
    t_robot = gap / (robot_speed * 1e3) + 0.2
    ok = np.nonzero(t_robot <= T_GRID)[0]
    i = int(ok[0]) if ok.size else len(T_GRID) - 1
    t = float(T_GRID[i]) if ok.size else float(t_robot[i])
    return float(px[i]), float(py[i]), t


def kick_speed_for(distance_mm: float, arrival: float, decel: float, top: float) -> float:
    """The kick speed (m/s) at which a ball reaches ``distance_mm`` at ``arrival`` m/s (the
    two-phase model), within [1, ``top``]."""
    d = distance_mm * 1e-3
    k2 = ROLL_SWITCH * ROLL_SWITCH
    denom = k2 + decel * (1.0 - k2) / SLIDE_DECEL
    v0 = math.sqrt(max(arrival * arrival + 2.0 * decel * d, 0.0) / denom)
    return max(1.0, min(v0, top))


def chip_height_mm(x_mm: float, speed: float, angle: float) -> float:
    """Height (mm) of a chipped ball's bottom ``x_mm`` from where it was launched."""
    vx = speed * math.cos(angle)
    if vx <= 1e-9:
        return 0.0
    x = x_mm * 1e-3
    t = x / vx
    return (speed * math.sin(angle) * t - 0.5 * G * t * t) * 1e3


def chip_speed(
    blocker_mm: float, target_mm: float, angle: float, clear_mm: float, top: float, half: float
) -> float | None:
    """The lowest chip speed (m/s, steps of 0.25) whose ball is above ``clear_mm`` over the
    whole width of a blocker (``blocker_mm`` +- ``half`` from the launch) and lands before
    ``target_mm``; None when no speed up to ``top`` does."""
    v = 1.5
    while v <= top + 1e-9:
        first_landing = v * v * math.sin(2.0 * angle) / G * 1e3
        near = chip_height_mm(blocker_mm - half, v, angle)
        far = chip_height_mm(blocker_mm + half, v, angle)
        if near > clear_mm and far > clear_mm and first_landing <= target_mm:
            return v
        v += 0.25
    return None


def segment_distances(
    ax: float, ay: float, bx: float, by: float, px: np.ndarray, py: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point (px, py) from the segment a-b, and where along it (0..1) it
    projects."""
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    if ll < 1e-9:
        return np.hypot(px - ax, py - ay), np.zeros_like(px)
    s = np.clip(((px - ax) * dx + (py - ay) * dy) / ll, 0.0, 1.0)
    return np.hypot(px - (ax + s * dx), py - (ay + s * dy)), s
