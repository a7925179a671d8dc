"""Eq. 1 (omni-wheel kinematics) and Eq. 2 (compensation) of the robot side."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from susano_ai.robot.compensation import compensate, compensation_factor, direction_deg
from susano_ai.robot.kinematics import Kinematics
from susano_ai.settings import RobotSettings

KIN = Kinematics.from_settings(RobotSettings())
speeds = st.floats(-4.0, 4.0, allow_nan=False)
rates = st.floats(-20.0, 20.0, allow_nan=False)


def test_pure_forward_motion_uses_minus_sine_of_each_wheel_angle() -> None:
    wheels = KIN.wheel_speeds(1.0, 0.0, 0.0)
    for v, deg in zip(wheels, (40.0, 140.0, 220.0, 320.0), strict=True):
        assert math.isclose(v, -math.sin(math.radians(deg)), abs_tol=1e-12)
    # Front-left and back-left roll backwards, the right-hand wheels forwards.
    assert wheels[0] < 0 and wheels[1] < 0 and wheels[2] > 0 and wheels[3] > 0


def test_rotation_turns_every_wheel_at_r_omega() -> None:
    wheels = KIN.wheel_speeds(0.0, 0.0, 2.0)
    assert all(math.isclose(v, 0.078 * 2.0) for v in wheels)
    angular = KIN.wheel_angular(0.0, 0.0, 2.0)
    assert all(math.isclose(w, 0.078 * 2.0 / 0.025) for w in angular)


def test_pseudo_inverse_is_a_left_inverse() -> None:
    for p in range(3):
        for q in range(3):
            value = sum(KIN.pinv[p][w] * KIN.rows[w][q] for w in range(4))
            assert math.isclose(value, 1.0 if p == q else 0.0, abs_tol=1e-12)


@given(speeds, speeds, rates)
def test_round_trip_body_wheels_body(forward: float, left: float, omega: float) -> None:
    back = KIN.body_velocity(KIN.wheel_speeds(forward, left, omega))
    assert math.isclose(back[0], forward, abs_tol=1e-9)
    assert math.isclose(back[1], left, abs_tol=1e-9)
    assert math.isclose(back[2], omega, abs_tol=1e-9)


@given(st.lists(speeds, min_size=4, max_size=4))
def test_forward_kinematics_is_least_squares(wheels: list[float]) -> None:
    """The residual of the fitted body velocity is orthogonal to every column of Eq. 1."""
    body = KIN.body_velocity(wheels)
    fitted = KIN.wheel_speeds(*body)
    residual = [w - f for w, f in zip(wheels, fitted, strict=True)]
    for col in range(3):
        dot = sum(KIN.rows[i][col] * residual[i] for i in range(4))
        assert abs(dot) < 1e-9


def test_eq2_with_the_papers_coefficients() -> None:
    coeffs = (1e-5, 3.05e-3, 0.976)
    assert math.isclose(compensation_factor(0.0, coeffs), 0.97905)
    assert math.isclose(compensation_factor(90.0, coeffs), 0.97995)
    assert direction_deg(1.0, 0.0) == 0.0
    assert math.isclose(direction_deg(0.0, 1.0), 90.0)
    assert math.isclose(direction_deg(0.0, -1.0), 270.0)
    fwd, left = compensate(0.0, 2.0, coeffs)
    assert fwd == 0.0 and math.isclose(left, 2.0 * 0.97995)


@given(speeds, speeds)
def test_eq2_keeps_the_direction(forward: float, left: float) -> None:
    f2, l2 = compensate(forward, left, (1e-5, 3.05e-3, 0.976))
    assert math.isclose(f2 * left, l2 * forward, abs_tol=1e-9)
    assert math.hypot(f2, l2) <= math.hypot(forward, left) + 1e-12
