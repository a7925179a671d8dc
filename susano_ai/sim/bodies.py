"""The simulated bodies' identities and shapes (pure): robot slots, motion kinds, and the robot's
footprint with its flat mouth.

Slots: blue robots 0..15 are slots 0..15, yellow robots 0..15 are slots 16..31.

The footprint is the 90 mm disc cut flat at the front: the mouth is the chord that spans
``mouth_angle`` (about 55 degrees) around the heading, ``R cos(angle / 2)`` in front of the centre
and ``2 R sin(angle / 2)`` wide, where the kicker and the dribbler bar sit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..settings import TeamColor

SLOTS_PER_TEAM = 16
ABSENT, MOTOR, KINEMATIC, SCRIPTED = 0, 1, 2, 3
ROBOT_RADIUS = 90.0
BALL_RADIUS = 21.5


def slot_of(color: TeamColor, robot_id: int) -> int:
    if not 0 <= robot_id < SLOTS_PER_TEAM:
        raise ValueError(f"robot id {robot_id} outside 0..15")
    return (0 if color == "blue" else SLOTS_PER_TEAM) + robot_id


def robot_of(slot: int) -> tuple[TeamColor, int]:
    color: TeamColor = "blue" if slot < SLOTS_PER_TEAM else "yellow"
    return color, slot % SLOTS_PER_TEAM


@dataclass(frozen=True, slots=True)
class FootprintContact:
    """The nearest point of a footprint to a point, in the robot's frame (forward ``f``, left
    ``l``; mm). ``distance`` is signed (negative inside), ``(nf, nl)`` the outward unit normal
    there, ``(cf, cl)`` the nearest point of the outline, ``mouth`` whether it lies on the
    chord."""

    distance: float
    nf: float
    nl: float
    cf: float
    cl: float
    mouth: bool


@dataclass(frozen=True, slots=True)
class Footprint:
    """A robot's outline seen from above: a disc of ``radius`` minus the cap in front of the
    chord ``mouth_depth`` ahead of the centre, ``2 * mouth_half`` wide."""

    radius: float
    mouth_depth: float
    mouth_half: float

    @staticmethod
    def with_mouth(radius: float, mouth_angle_deg: float) -> Footprint:
        half = math.radians(mouth_angle_deg) / 2.0
        return Footprint(radius, radius * math.cos(half), radius * math.sin(half))

    def contact(self, f: float, l: float) -> FootprintContact:  # noqa: E741
        """Where the point (f, l) of the robot's frame meets the outline (plain floats)."""
        d, w, big_r = self.mouth_depth, self.mouth_half, self.radius
        if f > d and abs(l) <= w:  # in front of the chord
            return FootprintContact(f - d, 1.0, 0.0, d, l, True)
        rho = math.hypot(f, l)
        if f <= d and rho <= big_r:  # inside: out through the nearer of the chord and the arc
            to_arc, to_chord = rho - big_r, f - d
            if to_chord >= to_arc and abs(l) <= w:
                return FootprintContact(to_chord, 1.0, 0.0, d, l, True)
            if rho < 1e-9:
                return FootprintContact(-d, 1.0, 0.0, d, 0.0, True)
            nf, nl = f / rho, l / rho
            return FootprintContact(to_arc, nf, nl, big_r * nf, big_r * nl, False)
        if f * big_r <= d * rho:  # beside or behind the chord: the arc is nearest
            nf, nl = f / rho, l / rho
            return FootprintContact(rho - big_r, nf, nl, big_r * nf, big_r * nl, False)
        corner = w if l > 0.0 else -w  # ahead of the chord but beside it: its end
        df, dl = f - d, l - corner
        dist = math.hypot(df, dl)
        return FootprintContact(dist, df / dist, dl / dist, d, corner, False)
