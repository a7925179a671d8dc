"""The ball and the robot's front in the simulator core, in stepped simulated time: kicks and
their friction model, chips over robots, the dribbler's limits, no tunnelling, goals and outs,
and the kick commands through the XBee payload and the simulation protocol."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.radio.payload import encode_frame
from susano_ai.radio.simlink import robot_control
from susano_ai.radio.types import RobotCommand
from susano_ai.sim import protocol
from susano_ai.sim.ball import BallEvent, goal_frames
from susano_ai.sim.bodies import BALL_RADIUS, ROBOT_RADIUS, SCRIPTED, Footprint
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.physics import World, slot_of
from susano_ai.sim.setup import OpponentStart, RobotStart, SimSetup
from susano_ai.vision.codec import VisionDecoder
from susano_ai.vision.frames import CameraFrame

G = 9.81


def config(*overrides: str) -> Config:
    return load_config([CONFIG_DIR / "sim.toml"], list(overrides))


def make(setup: SimSetup, *overrides: str) -> SimulatorCore:
    return SimulatorCore(config(*overrides), setup)


def mouth_point(core: SimulatorCore, x: float, y: float, theta: float) -> tuple[float, float]:
    """Where a ball lies against the mouth of a robot at (x, y, theta)."""
    f = core.world.footprint.mouth_depth + BALL_RADIUS
    return x + f * math.cos(theta), y + f * math.sin(theta)


def radio(core: SimulatorCore, *cmds: RobotCommand, seq: int = 0) -> None:
    core.receive_radio(encode_frame(seq, list(cmds)))


def run_until_rest(core: SimulatorCore, limit_s: float = 20.0) -> None:
    end = core.t_ns + round(limit_s * 1e9)
    while core.t_ns < end:
        core.step()
        s = core.ball_state()
        assert s is not None
        if s.z == 0.0 and s.vz == 0.0 and s.vx == 0.0 and s.vy == 0.0:
            return
    raise AssertionError("the ball never came to rest")


def model_distance(cfg: Config, v0: float) -> float:
    """Slide at ball_slide_decel down to ball_roll_switch * v0, then roll at ball_decel (m)."""
    s = cfg.sim
    v1 = s.ball_roll_switch * v0
    return (v0 * v0 - v1 * v1) / (2.0 * s.ball_slide_decel) + v1 * v1 / (2.0 * s.ball_decel)


# -- the footprint -------------------------------------------------------------------------


def test_the_footprint_is_the_disc_cut_flat_at_the_mouth() -> None:
    fp = Footprint.with_mouth(ROBOT_RADIUS, 55.0)
    assert math.isclose(fp.mouth_depth, 90.0 * math.cos(math.radians(27.5)))
    assert math.isclose(2.0 * fp.mouth_half, 2.0 * 90.0 * math.sin(math.radians(27.5)))
    ahead = fp.contact(100.0, 0.0)  # in front of the chord: 100 - 79.8 mm, on the mouth
    assert ahead.mouth and math.isclose(ahead.distance, 100.0 - fp.mouth_depth)
    side = fp.contact(0.0, 100.0)  # beside: the arc
    assert not side.mouth and math.isclose(side.distance, 10.0) and side.nl == 1.0
    corner = fp.contact(fp.mouth_depth + 10.0, fp.mouth_half + 2.0)  # ahead, just beside
    assert not corner.mouth and math.isclose(corner.distance, math.hypot(10.0, 2.0))
    assert (corner.cf, corner.cl) == (fp.mouth_depth, fp.mouth_half)
    arc = fp.contact(fp.mouth_depth + 3.0, fp.mouth_half + 4.0)  # beyond the corner's angle
    assert not arc.mouth and math.isclose(arc.distance, math.hypot(82.8, 45.5) - 90.0, abs_tol=0.1)
    inside = fp.contact(75.0, 0.0)
    assert inside.mouth and inside.distance < 0.0
    # A ball straight ahead touches 10 mm closer than a round robot would let it.
    assert fp.contact(90.0 + BALL_RADIUS - 5.0, 0.0).distance > BALL_RADIUS


# -- kicks -----------------------------------------------------------------------------


def test_a_4_m_s_kick_from_a_standing_robot_rolls_as_the_friction_model_says() -> None:
    theta = math.atan2(8400.0, 12000.0)  # along the field's diagonal: room for 13 m
    setup = SimSetup(own=(RobotStart(0, -6000.0, -4200.0, theta),), ball=None)
    core = make(setup)
    bx, by = mouth_point(core, -6000.0, -4200.0, theta)
    core.world.place_ball(bx, by)
    radio(core, RobotCommand(0, kick=4.0))  # over the XBee payload, as the daemon sends it
    core.step()
    s = core.ball_state()
    assert s is not None and math.isclose(math.hypot(s.vx, s.vy), 4.0, rel_tol=1e-3)
    assert math.isclose(math.atan2(s.vy, s.vx), theta, abs_tol=1e-9)
    assert core.last_touch() == ("blue", 0)
    run_until_rest(core)
    s = core.ball_state()
    assert s is not None
    travelled = math.hypot(s.x - bx, s.y - by) / 1000.0
    expected = model_distance(core.config, 4.0)  # 1.31 m sliding + 11.66 m rolling
    assert abs(travelled - expected) < 0.05 * expected
    assert abs(travelled - expected) < 0.01  # and in fact within a centimetre


def test_the_kick_is_not_clamped_and_adds_a_share_of_the_robot_velocity() -> None:
    # A protocol-driven opponent drives at 1 m/s into a lying ball with an 8 m/s kick armed.
    core = make(SimSetup(opponents=(OpponentStart(3, -2000.0, 0.0, 0.0),), ball=(-1500.0, 0.0)))
    core.world.set_pose(slot_of("yellow", 3), -2000.0, 0.0, 0.0, 1.0, 0.0)
    move = protocol.Move(3, "local", (1.0, 0.0, 0.0), kick_speed=8.0)
    core.handle_robot_control("yellow", protocol.encode_robot_control([move]))
    core.run_for(0.5)
    s = core.ball_state()
    assert s is not None
    share = core.config.sim.kick_velocity_share
    assert s.vx > 7.0  # not clamped to the legal 6.5 m/s (a foul for the referee, not physics)
    assert core.world.ball.kicks == 1
    # The kick set 8 + share * 1 m/s; the ball has slid since (3 m/s^2).
    kicked_at = core.world.kick_ready_ns[slot_of("yellow", 3)] - 500_000_000
    slid = (core.t_ns - kicked_at) * 1e-9 * core.config.sim.ball_slide_decel
    assert math.isclose(s.vx, 8.0 + share * 1.0 - slid, abs_tol=0.01)
    assert core.last_touch() == ("yellow", 3)


def test_the_kicker_recharges_before_it_kicks_again() -> None:
    core = make(SimSetup(own=(RobotStart(0, 0.0, 0.0),), ball=None))
    bx, by = mouth_point(core, 0.0, 0.0, 0.0)
    core.world.place_ball(bx, by)
    for i in range(4):  # the kick command streams for 48 ms
        radio(core, RobotCommand(0, kick=2.0), seq=i)
        core.run_for(0.016)
    assert core.world.ball.kicks == 1
    for t_after, kicks in ((0.2, 1), (0.6, 2)):
        core.world.place_ball(bx, by)  # back at the mouth 0.2 s, then 0.6 s after the kick
        deadline = core.world.kick_ready_ns[0] - 500_000_000 + round(t_after * 1e9)
        core.run_until(deadline)
        core.world.place_ball(bx, by)
        radio(core, RobotCommand(0, kick=2.0))
        core.run_for(0.01)
        assert core.world.ball.kicks == kicks, t_after


# -- chips -----------------------------------------------------------------------------


def chip_flight(core: SimulatorCore, speed: float) -> tuple[float, float, tuple[float, float]]:
    """Chip from the blue robot at the origin; returns the launch x, the apex height and the
    first landing point."""
    bx, by = mouth_point(core, 0.0, 0.0, 0.0)
    core.world.place_ball(bx, by)
    radio(core, RobotCommand(0, chip=speed))  # the payload's chip bit: sim.chip_angle_deg
    apex = 0.0
    for _ in range(5000):
        core.step()
        s = core.ball_state()
        assert s is not None
        apex = max(apex, s.z)
        if core.world.ball.hops:
            return bx, apex, (s.x, s.y)
    raise AssertionError("the ball never landed")


def test_a_3_m_s_chip_clears_a_robot_in_front_and_lands_where_the_arc_says() -> None:
    # 3 m/s at 45 degrees: the ball's bottom is above 150 mm from 189 mm to 728 mm after the
    # launch, so a robot 550 mm in front (its footprint 370..640 mm ahead of the kicker's
    # launch point at 101 mm) is cleared; the arc is 0.917 m long and 229 mm high.
    setup = SimSetup(own=(RobotStart(0, 0.0, 0.0),), opponents=(OpponentStart(0, 550.0, 0.0),))
    core = make(setup)
    launch, apex, (x, y) = chip_flight(core, 3.0)
    angle = math.radians(core.config.sim.chip_angle_deg)
    reach = 3.0**2 * math.sin(2.0 * angle) / G * 1000.0
    height = (3.0 * math.sin(angle)) ** 2 / (2.0 * G) * 1000.0
    assert abs(x - (launch + reach)) < 5.0 and abs(y) < 1e-6
    assert abs(apex - height) < 1.0
    assert core.last_touch() == ("blue", 0)  # the opponent never touched it
    s = core.ball_state()
    assert s is not None and 0.0 < s.vz < 3.0 * math.sin(angle)  # it bounces, damped
    run_until_rest(core)
    s = core.ball_state()
    assert s is not None and s.x > launch + reach  # and rolls on


def test_a_chip_clears_a_robot_1_m_in_front_only_when_the_arc_does() -> None:
    # At 3 m/s the arc lands 1.02 m ahead of the kicker: it cannot clear a robot 1 m ahead, it
    # meets its front 96 mm up and bounces back. 4.5 m/s keeps the ball above 150 mm from 0.26 m
    # to 2.0 m ahead and lands at 2.17 m.
    setup = SimSetup(own=(RobotStart(0, 0.0, 0.0),), opponents=(OpponentStart(0, 1000.0, 0.0),))
    core = make(setup)
    bx, by = mouth_point(core, 0.0, 0.0, 0.0)
    core.world.place_ball(bx, by)
    radio(core, RobotCommand(0, chip=3.0))
    core.run_for(0.6)
    s = core.ball_state()
    assert s is not None and s.x < 1000.0 - ROBOT_RADIUS and s.vx < 0.0
    assert core.last_touch() == ("yellow", 0)
    core = make(setup)
    launch, _, (x, _) = chip_flight(core, 4.5)
    angle = math.radians(core.config.sim.chip_angle_deg)
    assert abs(x - (launch + 4.5**2 * math.sin(2.0 * angle) / G * 1000.0)) < 8.0
    assert core.last_touch() == ("blue", 0)


def captured_ball(core: SimulatorCore) -> tuple[float, float, float]:
    """Step to the next camera capture; the ball's x, y, z the cameras saw."""
    due = core.next_capture_ns
    while core.next_capture_ns == due:
        core.step()
    s = core.ball_state()
    assert s is not None
    return s.x, s.y, s.z


def detections(core: SimulatorCore, decoder: VisionDecoder) -> dict[int, tuple[float, float]]:
    """Every pending packet, decoded at the time it is due; the balls seen per camera."""
    found = {}
    while (due := core.next_packet_ns()) is not None:
        for p in core.due_packets(due):
            for f in decoder.decode(p, due):
                if isinstance(f, CameraFrame):
                    for b in f.balls:
                        found[f.camera_id] = (b.x, b.y)
    return found


def test_vision_reports_a_chipped_ball_projected_from_each_camera() -> None:
    # Well inside one camera's share (x < 0, y > 0; the camera over (-3300, 2400)): near the
    # edge of a view a ball in the air is projected out of it, as with SSL-Vision.
    core = make(SimSetup(own=(RobotStart(0, -3000.0, 2000.0),), ball=None), "sim.noise_mm=0")
    decoder = VisionDecoder(core.config.geometry)
    core.world.place_ball(*mouth_point(core, -3000.0, 2000.0, 0.0))
    bx, by, _ = captured_ball(core)
    for dx, dy in detections(core, decoder).values():  # on the ground: the truth
        assert math.isclose(dx, bx, abs_tol=0.01) and math.isclose(dy, by, abs_tol=0.01)
    radio(core, RobotCommand(0, chip=4.0))
    core.run_for(0.3)
    detections(core, decoder)
    x, y, z = captured_ball(core)
    assert z > 300.0  # in the air
    seen = detections(core, decoder)
    assert seen
    height = core.config.sim.camera_height_mm
    for cam_id, (dx, dy) in seen.items():
        cam = core.vision.cameras[cam_id]
        assert cam.centre is not None
        cx, cy = cam.centre
        # On the camera's ray through the ball, where it meets the plane of a lying ball.
        k = (height - BALL_RADIUS) / (height - BALL_RADIUS - z)
        assert math.isclose(dx, cx + (x - cx) * k, abs_tol=0.01)
        assert math.isclose(dy, cy + (y - cy) * k, abs_tol=0.01)
        assert math.hypot(dx - x, dy - y) > 50.0


# -- the dribbler ----------------------------------------------------------------------


def dribbling_opponent(*overrides: str) -> SimulatorCore:
    core = make(SimSetup(opponents=(OpponentStart(2, 0.0, 0.0, 0.0),), ball=None), *overrides)
    bx, by = mouth_point(core, 0.0, 0.0, 0.0)
    core.world.place_ball(bx, by)
    return core


def turn(core: SimulatorCore, omega: float, seconds: float, rpm: float = 1000.0) -> None:
    move = protocol.Move(2, "local", (0.0, 0.0, omega), dribbler_speed=rpm)
    for _ in range(round(seconds / 0.1)):
        core.handle_robot_control("yellow", protocol.encode_robot_control([move]))
        core.run_for(0.1)


def test_a_dribbling_robot_turning_at_the_limit_keeps_the_ball_beyond_it_loses_it() -> None:
    core = dribbling_opponent()
    limit = core.config.sim.dribbler_max_turn
    turn(core, limit, 2.0)  # 8 rad: more than a whole turn
    s = core.ball_state()
    pose = core.pose("yellow", 2)
    assert s is not None and pose is not None
    assert s.holder == ("yellow", 2)
    assert math.isclose(pose.omega, limit)
    bx, by = mouth_point(core, pose.x, pose.y, pose.theta)
    assert math.hypot(s.x - bx, s.y - by) < 0.01  # at the mouth, turning with it
    core = dribbling_opponent()
    turn(core, 1.2 * limit, 2.0)
    s = core.ball_state()
    pose = core.pose("yellow", 2)
    assert s is not None and pose is not None
    assert s.holder is None
    assert math.hypot(s.x - pose.x, s.y - pose.y) > 200.0  # flung off, 100 mm beyond the mouth


def test_the_dribbled_ball_is_lost_when_the_robot_backs_off_too_hard() -> None:
    limit = config().sim.dribbler_max_accel
    for accel, kept in ((0.75 * limit, True), (1.5 * limit, False)):
        core = dribbling_opponent(f"sim.kinematic_accel={accel}")
        turn(core, 0.0, 0.2)  # caught
        move = protocol.Move(2, "local", (-1.0, 0.0, 0.0), dribbler_speed=1000.0)
        core.handle_robot_control("yellow", protocol.encode_robot_control([move]))
        core.run_for(0.5)
        s = core.ball_state()
        assert s is not None and (s.holder == ("yellow", 2)) is kept, accel


def test_the_dribbler_releases_with_the_robot_velocity_and_feedback_reports_contact() -> None:
    core = dribbling_opponent()
    move = protocol.Move(2, "local", (1.0, 0.0, 0.0), dribbler_speed=500.0)
    for _ in range(10):
        answer = core.handle_robot_control("yellow", protocol.encode_robot_control([move]))
        core.run_for(0.1)
    assert protocol.decode_ball_contacts(answer) == {2: True}
    s = core.ball_state()
    assert s is not None and s.holder == ("yellow", 2) and math.isclose(s.vx, 1.0)
    stop = protocol.Move(2, "local", (0.0, 0.0, 0.0))  # dribbler off, braking at 3 m/s^2
    answer = core.handle_robot_control("yellow", protocol.encode_robot_control([stop]))
    core.run_for(0.001)
    s = core.ball_state()
    assert s is not None and s.holder is None and math.isclose(s.vx, 1.0, abs_tol=0.01)
    core.run_for(0.5)
    s = core.ball_state()
    pose = core.pose("yellow", 2)
    assert s is not None and pose is not None and s.x - pose.x > 250.0  # it rolled on


def test_another_robot_takes_the_ball() -> None:
    setup = SimSetup(
        own=(RobotStart(0, 0.0, 0.0, 0.0),),
        opponents=(OpponentStart(1, 400.0, 0.0, math.pi),),
        ball=None,
    )
    core = make(setup)
    bx, by = mouth_point(core, 0.0, 0.0, 0.0)
    core.world.place_ball(bx, by)
    for i in range(10):
        radio(core, RobotCommand(0, dribbler=1.0), seq=i)
        core.run_for(0.016)
    s = core.ball_state()
    assert s is not None and s.holder == ("blue", 0)
    # The opponent drives in with its dribbler on: the ball is its now.
    move = protocol.Move(1, "local", (0.5, 0.0, 0.0), dribbler_speed=1000.0)
    for i in range(40):
        core.handle_robot_control("yellow", protocol.encode_robot_control([move]))
        radio(core, RobotCommand(0, dribbler=1.0), seq=10 + i)
        core.run_for(0.016)
        s = core.ball_state()
        assert s is not None
        if s.holder != ("blue", 0):
            break
    assert s.holder == ("yellow", 1)
    assert core.last_touch() == ("yellow", 1)
    core.run_for(0.1)  # blue cannot grip it back at once
    s = core.ball_state()
    assert s is not None and s.holder == ("yellow", 1)


# -- no tunnelling ---------------------------------------------------------------------


def bare_world(dt_ms: float) -> World:
    cfg = config(f"sim.physics_dt_ms={dt_ms}")
    return World(cfg.robot, cfg.sim, cfg.geometry, "blue")


@settings(max_examples=100, deadline=None)
@given(
    heading=st.floats(-math.pi, math.pi),
    approach=st.floats(-math.pi, math.pi),
    offset=st.floats(-100.0, 100.0),
    start=st.floats(250.0, 450.0),
    speed=st.floats(0.5, 30.0),  # 6.5 legal, 12.75 the payload's top, and beyond
    dt_ms=st.sampled_from([1.0, 10.0]),  # sim.physics_dt_ms: the default and its top
)
def test_a_fast_ball_never_passes_through_a_robot(
    heading: float, approach: float, offset: float, start: float, speed: float, dt_ms: float
) -> None:
    w = bare_world(dt_ms)
    slot = slot_of("yellow", 0)
    w.place(slot, SCRIPTED, 0.0, 0.0, heading)
    ux, uy = math.cos(approach), math.sin(approach)  # the ball's direction of travel
    px, py = -uy, ux
    w.place_ball(-start * ux + offset * px, -start * uy + offset * py, speed * ux, speed * uy)
    fp = w.footprint
    inner = fp.mouth_depth + BALL_RADIUS  # the inflated footprint holds this disc
    prev_along = -start
    prev_across = offset
    c, s = math.cos(heading), math.sin(heading)
    for _ in range(round(min(2.0, 0.2 + 1.0 / speed) / (dt_ms * 1e-3))):
        w.step(dt_ms * 1e-3)
        b = w.ball
        con = fp.contact(c * b.x + s * b.y, -s * b.x + c * b.y)
        assert con.distance >= BALL_RADIUS - 1e-6  # never inside
        along, across = b.x * ux + b.y * uy, b.x * px + b.y * py
        if prev_along < 0.0 <= along:  # passed the robot's centre line: round it, not through
            f = -prev_along / (along - prev_along)
            assert abs(prev_across + f * (across - prev_across)) >= inner - 1e-6
        prev_along, prev_across = along, across


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(6000.0 - 150.0, 6200.0 + 150.0),
    y=st.floats(950.0, 1300.0),
    angle=st.floats(math.radians(-160.0), math.radians(-20.0)),
    speed=st.floats(0.5, 30.0),  # 6.5 legal, 12.75 the payload's top, and beyond
    dt_ms=st.sampled_from([1.0, 10.0]),  # sim.physics_dt_ms: the default and its top
)
def test_a_fast_ball_never_passes_through_a_goal_wall_or_the_boundary(
    x: float, y: float, angle: float, speed: float, dt_ms: float
) -> None:
    # Shot from outside (from 950 mm up) at the positive goal's +y side wall (y 900..920,
    # x 6000..6200), which is backed by the boundary wall at x = 6600.
    w = bare_world(dt_ms)
    half = w.ball.field.goal_width / 2.0
    wall = w.ball.frames[0]  # (x 6000..6200, y 900..920)
    assert wall[2] == half
    mid = (wall[2] + wall[3]) / 2.0
    w.place_ball(x, y, speed * math.cos(angle), speed * math.sin(angle))
    x0, x1, y_lo, y_hi = w.bounds
    prev = (x, y)
    for _ in range(round(min(2.0, 1.2 / speed) / (dt_ms * 1e-3))):
        w.step(dt_ms * 1e-3)
        b = w.ball
        assert x0 + BALL_RADIUS - 1e-9 <= b.x <= x1 - BALL_RADIUS + 1e-9
        assert y_lo + BALL_RADIUS - 1e-9 <= b.y <= y_hi - BALL_RADIUS + 1e-9
        for bx0, bx1, by0, by1 in w.ball.frames:
            cx, cy = min(max(b.x, bx0), bx1), min(max(b.y, by0), by1)
            assert math.hypot(b.x - cx, b.y - cy) >= BALL_RADIUS - 1e-6
        if prev[1] > mid >= b.y:  # crossed the wall's middle: beside the wall, not through
            f = (prev[1] - mid) / (prev[1] - b.y)
            cross = prev[0] + f * (b.x - prev[0])
            assert not wall[0] - BALL_RADIUS + 1.0 < cross < wall[1] + BALL_RADIUS - 1.0, cross
        prev = (b.x, b.y)


def test_the_goal_frames_follow_the_field_geometry() -> None:
    cfg = config()
    g = cfg.geometry
    boxes = goal_frames(g, 20.0)
    assert (g.half_length, g.half_length + g.goal_depth + 20.0, 900.0, 920.0) in boxes
    back = (g.half_length + g.goal_depth, g.half_length + g.goal_depth + 20.0, -920.0, 920.0)
    assert back in boxes and len(boxes) == 6


# -- goals and outs --------------------------------------------------------------------


def shoot(core: SimulatorCore, y: float, speed: float = 3.0) -> list[BallEvent]:
    core.world.place_ball(*mouth_point(core, 5000.0, y, 0.0))
    radio(core, RobotCommand(0, kick=speed))
    core.run_for(2.0)
    return core.events()


def shooter(y: float) -> SimulatorCore:
    return make(SimSetup(own=(RobotStart(0, 5000.0, y, 0.0),), ball=None))


def test_a_ball_in_the_goal_is_a_goal_for_the_other_side() -> None:
    core = shooter(300.0)
    (event,) = shoot(core, 300.0)
    assert event.kind == "goal" and event.line == "goal_line" and event.side == "positive"
    assert event.team == "blue"  # blue defends the negative goal (team.side), so it scored
    assert event.last_touch == ("blue", 0)
    assert event.x > core.config.geometry.half_length + BALL_RADIUS and abs(event.y - 300.0) < 1
    s = core.ball_state()
    assert s is not None and s.x < core.config.geometry.half_length + 180.0  # not through the back
    assert core.events() == []  # drained, and one event per excursion


def test_a_ball_past_the_post_is_out_and_over_the_touch_line_too() -> None:
    core = shooter(1100.0)
    (event,) = shoot(core, 1100.0)
    assert event.kind == "out" and event.line == "goal_line" and event.side == "positive"
    assert event.team is None and event.last_touch == ("blue", 0)
    core = make(SimSetup(ball=None))
    core.world.place_ball(0.0, 4000.0, 0.0, -2.0)
    core.run_for(0.5)
    assert core.events() == []
    core.world.place_ball(0.0, 4000.0, 0.5, 2.0)
    core.run_for(1.0)
    (event,) = core.events()
    assert event.kind == "out" and event.line == "touch_line" and event.side == "positive"
    assert event.last_touch is None and event.y > 4500.0 + BALL_RADIUS


def test_a_ball_against_the_post_bounces_back_and_a_high_ball_flies_over_the_goal() -> None:
    core = shooter(910.0)  # the post's face spans y 900..920
    assert shoot(core, 910.0) == []
    s = core.ball_state()
    assert s is not None and s.x < 6000.0
    core = make(SimSetup(ball=None))
    core.world.place_ball(5800.0, 0.0, 3.0, 0.0, z=300.0)  # over the 160 mm walls
    core.run_for(1.0)
    (event,) = core.events()
    assert event.kind == "out" and event.line == "goal_line"
    assert event.x > 6200.0


# -- the kick commands through every path ----------------------------------------------


def test_a_kick_over_the_simulation_protocol_moves_the_ball() -> None:
    # Own robots: the daemon's own RobotControl encoder (radio.backend = "sim") into
    # handle_robot_control, through the firmware.
    core = make(SimSetup(own=(RobotStart(1, 0.0, 0.0),), ball=None))
    core.world.place_ball(*mouth_point(core, 0.0, 0.0, 0.0))
    data = robot_control([RobotCommand(1, kick=3.0)], core.config.radio)
    core.handle_robot_control("blue", data)
    core.run_for(0.1)
    s = core.ball_state()
    assert s is not None and s.vx > 2.5 and core.last_touch() == ("blue", 1)
    # and a chip: the protocol's kick_angle
    core = make(SimSetup(own=(RobotStart(1, 0.0, 0.0),), ball=None))
    core.world.place_ball(*mouth_point(core, 0.0, 0.0, 0.0))
    core.handle_robot_control("blue", robot_control([RobotCommand(1, chip=3.0)], core.config.radio))
    core.run_for(0.1)
    s = core.ball_state()
    assert s is not None and s.z > 50.0
    # Opponents: a RobotControl on the other colour's port.
    core = make(SimSetup(opponents=(OpponentStart(4, 0.0, 0.0, math.pi),), ball=None))
    core.world.place_ball(*mouth_point(core, 0.0, 0.0, math.pi))
    core.handle_robot_control(
        "yellow", robot_control([RobotCommand(4, kick=2.0)], core.config.radio)
    )
    core.run_for(0.1)
    s = core.ball_state()
    assert s is not None and s.vx < -1.5 and core.last_touch() == ("yellow", 4)


def test_no_kick_after_the_watchdog_or_with_the_stop_flag() -> None:
    core = make(SimSetup(own=(RobotStart(0, 0.0, 0.0),), ball=None))
    radio(core, RobotCommand(0, kick=3.0))
    core.run_for(0.2)  # the command is older than the 100 ms watchdog
    bx, by = mouth_point(core, 0.0, 0.0, 0.0)
    core.world.place_ball(bx, by)
    core.run_for(0.1)
    radio(core, RobotCommand(0, kick=3.0, stop=True))
    core.run_for(0.1)
    assert core.world.ball.kicks == 0
    s = core.ball_state()
    assert s is not None and math.hypot(s.x - bx, s.y - by) < 1.0
