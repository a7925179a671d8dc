"""Eq. 2 of the paper: the empirical speed compensation V' = (c0 * theta + c1 + c2) * V.

``theta`` is the direction of travel in degrees, counter-clockwise from the robot's forward axis,
in [0, 360) (the paper does not say which range; with c0 = 1e-5 the choice moves V' by at most
0.36 %). With the paper's coefficients (1e-5, 3.05e-3, 0.976) the factor is 0.979-0.983, which does
not undo the 24 % loss the paper reports (NOTES.md): it is kept as printed and configurable, and
applied only when ``robot.compensation`` is on (off for simulated robots, whose wheels do not lose
that speed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def direction_deg(forward: float, left: float) -> float:
    """Direction of travel in degrees in [0, 360), 0 = forward, 90 = left."""
    if forward == 0.0 and left == 0.0:
        return 0.0
    deg = math.degrees(math.atan2(left, forward)) % 360.0
    return 0.0 if deg >= 360.0 else deg


def compensation_factor(theta_deg: float, coeffs: Sequence[float]) -> float:
    """The factor of Eq. 2, (c0 * theta + c1 + c2)."""
    c0, c1, c2 = coeffs
    return c0 * theta_deg + c1 + c2


def compensate(forward: float, left: float, coeffs: Sequence[float]) -> tuple[float, float]:
    """Scale the translational velocity by Eq. 2 (the direction is kept)."""
    k = compensation_factor(direction_deg(forward, left), coeffs)
    return forward * k, left * k
