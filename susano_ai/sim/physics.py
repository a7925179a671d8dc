"""The simulated world: up to 16 + 16 robots and a ball, stepped in fixed time steps (pure, numpy).

Frame and units: SSL-Vision's field frame (mm, origin at the centre), velocities m/s (numerically
mm/ms), angles rad, time steps in s, times in integer ns.

Robots are 90 mm discs. Each has one of three motion models:

- ``MOTOR`` (the own team): the paper's robot. Four DC motors (``susano_ai.robot.motor``) driven by
  duty ratios that the firmware sets; each wheel has its own surface speed ``u`` (the rotor and
  wheel inertia seen at the surface) and pushes the body along its rolling direction with a
  traction force that grows with the slip between the wheel's surface and the ground (regularised
  Coulomb friction: linear up to ``sim.slip_speed``, then saturated at the wheel's share of the
  friction limit, mass * ``sim.friction_accel`` / 4). The body's forces are the wheel forces
  through the kinematics transpose (Eq. 1's matrix), its linear acceleration is capped at
  ``sim.friction_accel``. With ordinary commands the wheels roll without noticeable slip (the wheel
  speeds follow the body); with a large torque step or a slippery field they spin or lock.
  The stiff wheel-ground contact is integrated in sub-steps short enough for explicit Euler to
  stay stable and free of oscillation (about 1.3 ms with the default settings, so usually one).
- ``KINEMATIC`` (robots driven through the simulation protocol): the velocity moves toward the
  commanded one within ``sim.kinematic_accel``.
- ``SCRIPTED`` (static or scripted opponents): the pose is set from outside every step; they are
  immovable in collisions.

Collisions between robots are resolved (pushed apart, the approaching normal velocity removed;
scripted robots do not move) and recorded as :class:`Contact` when a pair starts overlapping
(centres closer than 180 mm). Every robot has a kicker and a dribbler at its flat mouth (armed
through ``kick``, ``chip``, ``chip_angle``, ``dribbler``; the core sets them from the firmware
or the simulation protocol). The ball (``ball.Ball``) slides, rolls, flies, bounces off the
robots' real footprint, the goal frames and the walls, and reports goals and outs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..field import FieldGeometry
from ..robot.kinematics import Kinematics
from ..robot.motor import FRICTION_SPEED, MotorParams
from ..settings import RobotSettings, Side, SimSettings, TeamColor
from ..units import s_to_ns
from .ball import Ball, BallEvent, BallState, LineSide
from .bodies import (
    ABSENT,
    BALL_RADIUS,
    KINEMATIC,
    MOTOR,
    ROBOT_RADIUS,
    SCRIPTED,
    SLOTS_PER_TEAM,
    Footprint,
    robot_of,
    slot_of,
)

FloatArray = npt.NDArray[np.float64]

__all__ = [
    "ABSENT",
    "BALL_RADIUS",
    "KINEMATIC",
    "MOTOR",
    "ROBOT_RADIUS",
    "SCRIPTED",
    "SLOTS_PER_TEAM",
    "Ball",
    "BallEvent",
    "BallState",
    "Contact",
    "Pose",
    "World",
    "robot_of",
    "slot_of",
]


@dataclass(frozen=True, slots=True)
class Contact:
    """Two robots started touching: centres closer than 180 mm. ``speed`` is the approach speed
    along the line between the centres just before the contact was resolved (m/s)."""

    t_ns: int
    a: tuple[TeamColor, int]
    b: tuple[TeamColor, int]
    speed: float
    distance_mm: float
    # Each robot's speed just before the contact (m/s): the referee's "faster robot".
    speed_a: float = 0.0
    speed_b: float = 0.0


@dataclass(frozen=True, slots=True)
class Pose:
    """A robot's ground truth (vision frame; mm, rad, m/s, rad/s)."""

    color: TeamColor
    id: int
    x: float
    y: float
    theta: float
    vx: float
    vy: float
    omega: float


class World:
    """The physical state, with :meth:`step` advancing it by ``dt_s``."""

    def __init__(
        self,
        robot: RobotSettings,
        sim: SimSettings,
        field: FieldGeometry,
        own_color: TeamColor,
        own_side: Side = "negative",
    ) -> None:
        n = 2 * SLOTS_PER_TEAM
        self.own_color = own_color
        self.own = slice(0, SLOTS_PER_TEAM) if own_color == "blue" else slice(SLOTS_PER_TEAM, n)
        self.kind = np.zeros(n, dtype=np.int8)
        self.pos: FloatArray = np.zeros((n, 2))
        self.theta: FloatArray = np.zeros(n)
        self.vel: FloatArray = np.zeros((n, 2))
        self.omega: FloatArray = np.zeros(n)
        # Motor robots: wheel surface speeds (m/s), duties, motor shaft angles (rad).
        self.u: FloatArray = np.zeros((n, 4))
        self.duty: FloatArray = np.zeros((n, 4))
        self.motor_angle: FloatArray = np.zeros((n, 4))
        # Kinematic robots: commanded velocity (vx, vy m/s, omega rad/s), in the robot's own
        # frame (forward, left) where ``kin_local`` is set, else in the vision frame.
        self.kin_cmd: FloatArray = np.zeros((n, 3))
        self.kin_local = np.zeros(n, dtype=np.bool_)
        self.prev_vel: FloatArray = np.zeros((n, 2))
        # Kicker and dribbler: the kick speed armed (m/s, 0: none), whether it is a chip and at
        # what angle (rad), the dribbler (0..1), and when the kicker is charged (ns).
        self.kick: FloatArray = np.zeros(n)
        self.chip = np.zeros(n, dtype=np.bool_)
        self.chip_angle: FloatArray = np.full(n, math.radians(sim.chip_angle_deg))
        self.dribbler: FloatArray = np.zeros(n)
        self.kick_ready_ns = np.zeros(n, dtype=np.int64)
        self.t_ns = 0
        self.contacts: list[Contact] = []
        self._touching: set[tuple[int, int]] = set()

        self.kin = Kinematics.from_settings(robot)
        self.params = MotorParams.from_settings(robot)
        self.jac: FloatArray = np.array(self.kin.rows, dtype=np.float64)  # (4, 3)
        self.mass = robot.mass_kg
        self.inertia = robot.inertia_kgm2
        self.mu = sim.friction_accel
        self.fmax = robot.mass_kg * sim.friction_accel / 4.0
        self.k_slip = self.fmax / sim.slip_speed
        self.wheel_mass = self.params.wheel_mass
        # Largest rate of the linear slip dynamics, k * (1/m_w + max eig(J M^-1 J^T)); a
        # sub-step of at most 1 / rate keeps explicit Euler monotone.
        m_inv = np.diag([1.0 / self.mass, 1.0 / self.mass, 1.0 / self.inertia])
        body = float(np.max(np.linalg.eigvalsh(self.jac @ m_inv @ self.jac.T)))
        self.max_substep_s = 1.0 / (self.k_slip * (1.0 / self.wheel_mass + body))
        self.kin_accel = sim.kinematic_accel
        self.kin_ang_accel = sim.kinematic_angular_accel
        area = field.outer_area()
        self.bounds = (area.x_min, area.x_max, area.y_min, area.y_max)
        self.footprint = Footprint.with_mouth(ROBOT_RADIUS, sim.mouth_angle_deg)
        other: TeamColor = "yellow" if own_color == "blue" else "blue"
        own_goal: LineSide = own_side
        far_goal: LineSide = "positive" if own_side == "negative" else "negative"
        self.ball = Ball(sim, field, self.footprint, {own_goal: own_color, far_goal: other})

    # -- setup -----------------------------------------------------------------------------

    def place(
        self,
        slot: int,
        kind: int,
        x: float,
        y: float,
        theta: float = 0.0,
        vx: float = 0.0,
        vy: float = 0.0,
        omega: float = 0.0,
    ) -> None:
        """Put a robot on the field (or move it: a teleport), at rest on its wheels."""
        self.kind[slot] = kind
        self.set_pose(slot, x, y, theta, vx, vy, omega)
        self.kin_cmd[slot] = (vx, vy, omega)
        self.kin_local[slot] = False

    def remove(self, slot: int) -> None:
        self.kind[slot] = ABSENT
        self.vel[slot] = 0.0
        self.omega[slot] = 0.0
        self.u[slot] = 0.0
        self.duty[slot] = 0.0
        self.arm(slot, 0.0, False, 0.0)
        self.ball.release(slot)
        self._touching = {p for p in self._touching if slot not in p}

    def set_pose(
        self,
        slot: int,
        x: float,
        y: float,
        theta: float,
        vx: float = 0.0,
        vy: float = 0.0,
        omega: float = 0.0,
    ) -> None:
        """Set a pose and velocity; a motor robot's wheels are set rolling with it (no slip)."""
        self.pos[slot] = (x, y)
        self.theta[slot] = math.remainder(theta, 2.0 * math.pi)
        self.vel[slot] = (vx, vy)
        self.omega[slot] = omega
        c, s = math.cos(theta), math.sin(theta)
        fwd, left = c * vx + s * vy, -s * vx + c * vy
        self.u[slot] = self.jac @ np.array([fwd, left, omega])

    def place_ball(
        self,
        x: float,
        y: float,
        vx: float = 0.0,
        vy: float = 0.0,
        *,
        z: float = 0.0,
        vz: float = 0.0,
        roll: bool = False,
    ) -> None:
        """Put the ball somewhere (mm, m/s; ``z`` above the ground). Without ``roll`` a moving
        ball has no spin yet and slides first."""
        self.ball.place(x, y, z, vx, vy, vz, roll)

    def arm(
        self, slot: int, kick: float, chip: bool, dribbler: float, chip_angle: float | None = None
    ) -> None:
        """What a robot's kicker and dribbler do from now on: ``kick`` m/s (0: no kick; a chip
        at ``chip_angle`` rad, default ``sim.chip_angle_deg``, when ``chip``), ``dribbler``
        0..1."""
        self.kick[slot] = kick
        self.chip[slot] = chip
        self.dribbler[slot] = dribbler
        if chip_angle is not None:
            self.chip_angle[slot] = chip_angle

    @property
    def ball_present(self) -> bool:
        return self.ball.present

    def ball_state(self) -> BallState | None:
        return self.ball.state() if self.ball.present else None

    def drain_events(self) -> list[BallEvent]:
        """The goals and outs since the last call, oldest first."""
        events = self.ball.events
        self.ball.events = []
        return events

    def present_slots(self) -> list[int]:
        return [int(i) for i in np.flatnonzero(self.kind != ABSENT)]

    def encoder_counts(self, slot: int, ppr: int) -> tuple[int, int, int, int]:
        a = np.floor(self.motor_angle[slot] * (ppr / (2.0 * math.pi)))
        return (int(a[0]), int(a[1]), int(a[2]), int(a[3]))

    def pose(self, slot: int) -> Pose:
        color, rid = robot_of(slot)
        return Pose(
            color=color,
            id=rid,
            x=float(self.pos[slot, 0]),
            y=float(self.pos[slot, 1]),
            theta=float(self.theta[slot]),
            vx=float(self.vel[slot, 0]),
            vy=float(self.vel[slot, 1]),
            omega=float(self.omega[slot]),
        )

    def poses(self) -> list[Pose]:
        return [self.pose(s) for s in self.present_slots()]

    def local_velocity(self, slot: int) -> tuple[float, float, float]:
        """A robot's velocity in its own frame: forward, left (m/s), omega (rad/s)."""
        c, s = math.cos(self.theta[slot]), math.sin(self.theta[slot])
        vx, vy = self.vel[slot]
        return (float(c * vx + s * vy), float(-s * vx + c * vy), float(self.omega[slot]))

    # -- stepping --------------------------------------------------------------------------

    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s``: motors and wheels, kinematic robots, positions, walls,
        collisions, ball."""
        present = self.kind != ABSENT
        own = self.own
        self.prev_vel[:] = self.vel
        if (self.kind[own] == MOTOR).any():
            n_sub = max(1, math.ceil(dt_s / self.max_substep_s - 1e-9))
            for _ in range(n_sub):
                self._motor_substep(dt_s / n_sub)
        kin = self.kind == KINEMATIC
        if kin.any():
            self._kinematic(kin, dt_s)
        moving = present & (self.kind != SCRIPTED)
        self.pos[moving] += self.vel[moving] * (1000.0 * dt_s)
        self.theta[moving] += self.omega[moving] * dt_s
        self.theta[moving] = (self.theta[moving] + math.pi) % (2.0 * math.pi) - math.pi
        self.t_ns += s_to_ns(dt_s)
        self._walls(moving)
        self._collide(present)
        if self.ball.present:
            self.ball.step(dt_s, self.t_ns, np.flatnonzero(present), self)

    def _motor_substep(self, h: float) -> None:
        own = self.own
        p = self.params
        theta = self.theta[own]
        c, s = np.cos(theta), np.sin(theta)
        vx, vy = self.vel[own, 0], self.vel[own, 1]
        om = self.omega[own]
        jac = self.jac
        body_wheels = np.stack((c * vx + s * vy, -s * vx + c * vy, om), axis=1) @ jac.T
        u = self.u[own]
        traction = np.clip(self.k_slip * (u - body_wheels), -self.fmax, self.fmax)
        # Motor torque at the shaft (see robot.motor.motor_torque), then force at the surface.
        omega_m = u * (p.gear / p.wheel_radius_m)
        current = (self.duty[own] * p.vcc - omega_m / p.kn) / p.r_ohm
        torque = (
            p.km * current
            - p.friction_nm * np.tanh(omega_m / FRICTION_SPEED)
            - p.viscous_nms * omega_m
        )
        drive = torque * (p.gear / p.wheel_radius_m)
        self.u[own] = u + h * (drive - traction) / self.wheel_mass
        self.motor_angle[own] += omega_m * h
        force = traction @ jac  # (n, 3): forward, left force (N), yaw torque (N m)
        ax = force[:, 0] / self.mass
        ay = force[:, 1] / self.mass
        acc = np.hypot(ax, ay)
        scale = np.where(acc > self.mu, self.mu / np.maximum(acc, 1e-12), 1.0)
        ax *= scale
        ay *= scale
        motor = self.kind[own] == MOTOR
        self.vel[own, 0] += np.where(motor, h * (c * ax - s * ay), 0.0)
        self.vel[own, 1] += np.where(motor, h * (s * ax + c * ay), 0.0)
        self.omega[own] += np.where(motor, h * force[:, 2] / self.inertia, 0.0)

    def _kinematic(self, kin: npt.NDArray[np.bool_], dt_s: float) -> None:
        cmd = self.kin_cmd[kin]
        c, s = np.cos(self.theta[kin]), np.sin(self.theta[kin])
        local = self.kin_local[kin]
        tx = np.where(local, c * cmd[:, 0] - s * cmd[:, 1], cmd[:, 0])
        ty = np.where(local, s * cmd[:, 0] + c * cmd[:, 1], cmd[:, 1])
        dv = np.stack((tx, ty), axis=1) - self.vel[kin]
        norm = np.hypot(dv[:, 0], dv[:, 1])
        lim = self.kin_accel * dt_s
        scale = np.where(norm > lim, lim / np.maximum(norm, 1e-12), 1.0)
        self.vel[kin] += dv * scale[:, None]
        dw = np.clip(self.kin_cmd[kin, 2] - self.omega[kin], -self.kin_ang_accel * dt_s, None)
        dw = np.minimum(dw, self.kin_ang_accel * dt_s)
        self.omega[kin] += dw

    def _walls(self, moving: npt.NDArray[np.bool_]) -> None:
        x0, x1, y0, y1 = self.bounds
        r = ROBOT_RADIUS
        for axis, lo, hi in ((0, x0 + r, x1 - r), (1, y0 + r, y1 - r)):
            col = self.pos[:, axis]
            low = moving & (col < lo)
            high = moving & (col > hi)
            if np.any(low) or np.any(high):
                col[low] = lo
                col[high] = hi
                v = self.vel[:, axis]
                v[low] = np.maximum(v[low], 0.0)
                v[high] = np.minimum(v[high], 0.0)

    def _collide(self, present: npt.NDArray[np.bool_]) -> None:
        idx = np.flatnonzero(present)
        if len(idx) < 2:
            self._touching.clear()
            return
        pts = self.pos[idx]
        diff = pts[None, :, :] - pts[:, None, :]
        dist2 = np.einsum("ijk,ijk->ij", diff, diff)
        lim = 2.0 * ROBOT_RADIUS
        near = np.triu(dist2 < (lim + 1.0) ** 2, 1)
        if not np.any(near) and not self._touching:
            return
        touching: set[tuple[int, int]] = set()
        for i, j in zip(*np.nonzero(near), strict=True):
            a, b = int(idx[i]), int(idx[j])
            d = math.sqrt(float(dist2[i, j]))
            pair = (a, b)
            if d >= lim:
                if pair in self._touching:
                    touching.add(pair)  # hysteresis: still in contact within 1 mm
                continue
            touching.add(pair)
            self._resolve(a, b, d, pair not in self._touching)
        self._touching = touching

    def _resolve(self, a: int, b: int, d: float, onset: bool) -> None:
        lim = 2.0 * ROBOT_RADIUS
        n = (self.pos[b] - self.pos[a]) / d if d > 1e-9 else np.array([1.0, 0.0])
        rel = float((self.vel[b] - self.vel[a]) @ n)  # < 0: approaching
        if onset:
            va = float(np.hypot(*self.vel[a]))
            vb = float(np.hypot(*self.vel[b]))
            c = Contact(self.t_ns, robot_of(a), robot_of(b), max(0.0, -rel), d, va, vb)
            self.contacts.append(c)
        mov_a = self.kind[a] != SCRIPTED
        mov_b = self.kind[b] != SCRIPTED
        overlap = lim - d
        if mov_a and mov_b:
            self.pos[a] -= n * (overlap / 2.0)
            self.pos[b] += n * (overlap / 2.0)
            if rel < 0.0:
                self.vel[a] += n * (rel / 2.0)
                self.vel[b] -= n * (rel / 2.0)
        elif mov_a:
            self.pos[a] -= n * overlap
            if rel < 0.0:
                self.vel[a] += n * rel
        elif mov_b:
            self.pos[b] += n * overlap
            if rel < 0.0:
                self.vel[b] -= n * rel
