"""The robot's microcontrollers (the paper's dsPIC main board and its four motor drivers) as a
pure model: radio payload in, four PWM duty ratios out, every 20 ms.

Each control interval (``robot.control_period_ms``):

1. The encoders give the four motor speeds (``WheelController.measure``).
2. The target body velocity is the last valid command for this robot's id, clamped to
   ``robot.max_speed`` / ``robot.max_angular``; it is zero (brake) when the command's stop flag is
   set, when there has never been a command, or when the last one is older than the watchdog time
   (``sim.watchdog_ms``, 100 ms).
3. The setpoint moves toward the target by at most ``robot.max_accel`` (translation, as a vector)
   and ``robot.max_angular_accel`` per second; a brake sets it to zero at once, and the wheels then
   stop as fast as the duty limit and the traction allow.
4. Eq. 2 scales the translation when ``robot.compensation`` is on; Eq. 1 turns the setpoint into
   wheel speeds, the gear into motor speeds, and Eqs. 3-5 into duties. An acceleration
   feedforward (the setpoint's change times an inertia estimate, ``robot.feedforward``) is added
   to the PI torque, so the integral does not wind up along a ramp and the robot does not
   overshoot (or creep back after a brake) by more than about 2 %; the paper does not say
   whether its drivers had one.

The kicker and the dribbler (:meth:`Firmware.actuators`) follow the same command: its kick or chip
speed and its dribbler level while it is valid, nothing when the command is missing, older than
the watchdog time, or has the stop flag. The simulator reads them at every command and control
interval and hands them to its physics, which kicks when the ball touches the mouth.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..radio.payload import PayloadError, decode_frame
from ..radio.types import RobotCommand
from ..settings import RobotSettings
from ..units import ms_to_ns
from .compensation import compensate
from .kinematics import Kinematics, Wheels
from .motor import MotorParams, WheelController


@dataclass(slots=True)
class FirmwareCounters:
    frames: int = 0  # payloads decoded
    commands: int = 0  # commands for this robot accepted
    rejected: int = 0  # payloads refused by the decoder
    not_addressed: int = 0  # valid payloads without this robot's id
    watchdog_trips: int = 0  # times the watchdog started braking


class Firmware:
    """One robot's firmware. Times are integer ns on the simulator's clock."""

    def __init__(
        self,
        robot_id: int,
        robot: RobotSettings,
        watchdog_ms: float,
        kinematics: Kinematics | None = None,
    ) -> None:
        self.robot_id = robot_id
        self.settings = robot
        self.kinematics = kinematics or Kinematics.from_settings(robot)
        self.params = MotorParams.from_settings(robot)
        self.wheels = [WheelController(self.params) for _ in range(4)]
        self.watchdog_ns = ms_to_ns(watchdog_ms)
        self.period_s = robot.control_period_ms / 1000.0
        self.command: RobotCommand | None = None
        self.command_ns: int | None = None
        self.setpoint: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.braking = True
        self.reason = "no command"
        self.counters = FirmwareCounters()
        self.last_reject = ""
        # Acceleration feedforward: robot.feedforward quarters of the body's mass per motor.
        p = self.params
        share = robot.mass_kg / 4.0 * p.wheel_radius_m**2 + p.wheel_inertia
        self.ff_inertia = robot.feedforward * (p.rotor_inertia + share / p.gear**2)
        self._last_desired: list[float] | None = None

    # -- radio -----------------------------------------------------------------------------

    def on_payload(self, data: bytes, now_ns: int) -> bool:
        """A radio payload; True when it carried a command for this robot."""
        try:
            frame = decode_frame(data)
        except PayloadError as exc:
            self.counters.rejected += 1
            self.last_reject = exc.reason
            return False
        self.counters.frames += 1
        for cmd in frame.commands:
            if cmd.id == self.robot_id:
                self.on_command(cmd, now_ns)
                return True
        self.counters.not_addressed += 1
        return False

    def on_command(self, command: RobotCommand, now_ns: int) -> None:
        """A command addressed to this robot (also the simulation protocol's way in)."""
        values = (
            command.forward,
            command.left,
            command.angular,
            command.kick,
            command.chip,
            command.dribbler,
        )
        if not all(math.isfinite(v) for v in values):
            self.counters.rejected += 1
            self.last_reject = "not_finite"
            return
        self.counters.commands += 1
        self.command = command
        self.command_ns = now_ns

    # -- control ---------------------------------------------------------------------------

    def target(self, now_ns: int) -> tuple[float, float, float] | None:
        """The body velocity to go to, or None to brake (and why, in ``self.reason``)."""
        cmd = self.command
        if cmd is None or self.command_ns is None:
            self.reason = "no command"
            return None
        if now_ns - self.command_ns > self.watchdog_ns:
            if self.reason != "watchdog":
                self.counters.watchdog_trips += 1
            self.reason = "watchdog"
            return None
        if cmd.stop:
            self.reason = "stop flag"
            return None
        self.reason = ""
        s = self.settings
        fwd, left = cmd.forward, cmd.left
        speed = math.hypot(fwd, left)
        if speed > s.max_speed:
            fwd, left = fwd * s.max_speed / speed, left * s.max_speed / speed
        ang = max(-s.max_angular, min(s.max_angular, cmd.angular))
        return fwd, left, ang

    def actuators(self, now_ns: int) -> tuple[float, bool, float]:
        """Kicker and dribbler now: the kick speed (m/s, 0: none), whether it is a chip, the
        dribbler level 0..1. All off without a valid command (none, watchdog, stop flag)."""
        cmd = self.command
        if cmd is None or self.command_ns is None or cmd.stop:
            return 0.0, False, 0.0
        if now_ns - self.command_ns > self.watchdog_ns:
            return 0.0, False, 0.0
        dribbler = min(max(cmd.dribbler, 0.0), 1.0)
        if cmd.chip > 0.0:
            return cmd.chip, True, dribbler
        return max(cmd.kick, 0.0), False, dribbler

    def _ramp(self, target: tuple[float, float, float], accel: float) -> tuple[float, float, float]:
        s = self.settings
        fwd, left, ang = self.setpoint
        dx, dy = target[0] - fwd, target[1] - left
        if accel > 0.0:
            step = accel * self.period_s
            dist = math.hypot(dx, dy)
            if dist > step:
                dx, dy = dx * step / dist, dy * step / dist
        da = target[2] - ang
        if s.max_angular_accel > 0.0:
            step_a = s.max_angular_accel * self.period_s
            da = max(-step_a, min(step_a, da))
        return fwd + dx, left + dy, ang + da

    def control(self, now_ns: int, encoder_counts: Sequence[int]) -> Wheels:
        """One control interval: encoder counts of the four motors in, four duties out."""
        omegas = [w.measure(c) for w, c in zip(self.wheels, encoder_counts, strict=True)]
        target = self.target(now_ns)
        self.braking = target is None
        if target is None:
            b = self.settings.brake_decel
            target = (0.0, 0.0, 0.0)
            self.setpoint = target if b <= 0.0 else self._ramp(target, b)
        else:
            self.setpoint = self._ramp(target, self.settings.max_accel)
        fwd, left, ang = self.setpoint
        if self.settings.compensation:
            fwd, left = compensate(fwd, left, self.settings.compensation_coeffs)
        surface = self.kinematics.wheel_speeds(fwd, left, ang)
        desired = [self.params.motor_speed(v) for v in surface]
        ff = [0.0] * 4
        if self._last_desired is not None and self.ff_inertia > 0.0:
            ff = [
                self.ff_inertia * (d - last) / self.period_s
                for d, last in zip(desired, self._last_desired, strict=True)
            ]
        self._last_desired = desired
        duties = [
            w.update(d, om, f) for w, d, om, f in zip(self.wheels, desired, omegas, ff, strict=True)
        ]
        return (duties[0], duties[1], duties[2], duties[3])

    def wheel_targets(self) -> Wheels:
        """The wheel surface speeds (m/s) the current setpoint asks for (before Eq. 2)."""
        return self.kinematics.wheel_speeds(*self.setpoint)
