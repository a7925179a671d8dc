"""``baseline``: a built-in simple opponent for simulated matches (pure).

Every field robot chases the ball and kicks it at the other team's goal; the keeper stands on its
goal line and follows the ball's y. It reads the ground truth of the simulator core and the
referee's command (no tracking, no planner) and drives its robots through the simulation
protocol (``SimulatorCore.handle_robot_control``: kinematic robots, global velocities), so it
plays by the same physics and referee as the team under test. Within the rules only where it is
cheap: in STOP, placements, timeouts and the other team's restarts it keeps 800 mm from the ball
under 1.2 m/s (in the other team's placement, from the whole way from the ball to the designated
position); at its own restarts one robot takes the kick; field robots keep out of both
defense areas. Frame: SSL-Vision's (mm, m/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..field import FieldGeometry
from ..settings import Side, TeamColor
from .core import SimulatorCore
from .physics import Pose
from .protocol import Move, encode_robot_control

ROBOT_RADIUS = 90.0
KEEP_AWAY_MM = 800.0
SLOW_SPEED = 1.2  # m/s in STOP and the other team's restarts
MAX_SPEED = 2.0
KICK_SPEED = 5.0  # m/s: a legal shot
GAIN = 2.5  # 1/s: speed per metre to the target
TURN_GAIN = 4.0  # rad/s per rad
MAX_TURN = 6.0
BEHIND_MM = 150.0  # the approach point behind the ball (centre to centre)
ALIGN_COS = math.cos(math.radians(25.0))
AREA_MARGIN_MM = 250.0


@dataclass(frozen=True, slots=True)
class Situation:
    """What the referee allows the baseline team: ``mode`` is halt, keep_away, kickoff_prepare
    (own half, outside the centre circle; ``ours``: one robot takes it), or play."""

    mode: str
    ours: bool = False


def situation(
    command: str, color: TeamColor, ball_in_play: bool, taker: TeamColor | None = None
) -> Situation:
    """The baseline's mode for a referee command (``ball_in_play``: a restart was taken;
    ``taker``: the team whose kick-off or penalty a NORMAL_START releases)."""
    mine = command.endswith("_" + color.upper())
    if command == "NORMAL_START" and not ball_in_play and taker is not None and taker != color:
        return Situation("keep_away")
    if command == "HALT":
        return Situation("halt")
    if command in ("STOP", "GOAL_BLUE", "GOAL_YELLOW") or command.startswith(
        ("TIMEOUT", "BALL_PLACEMENT")
    ):
        return Situation("keep_away")
    if command.startswith("PREPARE_KICKOFF"):
        return Situation("kickoff_prepare", mine)
    if command.startswith("PREPARE_PENALTY"):
        return Situation("keep_away")
    if command.startswith(("DIRECT_FREE", "INDIRECT_FREE")):
        return Situation("play") if mine or ball_in_play else Situation("keep_away")
    return Situation("play")  # NORMAL_START, FORCE_START


class Baseline:
    """The baseline team of ``color`` defending the goal on ``side``."""

    def __init__(
        self, color: TeamColor, side: Side, field: FieldGeometry, *, keeper_id: int = 0
    ) -> None:
        self.color = color
        self.field = field
        self.keeper_id = keeper_id
        self.goal_x = -field.half_length if side == "negative" else field.half_length
        self.target_x = -self.goal_x  # the goal it attacks
        self.commands = 0

    def moves(
        self,
        core: SimulatorCore,
        command: str,
        ball_in_play: bool,
        taker: TeamColor | None = None,
        designated: tuple[float, float] | None = None,
    ) -> list[Move]:
        """One velocity command per robot of the team for this instant (``designated``: the
        ball placement's target, SSL-Vision frame)."""
        robots = [p for p in core.poses() if p.color == self.color]
        ball = core.ball()
        sit = situation(command, self.color, ball_in_play, taker)
        if sit.mode == "halt" or ball is None:
            return [Move(p.id, "global", (0.0, 0.0, 0.0)) for p in robots]
        bx, by = ball[0], ball[1]
        field = [p for p in robots if p.id != self.keeper_id]
        playing = sit.mode == "play"
        out = [self._keeper(p, bx, by, playing) for p in robots if p.id == self.keeper_id]
        if sit.mode == "keep_away":
            to = designated if command.startswith("BALL_PLACEMENT") else None
            out += [self._keep_away(p, bx, by, i, len(field), to) for i, p in enumerate(field)]
        elif sit.mode == "kickoff_prepare":
            kicker = _nearest(field, bx, by) if sit.ours else None
            for i, p in enumerate(field):
                if kicker is not None and p.id == kicker.id:
                    out.append(self._approach(p, bx, by, kick=False))
                else:
                    out.append(self._own_half(p, i, len(field)))
        else:
            out += [self._approach(p, bx, by, kick=True) for p in field]
        return out

    def drive(
        self,
        core: SimulatorCore,
        command: str,
        ball_in_play: bool,
        taker: TeamColor | None = None,
        designated: tuple[float, float] | None = None,
    ) -> bytes:
        """Send this instant's moves to the core; returns the RobotControlResponse."""
        self.commands += 1
        data = encode_robot_control(self.moves(core, command, ball_in_play, taker, designated))
        return core.handle_robot_control(self.color, data)

    # -- behaviours --------------------------------------------------------------------------

    def _keeper(self, p: Pose, bx: float, by: float, playing: bool) -> Move:
        f = self.field
        inward = 1.0 if self.goal_x < 0 else -1.0
        half = f.goal_width / 2.0 - ROBOT_RADIUS
        x = self.goal_x + inward * (ROBOT_RADIUS + 30.0)
        y = max(-half, min(half, by))
        heading = math.atan2(by - p.y, bx - p.x)
        near = playing and math.hypot(bx - p.x, by - p.y) < 400.0
        return self._go(p, x, y, heading, MAX_SPEED if playing else SLOW_SPEED, kick=near)

    def _keep_away(
        self,
        p: Pose,
        bx: float,
        by: float,
        i: int,
        n: int,
        to: tuple[float, float] | None = None,
    ) -> Move:
        if to is not None:  # away from the nearest point of the way ball -> target
            sx, sy = to[0] - bx, to[1] - by
            ll = sx * sx + sy * sy
            f = 0.0 if ll < 1e-9 else max(0.0, min(1.0, ((p.x - bx) * sx + (p.y - by) * sy) / ll))
            bx, by = bx + f * sx, by + f * sy
        dx, dy = p.x - bx, p.y - by
        d = math.hypot(dx, dy)
        if d >= KEEP_AWAY_MM:
            x, y = self._legal(p.x, p.y)
            if math.hypot(x - p.x, y - p.y) < 1.0:
                return self._go(p, p.x, p.y, p.theta, SLOW_SPEED)
        else:
            if d < 1.0:
                dx, dy, d = 1.0, 0.0, 1.0
            x, y = self._legal(
                bx + dx / d * (KEEP_AWAY_MM + 100.0), by + dy / d * (KEEP_AWAY_MM + 100.0)
            )
            if math.hypot(x - bx, y - by) < KEEP_AWAY_MM:  # clamped back near the ball
                x, y = self._spread(i, n)
        return self._go(p, x, y, math.atan2(by - p.y, bx - p.x), SLOW_SPEED)

    def _own_half(self, p: Pose, i: int, n: int) -> Move:
        x, y = self._spread(i, n)
        return self._go(p, x, y, math.atan2(-y, -x), SLOW_SPEED)

    def _spread(self, i: int, n: int) -> tuple[float, float]:
        """A spot in the own half, outside the centre circle, one per field robot."""
        side = 1.0 if self.goal_x > 0 else -1.0
        span = self.field.width - 1500.0
        y = (i - (n - 1) / 2.0) * span / max(1, n)
        return (side * 1500.0, y)

    def _approach(self, p: Pose, bx: float, by: float, *, kick: bool) -> Move:
        gx, gy = self.target_x, 0.0
        ux, uy = gx - bx, gy - by
        norm = math.hypot(ux, uy) or 1.0
        ux, uy = ux / norm, uy / norm
        rx, ry = p.x - bx, p.y - by
        dist = math.hypot(rx, ry)
        behind = -(rx * ux + ry * uy)  # > 0: on the far side of the ball from the target
        heading = math.atan2(uy, ux)
        aligned = dist > 1.0 and behind / dist >= ALIGN_COS
        if aligned and dist < 400.0:
            if not kick:  # wait behind the ball
                x, y = bx - ux * (BEHIND_MM + 60.0), by - uy * (BEHIND_MM + 60.0)
                return self._go(p, x, y, heading, SLOW_SPEED)
            x, y = bx + ux * 60.0, by + uy * 60.0  # through the ball
            return self._go(p, *self._legal(x, y), heading, 1.0, kick=True)
        if behind < 0.0 and dist < 600.0:  # on the wrong side: round the ball
            side = 1.0 if (rx * -uy + ry * ux) >= 0.0 else -1.0
            x = bx - ux * 300.0 + side * -uy * 400.0
            y = by - uy * 300.0 + side * ux * 400.0
        else:
            x, y = bx - ux * (BEHIND_MM + 100.0), by - uy * (BEHIND_MM + 100.0)
        return self._go(p, *self._legal(x, y), heading, MAX_SPEED)

    # -- helpers -----------------------------------------------------------------------------

    def _legal(self, x: float, y: float) -> tuple[float, float]:
        """Out of both defense areas (plus a margin) and inside the field."""
        f = self.field
        x = max(-f.half_length + 100.0, min(f.half_length - 100.0, x))
        y = max(-f.half_width + 100.0, min(f.half_width - 100.0, y))
        half = f.penalty_width / 2.0 + AREA_MARGIN_MM
        depth = f.penalty_depth + AREA_MARGIN_MM
        if abs(y) < half and abs(x) > f.half_length - depth:
            sign = 1.0 if x > 0 else -1.0
            to_front = abs(x) - (f.half_length - depth)
            to_side = half - abs(y)
            if to_front <= to_side:
                x = sign * (f.half_length - depth)
            else:
                y = math.copysign(half, y if y != 0.0 else 1.0)
        return x, y

    def _go(
        self,
        p: Pose,
        x: float,
        y: float,
        heading: float,
        vmax: float,
        *,
        kick: bool = False,
    ) -> Move:
        dx, dy = (x - p.x) * 1e-3, (y - p.y) * 1e-3
        d = math.hypot(dx, dy)
        speed = min(vmax, GAIN * d)
        vx, vy = (dx / d * speed, dy / d * speed) if d > 1e-6 else (0.0, 0.0)
        err = math.remainder(heading - p.theta, math.tau)
        w = max(-MAX_TURN, min(MAX_TURN, TURN_GAIN * err))
        return Move(p.id, "global", (vx, vy, w), kick_speed=KICK_SPEED if kick else 0.0)


def _nearest(robots: Sequence[Pose], x: float, y: float) -> Pose | None:
    return min(robots, key=lambda p: math.hypot(p.x - x, p.y - y), default=None)
