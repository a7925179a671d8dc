"""The simulated ball (pure; plain floats, one numpy distance test per step).

Frame and units as in ``physics``: mm, m/s, s; ``z`` is the height of the ball's lowest point
above the carpet (0 when it lies or rolls).

- On the ground the ball has a velocity ``v`` and a rolling velocity ``u`` (its spin times its
  radius). While they differ it slides: friction decelerates ``v`` at ``sim.ball_slide_decel``
  along the slip and spins ``u`` up until both meet, which from rest is at
  ``sim.ball_roll_switch`` times the kick speed (SSL_BallModelStraightTwoPhase). Then it rolls,
  decelerating at ``sim.ball_decel``. A bounce changes ``v`` but not the spin, so a rolling ball
  slides again after it.
- In the air (a chip) it flies a ballistic arc under gravity; each landing keeps
  ``chip_damping_z`` of the vertical and ``chip_damping_xy_first`` (first hop) or
  ``chip_damping_xy`` of the horizontal speed, and it rolls on once a hop is lower than about a
  millimetre.
- It bounces off robots (their real footprint, see ``bodies.Footprint``: the arc with
  ``ball_restitution``, the mouth with ``ball_mouth_restitution``, or
  ``ball_dribbler_restitution`` while the dribbler turns), the goal frames (side and back walls
  ``goal_wall_mm`` thick, ``goal_height_mm`` high) and the boundary walls. A ball whose bottom
  is above ``robot_height_mm`` (goal: ``goal_height_mm``) passes over. It is moved in sub-steps
  of at most ``MAX_TRAVEL_MM``, so it never passes through a robot or a wall at any speed.
- At a robot's mouth (within ``MOUTH_REACH_MM`` of the chord, at most ``MOUTH_MAX_LIFT_MM`` off
  the ground): an armed kicker (the robot's ``kick`` > 0, recharged) kicks it along the heading
  at the kick speed (a chip at ``chip_angle`` above the ground, the speed along that direction)
  plus ``kick_velocity_share`` of the robot's velocity, then needs ``kicker_recharge_s``; a
  turning dribbler catches a ball that arrives slower than ``CATCH_SPEED`` and holds it against
  the mouth, moving with it, until the dribbler stops, the kicker kicks, the robot turns faster
  than ``dribbler_max_turn`` or accelerates away from the ball (backward or sideways) harder
  than ``dribbler_max_accel``, or another robot or a wall touches the ball; it then leaves with
  the velocity of the mouth. A robot that had the ball taken from it cannot catch it back for
  ``REGRIP_S`` (nor take it from the new holder meanwhile).
- Every touch is remembered (:attr:`Ball.last_touch`). A ball entirely over a goal line between
  the posts and entirely below the goal height is a goal for the team that does not defend that
  goal; entirely over a touch line or a goal line otherwise, it is out. Each is one
  :class:`BallEvent`; the next needs the ball back inside the field lines (or a teleport).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from ..field import FieldGeometry
from ..settings import SimSettings, TeamColor
from ..units import s_to_ns
from .bodies import ABSENT, BALL_RADIUS, Footprint, robot_of

FloatArray = npt.NDArray[np.float64]

GRAVITY = 9.81  # m/s^2
MAX_TRAVEL_MM = 10.0  # longest move of the ball in one sub-step
MAX_SUBSTEPS = 1000
MOUTH_REACH_MM = 3.0  # the ball touches the mouth when it is this close to the chord
MOUTH_MAX_LIFT_MM = 20.0  # the kicker and the dribbler reach a ball this far off the ground
CATCH_SPEED = 0.5  # m/s: a dribbler catches a ball slower than this relative to the mouth
REGRIP_S = 0.2  # a robot that had the ball taken from it cannot catch it again for this long
MIN_HOP_SPEED = 0.15  # m/s: a landing whose rebound is slower ends the hops (a 1 mm hop)
SLOW = 1e-9  # m/s: below this a slip or a speed is zero


class Bodies(Protocol):
    """What the ball needs of the robots (``physics.World`` has it), indexed by slot."""

    kind: npt.NDArray[np.int8]
    pos: FloatArray  # mm
    theta: FloatArray
    vel: FloatArray  # m/s
    prev_vel: FloatArray  # at the start of the current step
    omega: FloatArray
    kick: FloatArray  # kick speed armed (m/s, 0: none)
    chip: npt.NDArray[np.bool_]  # the armed kick is a chip
    chip_angle: FloatArray  # rad above the ground
    dribbler: FloatArray  # 0..1
    kick_ready_ns: npt.NDArray[np.int64]  # the kicker is charged from this time on


BallEventKind = Literal["goal", "out"]
Line = Literal["goal_line", "touch_line"]
LineSide = Literal["positive", "negative"]


@dataclass(frozen=True, slots=True)
class BallEvent:
    """The ball left the field: a goal or an out. ``line`` is the line it crossed, ``side``
    the sign of that line's coordinate (x for a goal line, y for a touch line), ``team`` the
    team that scored (a goal; None for an out), ``x, y, z`` where the ball was when it was
    judged (mm), ``last_touch`` the robot that touched it last (None: nobody since it was
    placed)."""

    kind: BallEventKind
    t_ns: int
    line: Line
    side: LineSide
    team: TeamColor | None
    x: float
    y: float
    z: float
    last_touch: tuple[TeamColor, int] | None


@dataclass(frozen=True, slots=True)
class BallState:
    """The ball's ground truth (mm, m/s); ``holder`` the robot whose dribbler holds it."""

    x: float
    y: float
    z: float
    vx: float
    vy: float
    vz: float
    holder: tuple[TeamColor, int] | None


Box = tuple[float, float, float, float]  # x_min, x_max, y_min, y_max


def goal_frames(field: FieldGeometry, wall: float) -> tuple[Box, ...]:
    """The side and back walls of both goals, behind the goal lines (mm)."""
    x0 = field.half_length
    depth = field.goal_depth
    half = field.goal_width / 2.0
    boxes: list[Box] = []
    for sign in (1.0, -1.0):
        near, far = sign * x0, sign * (x0 + depth + wall)
        back = sign * (x0 + depth)
        lo, hi = min(near, far), max(near, far)
        boxes.append((lo, hi, half, half + wall))
        boxes.append((lo, hi, -half - wall, -half))
        boxes.append((min(back, far), max(back, far), -half - wall, half + wall))
    return tuple(boxes)


class Ball:
    """The ball's state and its step; ``events`` collects goals and outs until drained."""

    def __init__(
        self,
        sim: SimSettings,
        field: FieldGeometry,
        footprint: Footprint,
        defenders: Mapping[LineSide, TeamColor],
    ) -> None:
        self.footprint = footprint
        self.field = field
        self.defenders = dict(defenders)
        self.roll_decel = sim.ball_decel
        self.slide_decel = sim.ball_slide_decel
        k = sim.ball_roll_switch
        self.slide_time = (1.0 - k) / sim.ball_slide_decel if sim.ball_slide_decel > 0 else 0.0
        self.spin_gain = k / (1.0 - k)
        self.e_body = sim.ball_restitution
        self.e_mouth = sim.ball_mouth_restitution
        self.e_dribbler = sim.ball_dribbler_restitution
        self.damp_xy_first = sim.chip_damping_xy_first
        self.damp_xy = sim.chip_damping_xy
        self.damp_z = sim.chip_damping_z
        self.robot_height = sim.robot_height_mm
        self.goal_height = sim.goal_height_mm
        self.share = sim.kick_velocity_share
        self.recharge_ns = s_to_ns(sim.kicker_recharge_s)
        self.max_pull = sim.dribbler_max_accel
        self.max_turn = sim.dribbler_max_turn
        self.regrip_ns = s_to_ns(REGRIP_S)
        self.reach = footprint.radius + BALL_RADIUS + MOUTH_REACH_MM
        self.frames = goal_frames(field, sim.goal_wall_mm)
        self.frames_from_x = field.half_length - BALL_RADIUS
        self.goal_box_x = field.half_length + field.goal_depth + sim.goal_wall_mm
        area = field.outer_area()
        self.bounds = (area.x_min, area.x_max, area.y_min, area.y_max)
        self.present = False
        self.x = self.y = self.z = 0.0
        self.vx = self.vy = self.vz = 0.0
        self.ux = self.uy = 0.0
        self.holder = -1
        self.hold_l = 0.0
        self.hops = 0
        self.kicks = 0
        self.last_touch_slot = -1
        self.last_touch_ns = 0
        self.events: list[BallEvent] = []
        self._judged = False
        self._z_before = 0.0
        self._dt = 0.0
        self._regrip_slot = -1
        self._regrip_until_ns = 0

    # -- state -----------------------------------------------------------------------------

    def place(
        self,
        x: float,
        y: float,
        z: float = 0.0,
        vx: float = 0.0,
        vy: float = 0.0,
        vz: float = 0.0,
        roll: bool = False,
    ) -> None:
        """Put the ball somewhere (a teleport): without ``roll`` it has no spin, so a moving
        ball slides first. Forgets the holder, the last touch and a judged excursion."""
        self.present = True
        self.x, self.y, self.z = x, y, max(0.0, z)
        self.vx, self.vy, self.vz = vx, vy, vz if self.z > 0.0 or vz > 0.0 else 0.0
        self.ux, self.uy = (vx, vy) if roll else (0.0, 0.0)
        self.holder = -1
        self.hops = 0
        self.last_touch_slot = -1
        self._judged = False
        self._regrip_slot = -1

    def release(self, slot: int) -> None:
        """The robot in ``slot`` lets go (it left the field)."""
        if self.holder == slot:
            self.holder = -1

    @property
    def last_touch(self) -> tuple[TeamColor, int] | None:
        return None if self.last_touch_slot < 0 else robot_of(self.last_touch_slot)

    def state(self) -> BallState:
        holder = None if self.holder < 0 else robot_of(self.holder)
        return BallState(self.x, self.y, self.z, self.vx, self.vy, self.vz, holder)

    def _touch(self, slot: int, t_ns: int) -> None:
        self.last_touch_slot = slot
        self.last_touch_ns = t_ns

    # -- step ------------------------------------------------------------------------------

    def step(self, dt_s: float, t_ns: int, idx: npt.NDArray[np.intp], b: Bodies) -> None:
        """Advance by ``dt_s`` (the robots have already moved to the end of the step)."""
        if not self.present:
            return
        self._dt = dt_s
        pts = b.pos[idx]
        if self.holder >= 0:
            self._hold(t_ns, idx, pts, b)
        remaining = dt_s
        subs = 0
        while remaining > 0.0 and self.holder < 0:
            speed = math.sqrt(self.vx * self.vx + self.vy * self.vy + self.vz * self.vz)
            travel = speed * remaining * 1000.0
            h = remaining
            if travel > MAX_TRAVEL_MM and subs < MAX_SUBSTEPS:
                h = MAX_TRAVEL_MM / (speed * 1000.0)
            remaining = remaining - h if h < remaining else 0.0
            subs += 1
            self._z_before = self.z
            self._move(h)
            if len(idx):
                self._robots(t_ns, idx, pts, b)
            if self.holder < 0:
                self._frames()
        self._judge(t_ns)

    def _move(self, h: float) -> None:
        ms = 1000.0 * h
        if self.z > 0.0 or self.vz > 0.0:  # in the air
            vz0 = self.vz
            self.vz -= GRAVITY * h
            self.z += 0.5 * (vz0 + self.vz) * ms
            self.x += self.vx * ms
            self.y += self.vy * ms
            if self.z <= 0.0:
                self._land()
            return
        vx, vy = self.vx, self.vy
        left = h
        sx, sy = vx - self.ux, vy - self.uy
        slip = math.hypot(sx, sy)
        if slip > SLOW:
            t_slide = min(h, slip * self.slide_time)
            dv = 0.0
            if t_slide > 0.0:
                dv = self.slide_decel * t_slide / slip
                nvx, nvy = vx - dv * sx, vy - dv * sy
                self.x += 0.5 * (vx + nvx) * 1000.0 * t_slide
                self.y += 0.5 * (vy + nvy) * 1000.0 * t_slide
                vx, vy = nvx, nvy
                left = h - t_slide
            if t_slide < h or t_slide >= slip * self.slide_time:
                self.ux, self.uy = vx, vy  # the slip is gone: it rolls
            else:
                gain = dv * self.spin_gain
                self.ux += gain * sx
                self.uy += gain * sy
        if left > 0.0:
            speed = math.hypot(vx, vy)
            if speed > SLOW:
                new = speed - self.roll_decel * left
                if new <= 0.0:  # stops within the step
                    run = speed / self.roll_decel
                    self.x += 0.5 * vx * 1000.0 * run
                    self.y += 0.5 * vy * 1000.0 * run
                    vx = vy = 0.0
                else:
                    f = new / speed
                    self.x += 0.5 * (1.0 + f) * vx * 1000.0 * left
                    self.y += 0.5 * (1.0 + f) * vy * 1000.0 * left
                    vx, vy = vx * f, vy * f
            else:
                vx = vy = 0.0
            self.ux, self.uy = vx, vy
        self.vx, self.vy = vx, vy

    def _land(self) -> None:
        self.z = 0.0
        damp = self.damp_xy_first if self.hops == 0 else self.damp_xy
        self.hops += 1
        self.vx *= damp
        self.vy *= damp
        up = -self.vz * self.damp_z
        self.vz = up if up >= MIN_HOP_SPEED else 0.0
        self.ux, self.uy = self.vx, self.vy  # it lands rolling

    # -- robots ----------------------------------------------------------------------------

    def _robots(self, t_ns: int, idx: npt.NDArray[np.intp], pts: FloatArray, b: Bodies) -> None:
        if self.z >= self.robot_height:
            return
        dx = pts[:, 0] - self.x
        dy = pts[:, 1] - self.y
        near = np.flatnonzero(dx * dx + dy * dy < self.reach * self.reach)
        for k in near:
            self._robot(int(idx[k]), t_ns, b)
            if self.holder >= 0:
                return

    def _robot(self, slot: int, t_ns: int, b: Bodies) -> None:
        th = float(b.theta[slot])
        c, s = math.cos(th), math.sin(th)
        px, py = float(b.pos[slot, 0]), float(b.pos[slot, 1])
        rx, ry = self.x - px, self.y - py
        con = self.footprint.contact(c * rx + s * ry, -s * rx + c * ry)
        gap = con.distance - BALL_RADIUS
        at_mouth = con.mouth and gap < MOUTH_REACH_MM and self.z <= MOUTH_MAX_LIFT_MM
        if gap >= 0.0 and not at_mouth:
            return
        if gap < 0.0 and self._z_before >= self.robot_height:  # came down on its top
            self.z = self.robot_height
            self.vz = max(abs(self.vz) * self.damp_z, MIN_HOP_SPEED)
            self._touch(slot, t_ns)
            return
        nx, ny = c * con.nf - s * con.nl, s * con.nf + c * con.nl
        cx, cy = c * con.cf - s * con.cl, s * con.cf + c * con.cl
        om = float(b.omega[slot])
        pvx = float(b.vel[slot, 0]) - om * cy * 1e-3
        pvy = float(b.vel[slot, 1]) + om * cx * 1e-3
        if gap < 0.0:
            self.x -= nx * gap
            self.y -= ny * gap
            self._touch(slot, t_ns)
        rel = (self.vx - pvx) * nx + (self.vy - pvy) * ny
        if at_mouth and self._mouth(slot, t_ns, b, nx, ny, pvx, pvy, rel, con.cl):
            return
        if rel < 0.0:
            e = self.e_body
            if con.mouth:
                e = self.e_dribbler if b.dribbler[slot] > 0.0 else self.e_mouth
            self.vx -= (1.0 + e) * rel * nx
            self.vy -= (1.0 + e) * rel * ny
            self._touch(slot, t_ns)  # a bounce off the mouth before any overlap is a touch too

    def _mouth(
        self,
        slot: int,
        t_ns: int,
        b: Bodies,
        nx: float,
        ny: float,
        pvx: float,
        pvy: float,
        rel: float,
        lateral: float,
    ) -> bool:
        """The ball touches the mouth: kick, or bounce off the dribbler and perhaps be caught.
        True when it was handled here."""
        if b.kick[slot] > 0.0 and t_ns >= b.kick_ready_ns[slot]:
            self._kick(slot, t_ns, b)
            return True
        if b.dribbler[slot] <= 0.0:
            return False
        if rel < 0.0:
            self.vx -= (1.0 + self.e_dribbler) * rel * nx
            self.vy -= (1.0 + self.e_dribbler) * rel * ny
        regrip = slot == self._regrip_slot and t_ns < self._regrip_until_ns
        slow = math.hypot(self.vx - pvx, self.vy - pvy) <= CATCH_SPEED
        if slow and not regrip and self._can_hold(slot, b):
            self.holder = slot
            self.hold_l = lateral
            self._touch(slot, t_ns)
            self._follow(slot, b)
        return True

    def _kick(self, slot: int, t_ns: int, b: Bodies) -> None:
        th = float(b.theta[slot])
        speed = float(b.kick[slot])
        horizontal, up = speed, 0.0
        if b.chip[slot]:
            angle = float(b.chip_angle[slot])
            horizontal, up = speed * math.cos(angle), speed * math.sin(angle)
        self.vx = horizontal * math.cos(th) + self.share * float(b.vel[slot, 0])
        self.vy = horizontal * math.sin(th) + self.share * float(b.vel[slot, 1])
        self.vz = up
        self.ux = self.uy = 0.0
        self.hops = 0
        self.holder = -1
        self.kicks += 1
        b.kick_ready_ns[slot] = t_ns + self.recharge_ns
        self._touch(slot, t_ns)

    def _can_hold(self, slot: int, b: Bodies) -> bool:
        if abs(float(b.omega[slot])) > self.max_turn * (1.0 + 1e-9):
            return False
        if self._dt <= 0.0:
            return True
        ax = (float(b.vel[slot, 0]) - float(b.prev_vel[slot, 0])) / self._dt
        ay = (float(b.vel[slot, 1]) - float(b.prev_vel[slot, 1])) / self._dt
        th = float(b.theta[slot])
        c, s = math.cos(th), math.sin(th)
        forward, left = c * ax + s * ay, -s * ax + c * ay
        pull = math.hypot(min(forward, 0.0), left)  # pushing the ball forward holds it
        return pull <= self.max_pull * (1.0 + 1e-9)

    def _follow(self, slot: int, b: Bodies) -> None:
        """Put the held ball against the mouth, moving with it (rolling, on the ground)."""
        th = float(b.theta[slot])
        c, s = math.cos(th), math.sin(th)
        f, l = self.footprint.mouth_depth + BALL_RADIUS, self.hold_l  # noqa: E741
        ox, oy = c * f - s * l, s * f + c * l
        om = float(b.omega[slot])
        self.x = float(b.pos[slot, 0]) + ox
        self.y = float(b.pos[slot, 1]) + oy
        self.z = self.vz = 0.0
        self.vx = float(b.vel[slot, 0]) - om * oy * 1e-3
        self.vy = float(b.vel[slot, 1]) + om * ox * 1e-3
        self.ux, self.uy = self.vx, self.vy

    def _hold(self, t_ns: int, idx: npt.NDArray[np.intp], pts: FloatArray, b: Bodies) -> None:
        slot = self.holder
        if b.kind[slot] == ABSENT or b.dribbler[slot] <= 0.0 or not self._can_hold(slot, b):
            self.holder = -1  # released with the mouth's velocity of the last step
            return
        self._follow(slot, b)
        self._touch(slot, t_ns)
        if b.kick[slot] > 0.0 and t_ns >= b.kick_ready_ns[slot]:
            self._kick(slot, t_ns, b)
            return
        dx = pts[:, 0] - self.x
        dy = pts[:, 1] - self.y
        near = np.flatnonzero(dx * dx + dy * dy < self.reach * self.reach)
        for k in near:
            other = int(idx[k])
            if other == slot or (other == self._regrip_slot and t_ns < self._regrip_until_ns):
                continue
            th = float(b.theta[other])
            c, s = math.cos(th), math.sin(th)
            rx, ry = self.x - float(b.pos[other, 0]), self.y - float(b.pos[other, 1])
            if self.footprint.contact(c * rx + s * ry, -s * rx + c * ry).distance < BALL_RADIUS:
                self.holder = -1  # another robot takes it: the free ball meets it below
                self._regrip_slot = slot
                self._regrip_until_ns = t_ns + self.regrip_ns
                return
        if self._frames():
            self.holder = -1  # a wall or a goal frame in the way

    # -- walls -----------------------------------------------------------------------------

    def _frames(self) -> bool:
        """Bounce off the goal frames and the boundary walls; True when it touched one."""
        r = BALL_RADIUS
        e = self.e_body
        touched = False
        if self.z < self.goal_height and abs(self.x) > self.frames_from_x:
            for x0, x1, y0, y1 in self.frames:
                cx = min(max(self.x, x0), x1)
                cy = min(max(self.y, y0), y1)
                dx, dy = self.x - cx, self.y - cy
                d2 = dx * dx + dy * dy
                if d2 >= r * r:
                    continue
                d = math.sqrt(d2)
                if d > 1e-9:
                    nx, ny = dx / d, dy / d
                    push = r - d
                else:  # the centre inside the wall: out along the shallowest side
                    depth, nx, ny = min(
                        (self.x - x0, -1.0, 0.0),
                        (x1 - self.x, 1.0, 0.0),
                        (self.y - y0, 0.0, -1.0),
                        (y1 - self.y, 0.0, 1.0),
                    )
                    push = depth + r
                self.x += nx * push
                self.y += ny * push
                rel = self.vx * nx + self.vy * ny
                if rel < 0.0:
                    self.vx -= (1.0 + e) * rel * nx
                    self.vy -= (1.0 + e) * rel * ny
                touched = True
        x0, x1, y0, y1 = self.bounds
        if self.x < x0 + r:
            self.x, self.vx, touched = x0 + r, abs(self.vx) * e, True
        elif self.x > x1 - r:
            self.x, self.vx, touched = x1 - r, -abs(self.vx) * e, True
        if self.y < y0 + r:
            self.y, self.vy, touched = y0 + r, abs(self.vy) * e, True
        elif self.y > y1 - r:
            self.y, self.vy, touched = y1 - r, -abs(self.vy) * e, True
        return touched

    # -- goals and outs --------------------------------------------------------------------

    def _judge(self, t_ns: int) -> None:
        r = BALL_RADIUS
        ax, ay = abs(self.x), abs(self.y)
        half_l, half_w = self.field.half_length, self.field.half_width
        if self._judged:
            if ax <= half_l and ay <= half_w:
                self._judged = False  # back inside the lines: the next excursion counts
            return
        over_goal = ax > half_l + r
        if not over_goal and ay <= half_w + r:
            return
        if over_goal and ay < self.field.goal_width / 2.0 and ax <= self.goal_box_x:
            if self.z + 2.0 * r > self.goal_height:
                return  # above the goal: decided when it comes down or flies on
            side: LineSide = "positive" if self.x > 0.0 else "negative"
            scorer: TeamColor = "yellow" if self.defenders[side] == "blue" else "blue"
            self._event("goal", t_ns, "goal_line", side, scorer)
        elif over_goal:
            self._event("out", t_ns, "goal_line", "positive" if self.x > 0.0 else "negative")
        else:
            self._event("out", t_ns, "touch_line", "positive" if self.y > 0.0 else "negative")

    def _event(
        self,
        kind: BallEventKind,
        t_ns: int,
        line: Line,
        side: LineSide,
        team: TeamColor | None = None,
    ) -> None:
        self._judged = True
        self.events.append(
            BallEvent(kind, t_ns, line, side, team, self.x, self.y, self.z, self.last_touch)
        )
