"""Eqs. 3-5 of the paper: a velocity-form PI speed controller with a torque/duty converter, and the
DC motor it drives (a maxon EC 45 flat, see ``RobotSettings`` for the data-sheet source).

Units: motor angular speed omega in rad/s at the motor shaft, torque in N m, Kn in rad/s per V
(the data sheet's rpm/V times 2 pi / 60), Km in N m/A, R in ohm, Vcc in V.

Eq. 5, Duty = R / (Km Vcc) * (MT + Km / (Kn R) * omega), checked for units: Km / (Kn R) * omega
is (N m/A) * (V / (rad/s)) / ohm * (rad/s) = N m/A * A = N m, the torque that the back-EMF
omega / Kn would cancel; R / (Km Vcc) * torque = R i / Vcc is dimensionless. Expanded, the
converter asks for the voltage R * MT / Km + omega / Kn, so that the armature current is MT / Km and
the motor delivers exactly the torque MT the PI wants: the converter linearises the motor.

Eq. 4 as printed has MT(k) on both sides; it is the velocity form MT(k) = MT(k-1) + kp (e(k) -
e(k-1)) + ki e(k). When the duty saturates at +-1, MT(k) is replaced by the torque the saturated
duty gives at the measured speed, so the integral cannot wind up.

The measured speed omega(k) is what the 1440-pulse encoder on the motor shaft gives over one
20 ms interval: the pulse count difference times 2 pi / (1440 * 0.02 s), a quantum of 0.218 rad/s
at the motor (2.4 mm/s at the wheel's surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..settings import RobotSettings

FloatArray = npt.NDArray[np.float64]

# Speed below which the Coulomb friction torque is scaled down (tanh regularisation, rad/s).
FRICTION_SPEED = 1.0


@dataclass(frozen=True, slots=True)
class MotorParams:
    """One wheel drive, in SI units, derived from ``RobotSettings``."""

    r_ohm: float
    km: float  # N m / A
    kn: float  # rad/s / V
    vcc: float
    gear: float  # motor turns per wheel turn (80 / 35)
    wheel_radius_m: float
    rotor_inertia: float  # kg m^2
    wheel_inertia: float  # kg m^2
    friction_nm: float
    viscous_nms: float
    encoder_ppr: int
    period_s: float
    kp: float
    ki: float

    @staticmethod
    def from_settings(robot: RobotSettings) -> MotorParams:
        return MotorParams(
            r_ohm=robot.motor_r_ohm,
            km=robot.motor_km_nm_per_a,
            kn=robot.motor_kn_rpm_per_v * 2.0 * math.pi / 60.0,
            vcc=robot.battery_v,
            gear=robot.gear_wheel_teeth / robot.gear_motor_teeth,
            wheel_radius_m=robot.wheel_radius_mm / 1000.0,
            rotor_inertia=robot.rotor_inertia_gcm2 * 1e-7,
            wheel_inertia=robot.wheel_inertia_kgm2,
            friction_nm=robot.motor_friction_nm,
            viscous_nms=robot.motor_viscous_nms,
            encoder_ppr=robot.encoder_ppr,
            period_s=robot.control_period_ms / 1000.0,
            kp=robot.kp,
            ki=robot.ki,
        )

    @property
    def wheel_mass(self) -> float:
        """Rotor (through the gear) and wheel inertia seen at the wheel's surface (kg)."""
        j = self.rotor_inertia * self.gear**2 + self.wheel_inertia
        return j / self.wheel_radius_m**2

    def motor_speed(self, surface_speed: float) -> float:
        """Motor shaft speed (rad/s) for a wheel surface speed (m/s)."""
        return surface_speed / self.wheel_radius_m * self.gear


def motor_torque(duty: FloatArray, omega_m: FloatArray, p: MotorParams) -> FloatArray:
    """Shaft torque of the DC motor model (N m): armature current i = (Duty Vcc - omega / Kn) / R,
    torque Km i, minus friction (tanh-regularised Coulomb plus viscous). Inductance is ignored
    (L / R is about 0.5 ms, far below the 20 ms control interval)."""
    current = (duty * p.vcc - omega_m / p.kn) / p.r_ohm
    friction = p.friction_nm * np.tanh(omega_m / FRICTION_SPEED) + p.viscous_nms * omega_m
    out: FloatArray = p.km * current - friction
    return out


def converter_duty(mt: float, omega: float, p: MotorParams) -> float:
    """Eq. 5, not yet saturated."""
    return p.r_ohm / (p.km * p.vcc) * (mt + p.km / (p.kn * p.r_ohm) * omega)


def duty_torque(duty: float, omega: float, p: MotorParams) -> float:
    """The inverse of Eq. 5: the torque MT that ``duty`` delivers at ``omega``."""
    return duty * p.km * p.vcc / p.r_ohm - p.km / (p.kn * p.r_ohm) * omega


@dataclass(slots=True)
class WheelController:
    """One motor driver: encoder speed measurement, Eqs. 3-4 PI, Eq. 5 converter, duty clamp."""

    params: MotorParams
    mt: float = 0.0  # MT(k-1), N m
    error: float = 0.0  # omega_e(k-1), rad/s
    last_count: int | None = None
    omega: float = 0.0  # the last measured motor speed, rad/s
    duty: float = 0.0
    saturated: bool = False

    def measure(self, count: int) -> float:
        """omega(k) from the encoder pulse count (the first call only primes the counter)."""
        if self.last_count is None:
            self.last_count = count
            return self.omega
        p = self.params
        self.omega = (count - self.last_count) * 2.0 * math.pi / (p.encoder_ppr * p.period_s)
        self.last_count = count
        return self.omega

    def update(self, omega_desired: float, omega: float, feedforward: float = 0.0) -> float:
        """One 20 ms step: the duty ratio in [-1, 1] for the desired motor speed (rad/s).
        ``feedforward`` (N m) is added to the PI torque for this step only (acceleration
        feedforward: it keeps the integral from winding up while the setpoint ramps)."""
        p = self.params
        error = omega_desired - omega  # Eq. 3
        mt = self.mt + p.kp * (error - self.error) + p.ki * error  # Eq. 4, velocity form
        duty = converter_duty(mt + feedforward, omega, p)  # Eq. 5
        self.saturated = abs(duty) > 1.0
        if self.saturated:
            duty = 1.0 if duty > 0.0 else -1.0
            # anti-windup: keep the torque actually applied
            mt = duty_torque(duty, omega, p) - feedforward
        self.mt = mt
        self.error = error
        self.duty = duty
        return duty

    def reset(self) -> None:
        self.mt = 0.0
        self.error = 0.0
        self.duty = 0.0
        self.saturated = False
