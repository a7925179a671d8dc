"""Field geometry in the project's frame (mm): origin at the centre, own goal at negative x."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Rect:
    """An axis-aligned rectangle, x_min < x_max, y_min < y_max (mm)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """True when (x, y) lies inside the rectangle grown by ``margin`` on every side."""
        return (
            self.x_min - margin <= x <= self.x_max + margin
            and self.y_min - margin <= y <= self.y_max + margin
        )


@dataclass(frozen=True, slots=True)
class FieldGeometry:
    """The dimensions that matter to the team AI (mm). Lengths are between line centres."""

    name: str
    length: float
    width: float
    goal_width: float
    goal_depth: float
    boundary_width: float
    boundary_width_goal_line: float
    penalty_depth: float
    penalty_width: float
    center_circle_radius: float = 500.0
    robot_radius: float = 90.0
    ball_radius: float = 21.5

    @property
    def half_length(self) -> float:
        return self.length / 2.0

    @property
    def half_width(self) -> float:
        return self.width / 2.0

    def playing_area(self) -> Rect:
        """The field inside the touch and goal lines."""
        return Rect(-self.half_length, self.half_length, -self.half_width, self.half_width)

    def outer_area(self) -> Rect:
        """The field plus its boundary: where a robot or ball can physically be."""
        return Rect(
            -self.half_length - self.boundary_width_goal_line,
            self.half_length + self.boundary_width_goal_line,
            -self.half_width - self.boundary_width,
            self.half_width + self.boundary_width,
        )

    def own_penalty_area(self) -> Rect:
        """The defense area in front of the own goal (negative x)."""
        h = self.penalty_width / 2.0
        return Rect(-self.half_length, -self.half_length + self.penalty_depth, -h, h)

    def opponent_penalty_area(self) -> Rect:
        """The defense area in front of the opponent goal (positive x)."""
        h = self.penalty_width / 2.0
        return Rect(self.half_length - self.penalty_depth, self.half_length, -h, h)
