"""Eqs. 3-5 (PI with torque/duty converter) over the DC motor model, in the closed loop of the
simulator core: steady-state accuracy, the 2 m/s step response, the watchdog (simulated time)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.radio.payload import encode_frame
from susano_ai.radio.types import RobotCommand
from susano_ai.robot.firmware import Firmware
from susano_ai.robot.motor import (
    MotorParams,
    WheelController,
    converter_duty,
    duty_torque,
    motor_torque,
)
from susano_ai.settings import RobotSettings
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.setup import RobotStart, SimSetup

PARAMS = MotorParams.from_settings(RobotSettings())
TICK_NS = 16_000_000


def one_robot(*overrides: str) -> SimulatorCore:
    cfg: Config = load_config([CONFIG_DIR / "sim.toml"], list(overrides))
    return SimulatorCore(cfg, SimSetup(own=(RobotStart(0, -2000.0, 0.0, 0.0),), ball=None))


def drive(core: SimulatorCore, cmd: RobotCommand | None, seconds: float) -> list[tuple[float, ...]]:
    """Send ``cmd`` by radio every 16 ms (None: radio silent) and log the robot-frame velocity
    every physics step as (t, forward, left, omega)."""
    log = []
    end = core.t_ns + round(seconds * 1e9)
    seq = 0
    slot = 0
    while core.t_ns < end:
        if cmd is not None and core.t_ns % TICK_NS == 0:
            core.receive_radio(encode_frame(seq, [cmd]))
            seq += 1
        core.step()
        log.append((core.t_ns * 1e-9, *core.world.local_velocity(slot)))
    return log


def test_converter_delivers_the_requested_torque() -> None:
    """Eq. 5 then the armature equation: current MT / Km, torque MT (friction aside)."""
    for mt, omega in ((0.01, 0.0), (-0.02, 150.0), (0.005, -300.0)):
        duty = converter_duty(mt, omega, PARAMS)
        assert abs(duty) < 1.0
        no_friction = motor_torque(np.array([duty]), np.array([omega]), PARAMS)
        friction = PARAMS.friction_nm * math.tanh(omega) + PARAMS.viscous_nms * omega
        assert math.isclose(float(no_friction[0]) + friction, mt, rel_tol=1e-9, abs_tol=1e-12)
        assert math.isclose(duty_torque(duty, omega, PARAMS), mt, rel_tol=1e-9, abs_tol=1e-12)


def test_pi_is_velocity_form_with_anti_windup() -> None:
    wc = WheelController(PARAMS)
    duty = wc.update(10.0, 0.0)
    assert math.isclose(wc.mt, PARAMS.kp * 10.0 + PARAMS.ki * 10.0)
    assert math.isclose(duty, converter_duty(wc.mt, 0.0, PARAMS))
    wc.update(10.0, 0.0)  # same error: only the integral term adds
    assert math.isclose(wc.mt, PARAMS.kp * 10.0 + 2 * PARAMS.ki * 10.0)
    for _ in range(100):
        assert wc.update(1e4, 0.0) == 1.0
    assert wc.saturated
    assert math.isclose(wc.mt, duty_torque(1.0, 0.0, PARAMS))  # no wind-up beyond full duty
    assert wc.update(0.0, 0.0) < 1.0  # so it comes off the limit at once


def test_encoder_quantises_speed_at_the_control_interval() -> None:
    wc = WheelController(PARAMS)
    wc.measure(1000)
    quantum = 2.0 * math.pi / (1440 * 0.02)
    assert math.isclose(wc.measure(1010), 10 * quantum)
    assert math.isclose(wc.measure(1010), 0.0)


@pytest.mark.parametrize(
    ("forward", "left", "angular"),
    [(2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (-1.0, -1.0, 0.0), (0.0, 0.0, 4.0), (0.8, 0.4, 1.0)],
)
def test_steady_state_velocity_within_5_percent(
    forward: float, left: float, angular: float
) -> None:
    core = one_robot()
    log = drive(core, RobotCommand(0, forward=forward, left=left, angular=angular), 2.5)
    tail = np.array(log[-500:])  # the last 0.5 s
    fwd, lft, om = tail[:, 1].mean(), tail[:, 2].mean(), tail[:, 3].mean()
    speed = math.hypot(forward, left)
    if speed > 0:
        assert math.hypot(fwd - forward, lft - left) <= 0.05 * speed
    if angular:
        assert abs(om - angular) <= 0.05 * abs(angular)
    else:
        assert abs(om) < 0.05


def step_90_time(*overrides: str) -> float:
    core = one_robot(*overrides)
    log = drive(core, RobotCommand(0, forward=2.0), 1.5)
    return next(t for t, f, _, _ in log if f >= 1.8)


def test_step_of_2_m_s_reaches_90_percent_in_half_a_second_to_a_second() -> None:
    """The firmware ramps its setpoint at robot.max_accel (3 m/s^2): 1.8 m/s at 0.6 s, and the PI
    follows the ramp with a lag of about 10-30 ms, so 90 % comes at about 0.59 s."""
    t90 = step_90_time()
    assert 0.5 <= t90 <= 1.0
    assert 0.6 - 0.05 <= t90 <= 0.6 + 0.1


def test_step_without_ramp_is_traction_limited() -> None:
    """Without the ramp the PI saturates and the wheels slip: forward thrust is limited to
    4 * sin(40 deg) of the per-wheel friction, 0.64 * 6 = 3.9 m/s^2, so 90 % at about 0.48 s; on
    the slippery profile (2 m/s^2, 1.3 m/s^2 forward) it takes about 1.4 s."""
    fast = step_90_time("robot.max_accel=0")
    slippery = step_90_time("robot.max_accel=0", "sim.friction_accel=2.0")
    assert 0.4 <= fast <= 0.55
    assert 1.2 <= slippery <= 1.5


def test_watchdog_brakes_a_robot_whose_radio_goes_silent() -> None:
    core = one_robot()
    drive(core, RobotCommand(0, forward=1.5), 1.5)
    assert core.world.local_velocity(0)[0] > 1.4
    silent_from = core.t_ns
    log = drive(core, None, 1.0)
    fw = core.firmware[0]
    assert fw.braking and fw.reason == "watchdog" and fw.counters.watchdog_trips == 1
    # Still driving for the watchdog time (100 ms, plus up to one 20 ms control interval) ...
    assert all(f > 1.3 for t, f, _, _ in log if t * 1e9 - silent_from < 90e6)
    # ... then braking to a stop, and held there.
    assert all(abs(f) < 0.02 for t, f, _, _ in log if t * 1e9 - silent_from > 700e6)
    x_end = core.world.pos[0, 0]
    drive(core, None, 0.5)
    assert abs(core.world.pos[0, 0] - x_end) < 1.0


def test_stop_flag_brakes() -> None:
    core = one_robot()
    drive(core, RobotCommand(0, forward=1.0), 1.0)
    drive(core, RobotCommand(0, forward=1.0, stop=True), 1.0)
    assert abs(core.world.local_velocity(0)[0]) < 0.01
    assert core.firmware[0].reason == "stop flag"


def test_firmware_decodes_its_own_id_and_counts_bad_payloads() -> None:
    fw = Firmware(3, RobotSettings(), watchdog_ms=100.0)
    assert not fw.on_payload(encode_frame(1, [RobotCommand(2, forward=1.0)]), 0)
    assert fw.counters.not_addressed == 1
    assert fw.on_payload(encode_frame(2, [RobotCommand(2), RobotCommand(3, left=0.5)]), 0)
    assert fw.command is not None and fw.command.left == 0.5
    bad = bytearray(encode_frame(3, [RobotCommand(3)]))
    bad[-1] ^= 0xFF
    assert not fw.on_payload(bytes(bad), 0)
    assert fw.counters.rejected == 1 and fw.last_reject == "bad_checksum"


def test_compensation_is_applied_when_configured() -> None:
    on = Firmware(0, RobotSettings(compensation=True, max_accel=0.0), watchdog_ms=100.0)
    off = Firmware(0, RobotSettings(max_accel=0.0), watchdog_ms=100.0)
    for fw in (on, off):
        fw.on_command(RobotCommand(0, forward=1.0), 0)
        fw.control(0, (0, 0, 0, 0))
        fw.control(20_000_000, (0, 0, 0, 0))
    ratio = on.wheels[0].error / off.wheels[0].error
    assert math.isclose(ratio, 0.97905, rel_tol=1e-9)
