"""The simulator core in simulated time: collisions, opponents, teleports, the simulation
protocol, vision packets with latency and loss, scenarios."""

from __future__ import annotations

import math

import pytest

from susano_ai.config import CONFIG_DIR, load_config
from susano_ai.radio.payload import encode_frame
from susano_ai.radio.types import RobotCommand
from susano_ai.sim import protocol
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.physics import KINEMATIC, SCRIPTED, slot_of
from susano_ai.sim.setup import OpponentStart, RobotStart, SimSetup
from susano_ai.vision.codec import VisionDecoder
from susano_ai.vision.frames import CameraFrame, GeometryFrame


def make(setup: SimSetup, *overrides: str) -> SimulatorCore:
    return SimulatorCore(load_config([CONFIG_DIR / "sim.toml"], list(overrides)), setup)


def drive(core: SimulatorCore, cmds: list[RobotCommand], seconds: float) -> None:
    end = core.t_ns + round(seconds * 1e9)
    seq = 0
    while core.t_ns < end:
        if core.t_ns % 16_000_000 == 0:
            core.receive_radio(encode_frame(seq, cmds))
            seq += 1
        core.step()


def test_collision_with_a_static_opponent_is_recorded_and_resolved() -> None:
    core = make(
        SimSetup(
            own=(RobotStart(0, -1000.0, 0.0),),
            opponents=(OpponentStart(0, 0.0, 0.0),),
            ball=None,
        )
    )
    drive(core, [RobotCommand(0, forward=1.0)], 1.5)
    assert len(core.contacts) == 1  # pushing on keeps the same contact
    c = core.contacts[0]
    assert c.a == ("blue", 0) and c.b == ("yellow", 0)
    assert 0.8 < c.speed < 1.1
    assert 0.5e9 < c.t_ns < 1.0e9
    own = core.pose("blue", 0)
    opp = core.pose("yellow", 0)
    assert own is not None and opp is not None
    assert (opp.x, opp.y) == (0.0, 0.0)  # a static opponent is immovable
    assert math.hypot(own.x - opp.x, own.y - opp.y) >= 179.9  # resolved: discs do not overlap
    assert abs(own.vx) < 0.05  # the normal velocity is removed
    drive(core, [RobotCommand(0, forward=-1.0)], 0.5)
    drive(core, [RobotCommand(0, forward=1.0)], 1.0)
    assert len(core.contacts) == 2  # backing off and coming back is a new contact


def test_two_own_robots_push_each_other_apart() -> None:
    core = make(SimSetup(own=(RobotStart(0, -500.0, 0.0), RobotStart(1, 500.0, 0.0, math.pi))))
    drive(core, [RobotCommand(0, forward=1.0), RobotCommand(1, forward=1.0)], 1.0)
    assert len(core.contacts) == 1
    a, b = core.pose("blue", 0), core.pose("blue", 1)
    assert a is not None and b is not None
    assert math.hypot(a.x - b.x, a.y - b.y) >= 179.9
    assert abs(a.x + b.x) < 5.0  # symmetric


def test_scripted_opponent_follows_its_path() -> None:
    def path(t: float) -> tuple[float, float]:
        return (1000.0 * t, 2000.0)

    setup = SimSetup(opponents=(OpponentStart(3, 0.0, 2000.0, path=path),), ball=None)
    core = make(setup, 'sim.opponents_start="start"')
    core.run_for(1.0)
    opp = core.pose("yellow", 3)
    assert opp is not None
    assert abs(opp.x - 1000.0) < 2.0 and abs(opp.vx - 1.0) < 1e-6


def test_scripted_opponents_wait_for_the_first_command_that_moves_a_robot() -> None:
    def path(t: float) -> tuple[float, float]:
        return (1000.0 * t, 2000.0)

    setup = SimSetup(
        own=(RobotStart(0, 0.0, 0.0),),
        opponents=(OpponentStart(3, 0.0, 2000.0, path=path),),
        ball=None,
    )
    core = make(setup)  # the default: sim.opponents_start = "first_command"
    drive(core, [RobotCommand(0, stop=True)], 0.5)  # stop frames while the AI waits for vision
    opp = core.pose("yellow", 3)
    assert opp is not None and (opp.x, opp.vx) == (0.0, 0.0)
    t_first = -(-core.t_ns // 16_000_000) * 16_000_000  # drive() sends on the 16 ms grid
    drive(core, [RobotCommand(0, forward=0.5)], 1.0)
    opp = core.pose("yellow", 3)
    assert opp is not None
    assert opp.x == pytest.approx(1000.0 * (core.t_ns - t_first) * 1e-9, abs=2.0)
    assert opp.vx == pytest.approx(1.0)


def test_teleport_robot_and_ball_through_the_control_protocol() -> None:
    core = make(SimSetup(own=(RobotStart(0, 0.0, 0.0),)))
    control = protocol.SimulatorControl(
        ball=protocol.BallTeleport(x=1000.0, y=-500.0, vx=1.0, vy=0.0),
        robots=(
            protocol.RobotTeleport("blue", 0, -2000.0, 1000.0, 1.0, None, None, None, None),
            protocol.RobotTeleport("yellow", 5, 2000.0, 0.0, None, None, None, None, True),
        ),
        speed=None,
    )
    answer = core.handle_simulator_command(protocol.encode_simulator_command(control))
    assert protocol.decode_response_errors(answer) == []
    own = core.pose("blue", 0)
    assert own is not None and (own.x, own.y) == (-2000.0, 1000.0)
    assert math.isclose(own.theta, 1.0, abs_tol=1e-6)
    assert core.pose("yellow", 5) is not None
    ball = core.ball()
    assert ball is not None and math.isclose(ball[0], 1000.0, abs_tol=1e-3)
    core.run_for(1.0)
    ball = core.ball()
    assert ball is not None
    # Teleported without spin, it slides (3 m/s^2) down to 0.714 m/s in 95 ms (82 mm), then
    # rolls (0.35 m/s^2) for the rest of the second (503 mm).
    assert 1580.0 < ball[0] < 1590.0
    missing = protocol.SimulatorControl(
        None, (protocol.RobotTeleport("yellow", 9, None, 5.0, None, None, None, None, None),), None
    )
    errors = protocol.decode_response_errors(
        core.handle_simulator_command(protocol.encode_simulator_command(missing))
    )
    assert errors and errors[0][0] == "TELEPORT"
    garbage = protocol.decode_response_errors(core.handle_simulator_command(b"\xff\xff\xff"))
    assert garbage and garbage[0][0] == "PARSE"


def test_robot_control_drives_an_opponent_with_an_acceleration_limit() -> None:
    core = make(SimSetup(opponents=(OpponentStart(2, 0.0, 0.0, theta=math.pi / 2),), ball=None))
    slot = slot_of("yellow", 2)
    assert core.world.kind[slot] == SCRIPTED
    data = protocol.encode_robot_control([protocol.Move(2, "local", (1.0, 0.0, 0.0))])
    answer = core.handle_robot_control("yellow", data)
    assert protocol.decode_response_errors(answer) == []
    assert core.world.kind[slot] == KINEMATIC
    core.run_for(0.1)
    opp = core.pose("yellow", 2)
    assert opp is not None and 0.25 < opp.vy < 0.35  # 3 m/s^2 for 0.1 s, forward is +y
    for _ in range(10):
        core.handle_robot_control("yellow", data)
        core.run_for(0.1)
    opp = core.pose("yellow", 2)
    assert opp is not None and abs(opp.vy - 1.0) < 1e-6 and abs(opp.vx) < 1e-6
    core.run_for(1.5)  # silent for over a second: it stops
    opp = core.pose("yellow", 2)
    assert opp is not None and abs(opp.vy) < 1e-6
    unknown = core.handle_robot_control(
        "yellow", protocol.encode_robot_control([protocol.Move(7, "local", (1.0, 0.0, 0.0))])
    )
    assert protocol.decode_response_errors(unknown)[0][0] == "UNKNOWN_ROBOT"


def test_wheel_velocity_command_uses_forward_kinematics() -> None:
    core = make(SimSetup(opponents=(OpponentStart(0, 0.0, 0.0),), ball=None))
    fl, bl, br, fr = core.kinematics.wheel_speeds(0.0, 0.0, 2.0)
    data = protocol.encode_robot_control([protocol.Move(0, "wheels", (fr, br, bl, fl))])
    core.handle_robot_control("yellow", data)
    core.run_for(0.5)
    opp = core.pose("yellow", 0)
    assert opp is not None and abs(opp.omega - 2.0) < 1e-4


def test_vision_packets_decode_with_latency_and_loss() -> None:
    core = make(SimSetup(own=(RobotStart(1, -1000.0, 500.0, 0.3),)), "sim.latency_ms=20")
    decoder = VisionDecoder(core.config.geometry)
    core.run_for(0.01)
    assert core.due_packets() == []  # captured at t = 0 but due at 20 ms
    core.run_for(0.02)
    frames = [f for p in core.due_packets() for f in decoder.decode(p, 0)]
    assert any(isinstance(f, GeometryFrame) for f in frames)
    cams = [f for f in frames if isinstance(f, CameraFrame)]
    assert {f.camera_id for f in cams} == {0, 1, 2, 3}
    seen = [r for f in cams for r in f.blue if r.id == 1]
    assert seen and all(abs(r.x + 1000.0) < 15.0 and abs(r.y - 500.0) < 15.0 for r in seen)
    lossy = make(SimSetup(own=(RobotStart(0, 0.0, 0.0),)), "sim.loss=0.5")
    lossy.run_for(1.0)
    c = lossy.counters
    assert 0.35 < c.vision_lost / (c.vision_lost + c.vision_packets) < 0.65


def test_scenario_sets_starts_and_moving_obstacles() -> None:
    from susano_ai.scenario import find_scenario, obstacle_position
    from susano_ai.sim.setup import setup_from_scenario

    sc = find_scenario("paper-fig12a")
    cfg = load_config([CONFIG_DIR / "sim.toml"])
    core = SimulatorCore(cfg, setup_from_scenario(sc, "negative"))
    robot = sc.robot
    own = core.pose("blue", robot.id)
    assert own is not None and (own.x, own.y) == robot.start
    for o in sc.obstacles:
        opp = core.pose("yellow", o.id)
        assert opp is not None and (opp.x, opp.y) == o.pos
    # Mirrored into the vision frame when the own team plays on the positive half.
    flipped = setup_from_scenario(sc, "positive")
    assert flipped.own[0].x == -robot.start[0] and flipped.own[0].y == -robot.start[1]
    moving = find_scenario("moving-crossing")
    cfg = load_config([CONFIG_DIR / "sim.toml"], ['sim.opponents_start="start"'])
    core = SimulatorCore(cfg, setup_from_scenario(moving, "negative"))
    core.run_for(1.0)
    for o in moving.obstacles:
        opp = core.pose("yellow", o.id)
        x, y = obstacle_position(o, core.t_ns * 1e-9)
        assert opp is not None and math.hypot(opp.x - x, opp.y - y) < 1e-6


def test_slippery_profile_lowers_traction_and_the_ramp() -> None:
    cfg = load_config([CONFIG_DIR / "sim.toml", CONFIG_DIR / "sim-slippery.toml"])
    assert cfg.sim.friction_accel < load_config([CONFIG_DIR / "sim.toml"]).sim.friction_accel
    core = SimulatorCore(cfg, SimSetup(own=(RobotStart(0, -2000.0, 0.0),), ball=None))
    drive(core, [RobotCommand(0, forward=2.0)], 1.0)
    fwd = core.world.local_velocity(0)[0]
    assert 1.0 < fwd < 1.3  # 1.2 m/s^2 ramp, within the 1.3 m/s^2 forward traction
