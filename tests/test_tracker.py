"""The tracker: synthetic noisy multi-camera frames, the grSim capture, forgetting, sides."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_config
from susano_ai.logfile import iter_log
from susano_ai.tracker import Tracker, side_from_referee
from susano_ai.vision.camera import FrameBuilder, Scene
from susano_ai.vision.codec import VisionDecoder
from susano_ai.vision.frames import CameraFrame, DetectedBall, DetectedRobot, GeometryFrame

CAPTURE = Path(__file__).resolve().parent / "data" / "grsim-divA-static-5s.log"
CFG = load_config([Path(__file__).resolve().parents[1] / "config" / "sim.toml"])
PERIOD_NS = round(1e9 / 60)


def make_tracker(side: str = "negative", color: str = "blue") -> Tracker:
    team = replace(CFG.team, side=side, color=color)  # type: ignore[arg-type]
    return Tracker(team, CFG.tracker, CFG.geometry)


def feed(tracker: Tracker, decoder: VisionDecoder, packets: list[bytes], t_ns: int) -> int:
    frames = 0
    for packet in packets:
        for f in decoder.decode(packet, t_ns):
            if isinstance(f, CameraFrame):
                tracker.update(f)
                frames += 1
            else:
                tracker.update_geometry(f)
    return frames


def test_a_robot_at_2_m_s_is_tracked_within_10_mm_and_0_1_m_s_after_0_3_s() -> None:
    for seed in range(3):
        builder = FrameBuilder(CFG.geometry, cameras=4, overlap_mm=400, noise_mm=2.0, seed=seed)
        decoder = VisionDecoder(CFG.geometry)
        tracker = make_tracker()
        worst_position = worst_velocity = 0.0
        for k in range(90):  # 1.5 s at 60 Hz, through the overlap at x = 0 and y = 0
            t = k * PERIOD_NS
            x = -1500.0 + 2000.0 * t * 1e-9
            y = -300.0 + 400.0 * t * 1e-9  # 2.04 m/s in all
            feed(tracker, decoder, builder.build(t, Scene(blue=((4, x, y, 1.0),))), t)
            world = tracker.predict(t)
            assert len(world.own) == 1
            if t >= 0.3e9:
                r = world.own[0]
                worst_position = max(worst_position, math.hypot(r.x - x, r.y - y))
                worst_velocity = max(worst_velocity, math.hypot(r.vx - 2.0, r.vy - 0.4))
                assert abs(r.theta - 1.0) < 0.05
        assert worst_position < 10.0, (seed, worst_position)
        assert worst_velocity < 0.1, (seed, worst_velocity)


def test_a_robot_in_the_overlap_of_two_cameras_appears_once() -> None:
    builder = FrameBuilder(CFG.geometry, cameras=4, overlap_mm=400, seed=1)
    decoder = VisionDecoder(CFG.geometry)
    tracker = make_tracker()
    scene = Scene(blue=((2, 50.0, 60.0, 0.0),), yellow=((2, 3000.0, 50.0, 0.0),), ball=(0.0, 0.0))
    seen_by = 0
    for k in range(10):
        packets = builder.build(k * PERIOD_NS, scene)
        for packet in packets:
            for f in decoder.decode(packet, k * PERIOD_NS):
                if isinstance(f, CameraFrame):
                    seen_by += len(f.blue) if k == 0 else 0
                    tracker.update(f)
    assert seen_by == 4  # (50, 60) lies in the overlap of all four cameras
    world = tracker.predict(10 * PERIOD_NS)
    assert [r.id for r in world.own] == [2] and [r.id for r in world.opponents] == [2]
    assert world.ball is not None and math.hypot(world.ball.x, world.ball.y) < 5.0


def test_the_grsim_capture_gives_22_robots_once_each_and_the_ball_at_the_centre() -> None:
    decoder = VisionDecoder(CFG.geometry)
    tracker = make_tracker()
    last = 0
    for record in iter_log(CAPTURE):
        for f in decoder.decode(record.payload, record.t_ns):
            if isinstance(f, CameraFrame):
                tracker.update(f)
            elif isinstance(f, GeometryFrame):
                tracker.update_geometry(f)
        last = record.t_ns
    world = tracker.predict(last)
    assert [r.id for r in world.own] == list(range(11))
    assert [r.id for r in world.opponents] == list(range(11))
    assert world.ball is not None and math.hypot(world.ball.x, world.ball.y) < 1.0
    for r in world.own + world.opponents:
        assert math.hypot(r.vx, r.vy) < 0.01  # grSim's start formation stands still
    assert world.field.name == "vision" and world.field.penalty_width == CFG.geometry.penalty_width


def frame_at(
    t_ns: int, blue: tuple[DetectedRobot, ...], balls: tuple[DetectedBall, ...] = ()
) -> CameraFrame:
    return CameraFrame(0, 0, t_ns, t_ns, t_ns, balls, (), blue)


def test_robots_and_ball_are_forgotten_after_forget_s() -> None:
    tracker = make_tracker()
    tracker.update(frame_at(0, (DetectedRobot(1, 0.0, 0.0, 0.0, 1.0),), (DetectedBall(0, 0, 1),)))
    tracker.update(frame_at(100_000_000, (DetectedRobot(2, 500.0, 0.0, 0.0, 1.0),)))
    assert [r.id for r in tracker.predict(490_000_000).own] == [1, 2]
    later = tracker.predict(550_000_000)
    assert [r.id for r in later.own] == [2] and later.ball is None
    tracker.update(frame_at(700_000_000, ()))
    assert tracker.tracked() == 0


def test_measurements_are_stamped_with_the_decoders_stamp() -> None:
    """``t_stamp_ns`` (a late frame's capture time on its camera's clock), not ``t_recv_ns``:
    a backlog read at once keeps its spacing, and last_seen_ns is that stamp."""
    tracker = make_tracker()
    for k in range(30):  # 2 m/s, received all at once 0.5 s after the first capture
        robot = (DetectedRobot(1, -1000.0 + 2000.0 * k * PERIOD_NS * 1e-9, 0.0, 0.0, 1.0),)
        frame = replace(frame_at(500_000_000 + k, robot), t_stamp_ns=k * PERIOD_NS)
        assert frame.stamp_ns == k * PERIOD_NS and frame_at(7, ()).stamp_ns == 7
        tracker.update(frame)
    (r,) = tracker.predict(29 * PERIOD_NS).own
    assert r.last_seen_ns == 29 * PERIOD_NS
    assert abs(r.vx - 2.0) < 0.05 and abs(r.vy) < 0.05


def test_positive_side_turns_the_world_by_180_degrees() -> None:
    frames = [
        frame_at(k * PERIOD_NS, (DetectedRobot(1, 1000.0 + 10.0 * k, 500.0, 0.25, 1.0),))
        for k in range(30)
    ]
    plain, flipped = make_tracker("negative"), make_tracker("positive")
    for f in frames:
        plain.update(f)
        flipped.update(f)
    t = 29 * PERIOD_NS
    a, b = plain.predict(t).own[0], flipped.predict(t).own[0]
    assert math.isclose(a.x, -b.x) and math.isclose(a.y, -b.y)
    assert math.isclose(a.vx, -b.vx) and a.vx > 0.5
    assert math.isclose(math.remainder(b.theta - a.theta - math.pi, math.tau), 0.0, abs_tol=1e-9)
    # a referee side change flips the output without touching the filters
    plain.set_side(side_from_referee("blue", blue_team_on_positive_half=True))
    assert math.isclose(plain.predict(t).own[0].x, b.x)


def test_own_team_follows_team_color() -> None:
    tracker = make_tracker(color="yellow")
    tracker.update(frame_at(0, (DetectedRobot(3, 0.0, 0.0, None, 1.0),)))
    world = tracker.predict(0)
    assert world.own == () and [r.id for r in world.opponents] == [3]
    assert world.opponents[0].theta == 0.0  # no orientation seen yet


def test_side_from_referee() -> None:
    assert side_from_referee("blue", True) == "positive"
    assert side_from_referee("blue", False) == "negative"
    assert side_from_referee("yellow", True) == "negative"
    assert side_from_referee("yellow", False) == "positive"


def test_a_ghost_is_ignored_but_a_moved_robot_is_followed() -> None:
    tracker = make_tracker()
    t = 0
    for _ in range(10):
        tracker.update(frame_at(t, (DetectedRobot(1, 0.0, 0.0, 0.0, 1.0),)))
        t += PERIOD_NS
    tracker.update(frame_at(t, (DetectedRobot(1, 3000.0, 0.0, 0.0, 1.0),)))  # one ghost
    assert abs(tracker.predict(t).own[0].x) < 5.0
    for _ in range(3):  # the robot really is there now
        t += PERIOD_NS
        tracker.update(frame_at(t, (DetectedRobot(1, 3000.0, 0.0, 0.0, 1.0),)))
    assert abs(tracker.predict(t).own[0].x - 3000.0) < 5.0
    assert tracker.counts["robot_reset"] == 1


def test_the_ball_takes_the_detection_nearest_its_prediction() -> None:
    tracker = make_tracker()
    t = 0
    for k in range(30):
        x = 10.0 * k  # 0.6 m/s
        ghost = DetectedBall(-2000.0, 1500.0, 1.0)
        tracker.update(
            frame_at(
                t, (), (ghost, DetectedBall(x, 0.0, 0.5)) if k else (DetectedBall(x, 0.0, 1.0),)
            )
        )
        t += PERIOD_NS
    ball = tracker.predict(t - PERIOD_NS).ball
    assert ball is not None and abs(ball.x - 290.0) < 5.0 and abs(ball.vx - 0.6) < 0.05


coordinate = st.floats(-6500.0, 6500.0)
detection = st.tuples(st.integers(0, 15), coordinate, coordinate, st.none() | st.floats(-4.0, 4.0))


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.integers(0, 200_000_000),  # time step, 0 included (two cameras at once)
            st.lists(detection, max_size=5, unique_by=lambda d: d[0]),
            st.lists(st.tuples(coordinate, coordinate), max_size=3),
        ),
        min_size=1,
        max_size=30,
    ),
    st.sampled_from(["negative", "positive"]),
)
def test_any_valid_frames_give_a_finite_world(
    steps: list[
        tuple[int, list[tuple[int, float, float, float | None]], list[tuple[float, float]]]
    ],
    side: str,
) -> None:
    tracker = make_tracker(side)
    t = 0
    for dt, robots, balls in steps:
        t += dt
        blue = tuple(DetectedRobot(i, x, y, o, 1.0) for i, x, y, o in robots)
        tracker.update(frame_at(t, blue, tuple(DetectedBall(x, y, 1.0) for x, y in balls)))
        for when in (t, t + 16_000_000):
            world = tracker.predict(when)
            assert len(world.own) <= 16 and world.opponents == ()
            for r in world.own:
                values = (r.x, r.y, r.theta, r.vx, r.vy, r.omega)
                assert all(math.isfinite(v) for v in values)
                assert -math.pi <= r.theta < math.pi
            if world.ball is not None:
                assert all(math.isfinite(v) for v in (world.ball.x, world.ball.y, world.ball.vx))
