"""Eq. 1 of the paper: four omni wheels, body velocity <-> wheel speeds.

Axis convention (used everywhere on the robot side): the robot's own frame has x forward, y to
the left, and the rotation omega counter-clockwise, seen from above. A direction angle is measured
counter-clockwise from the forward axis. The paper feeds (V sin(theta), V cos(theta)) to its
matrix, i.e. its angles are measured from the forward axis too; the printed matrix entries
(-1/cos, 1/sin) are not a kinematic relation (see ../shared/seed/NOTES.md), so the standard one is
used:

    v_i = -sin(theta_i) * vx + cos(theta_i) * vy + r * omega

where ``theta_i`` is the angular position of wheel i (40, 140, 220, 320 degrees: front-left,
back-left, back-right, front-right), ``(-sin, cos)`` its rolling direction (tangential,
counter-clockwise), ``r`` the centre-to-wheel distance and ``v_i`` the wheel's surface speed
(m/s; positive turns the robot counter-clockwise). The wheel's angular speed is ``v_i / r_wheel``.

Forward kinematics is the least-squares inverse (Moore-Penrose pseudo-inverse, computed once):
four wheels over-determine three body velocities, so inconsistent wheel speeds (slip) are
projected onto the nearest rigid-body motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..settings import RobotSettings

Wheels = tuple[float, float, float, float]
Body = tuple[float, float, float]


def _invert3(m: list[list[float]]) -> list[list[float]]:
    """Inverse of a 3x3 matrix by cofactors (raises ValueError when singular)."""
    a, b, c = m[0]
    d, e, f = m[1]
    g, h, i = m[2]
    co = [
        [e * i - f * h, -(d * i - f * g), d * h - e * g],
        [-(b * i - c * h), a * i - c * g, -(a * h - b * g)],
        [b * f - c * e, -(a * f - c * d), a * e - b * d],
    ]
    det = a * co[0][0] + b * co[0][1] + c * co[0][2]
    if abs(det) < 1e-12:
        raise ValueError("wheel geometry is degenerate: the wheels cannot drive every direction")
    return [[co[col][row] / det for col in range(3)] for row in range(3)]


@dataclass(frozen=True, slots=True)
class Kinematics:
    """Eq. 1 with its matrix ``rows`` (4 x 3, surface speeds) and the pseudo-inverse ``pinv``
    (3 x 4). Speeds in m/s, omega in rad/s, distances in m."""

    rows: tuple[Body, Body, Body, Body]
    pinv: tuple[Wheels, Wheels, Wheels]
    wheel_radius_m: float
    wheel_distance_m: float

    @staticmethod
    def from_angles(
        angles_deg: Sequence[float], wheel_distance_mm: float, wheel_radius_mm: float
    ) -> Kinematics:
        if len(angles_deg) != 4:
            raise ValueError("four wheel angles are needed")
        r = wheel_distance_mm / 1000.0
        rows = tuple((-math.sin(math.radians(a)), math.cos(math.radians(a)), r) for a in angles_deg)
        # pinv = (J^T J)^-1 J^T, J^T J is 3 x 3.
        jtj = [[sum(row[p] * row[q] for row in rows) for q in range(3)] for p in range(3)]
        inv = _invert3(jtj)
        pinv = tuple(
            tuple(sum(inv[p][q] * rows[w][q] for q in range(3)) for w in range(4)) for p in range(3)
        )
        return Kinematics(
            rows=rows,  # type: ignore[arg-type]
            pinv=pinv,  # type: ignore[arg-type]
            wheel_radius_m=wheel_radius_mm / 1000.0,
            wheel_distance_m=r,
        )

    @staticmethod
    def from_settings(robot: RobotSettings) -> Kinematics:
        return Kinematics.from_angles(
            robot.wheel_angles_deg, robot.wheel_distance_mm, robot.wheel_radius_mm
        )

    def wheel_speeds(self, forward: float, left: float, omega: float) -> Wheels:
        """Inverse kinematics: body velocity -> wheel surface speeds (m/s)."""
        a, b, c, d = (row[0] * forward + row[1] * left + row[2] * omega for row in self.rows)
        return (a, b, c, d)

    def wheel_angular(self, forward: float, left: float, omega: float) -> Wheels:
        """Inverse kinematics: body velocity -> wheel angular speeds (rad/s), Eq. 1's V_i."""
        k = 1.0 / self.wheel_radius_m
        a, b, c, d = self.wheel_speeds(forward, left, omega)
        return (a * k, b * k, c * k, d * k)

    def body_velocity(self, wheels: Sequence[float]) -> Body:
        """Least-squares forward kinematics: wheel surface speeds (m/s) -> body velocity."""
        w0, w1, w2, w3 = wheels
        f, le, om = (p[0] * w0 + p[1] * w1 + p[2] * w2 + p[3] * w3 for p in self.pinv)
        return (f, le, om)
