"""The DPL frame (paper section 3.1, Eq. 9): origin at the robot centre, x axis along the desired
path line from the robot to the target. Distances mm, angles rad."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class DplFrame:
    """A DPL frame: origin (ox, oy) in the field, unit x axis (c, s), target at (length, 0)."""

    ox: float
    oy: float
    c: float
    s: float
    length: float

    @property
    def angle(self) -> float:
        """Direction of the DPL in the field frame."""
        return math.atan2(self.s, self.c)

    def to_dpl(self, x: float, y: float) -> tuple[float, float]:
        """A field point in the DPL frame."""
        ux = x - self.ox
        uy = y - self.oy
        return ux * self.c + uy * self.s, uy * self.c - ux * self.s

    def to_field(self, x: float, y: float) -> tuple[float, float]:
        """A DPL-frame point in the field."""
        return self.ox + x * self.c - y * self.s, self.oy + x * self.s + y * self.c


def dpl_frame(rx: float, ry: float, tx: float, ty: float) -> DplFrame:
    """The DPL frame from the robot (rx, ry) to the target (tx, ty). Eq. 9: X_T_DPL is the
    distance to the target. A target on the robot gives the field's own axes."""
    dx = tx - rx
    dy = ty - ry
    d = math.hypot(dx, dy)
    if d < 1e-9:
        return DplFrame(rx, ry, 1.0, 0.0, 0.0)
    return DplFrame(rx, ry, dx / d, dy / d, d)


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
