"""The SSL-Vision decoder: the real grSim capture is accepted whole; bad input is counted, never
passed on, never raised."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_field_profile
from susano_ai.logfile import TYPE_VISION_2014, iter_log
from susano_ai.proto import ssl_vision_detection_pb2 as det_pb
from susano_ai.proto import ssl_vision_geometry_pb2 as geo_pb
from susano_ai.proto import ssl_vision_wrapper_pb2 as wrap_pb
from susano_ai.vision.codec import (
    DecoderLimits,
    VisionDecoder,
    VisionFrame,
    encode_detection,
    encode_geometry,
)
from susano_ai.vision.frames import CameraFrame, DetectedBall, DetectedRobot, GeometryFrame

CAPTURE = Path(__file__).resolve().parent / "data" / "grsim-divA-static-5s.log"
SHARED_CAPTURE = Path(__file__).resolve().parents[1].parent / "shared" / "captures" / CAPTURE.name
FIELD = load_field_profile("div-a-2026")


def frame(
    t_s: float = 1.0,
    camera: int = 0,
    blue: tuple[DetectedRobot, ...] = (),
    yellow: tuple[DetectedRobot, ...] = (),
    balls: tuple[DetectedBall, ...] = (),
) -> CameraFrame:
    t = round(t_s * 1e9)
    return CameraFrame(camera, 7, t, t, 0, balls, yellow, blue)


def robot(rid: int = 1, x: float = 100.0, y: float = 200.0, o: float | None = 0.5) -> DetectedRobot:
    return DetectedRobot(rid, x, y, o, 1.0)


def cameras(out: list[VisionFrame]) -> list[CameraFrame]:
    return [f for f in out if isinstance(f, CameraFrame)]


def test_the_grsim_capture_is_accepted_whole() -> None:
    decoder = VisionDecoder(FIELD)
    out: list[VisionFrame] = []
    records = 0
    for record in iter_log(CAPTURE):
        assert record.type == TYPE_VISION_2014
        records += 1
        out += decoder.decode(record.payload, record.t_ns)
    assert records == 1177
    assert sum(decoder.rejections.values()) == 0, decoder.rejections
    assert len(cameras(out)) == 1177
    geometry = [f for f in out if isinstance(f, GeometryFrame)]
    assert len(geometry) == 40
    # grSim omits the penalty area: it comes from the profile; the rest comes from the packet.
    g = geometry[0].field
    assert (g.length, g.width, g.goal_width, g.boundary_width_goal_line) == (12000, 9000, 1800, 600)
    assert (g.penalty_depth, g.penalty_width) == (FIELD.penalty_depth, FIELD.penalty_width)
    assert sorted({f.camera_id for f in cameras(out)}) == [0, 1, 2, 3]


def test_the_test_copy_matches_the_shared_capture() -> None:
    if not SHARED_CAPTURE.is_file():
        return  # the copy in tests/data is what the other tests use
    assert SHARED_CAPTURE.read_bytes() == CAPTURE.read_bytes()


def test_round_trip_of_a_detection_frame() -> None:
    sent = frame(
        2.5,
        camera=3,
        blue=(robot(1, -100.0, 50.0, 1.0), robot(15, 10.0, 20.0, None)),
        yellow=(robot(0, 5000.0, -3000.0, -3.0),),
        balls=(DetectedBall(1.0, 2.0, 0.75),),
    )
    decoder = VisionDecoder(FIELD)
    (got,) = decoder.decode(encode_detection(sent), 123)
    assert isinstance(got, CameraFrame)
    assert got.t_recv_ns == 123 and got.camera_id == 3 and got.frame_number == 7
    assert got.t_capture_ns == sent.t_capture_ns
    assert [r.id for r in got.blue] == [1, 15] and got.blue[1].orientation is None
    assert math.isclose(got.yellow[0].x, 5000.0) and math.isclose(got.balls[0].confidence, 0.75)


def test_geometry_with_penalty_sizes_replaces_the_profile() -> None:
    div_b = load_field_profile("div-b-2026")
    venue = replace(div_b, length=9400.0, width=5800.0, penalty_width=2100.0)  # within 10 %
    decoder = VisionDecoder(div_b)
    (got,) = decoder.decode(encode_geometry(venue, penalty=True), 5)
    assert isinstance(got, GeometryFrame)
    assert (got.field.length, got.field.width, got.field.penalty_width) == (9400, 5800, 2100)
    assert got.field.penalty_depth == 1000 and decoder.field == got.field


def test_geometry_of_another_field_is_counted_and_ignored() -> None:
    decoder = VisionDecoder(FIELD)
    tiny = replace(FIELD, length=2000.0, width=2000.0, goal_width=400.0)
    tiny = replace(tiny, penalty_depth=300.0, penalty_width=800.0)
    for other in (load_field_profile("div-b-2026"), tiny, replace(FIELD, length=13300.0)):
        assert decoder.decode(encode_geometry(other, penalty=True), 5) == []
    assert decoder.rejections == {"geometry_mismatch": 3}
    assert decoder.field == FIELD
    # within the tolerance (10 % by default, vision.geometry_tolerance)
    assert decoder.decode(encode_geometry(replace(FIELD, length=13100.0)), 6)
    strict = VisionDecoder(FIELD, DecoderLimits(geometry_tolerance=0.05))
    assert strict.decode(encode_geometry(replace(FIELD, length=13100.0)), 6) == []


def test_bad_robots_are_dropped_one_by_one() -> None:
    decoder = VisionDecoder(FIELD)
    sent = frame(
        blue=(
            robot(1),
            robot(2, x=math.nan),
            robot(3, o=math.inf),
            robot(16),
            robot(4, x=1e7),
            robot(5),
            robot(5, x=300.0),
            robot(5, x=400.0),
        ),
        balls=(DetectedBall(0.0, 0.0, 1.0), DetectedBall(math.nan, 0.0, 1.0)),
    )
    (got,) = cameras(decoder.decode(encode_detection(sent), 1))
    assert [r.id for r in got.blue] == [1]
    assert len(got.balls) == 1
    assert decoder.rejections == {
        "non_finite": 3,
        "bad_robot_id": 1,
        "outside_field": 1,
        "duplicate_id": 3,
    }


def test_missing_required_fields_are_rejected() -> None:
    decoder = VisionDecoder(FIELD)
    packet = wrap_pb.SSL_WrapperPacket()
    packet.ParseFromString(encode_detection(frame(blue=(robot(1), robot(2)))))
    packet.detection.robots_blue[0].ClearField("robot_id")
    (got,) = cameras(decoder.decode(packet.SerializePartialToString(), 1))
    assert [r.id for r in got.blue] == [2]
    packet.detection.ClearField("camera_id")
    assert decoder.decode(packet.SerializePartialToString(), 2) == []
    assert decoder.rejections == {"missing_required": 2}


def test_undecodable_bytes_are_counted() -> None:
    decoder = VisionDecoder(FIELD)
    assert decoder.decode(b"\xff\xff\xff\xff", 1) == []
    assert decoder.decode(encode_detection(frame())[:-3], 1) == []
    assert decoder.rejections["undecodable"] == 2


MS = 1_000_000
RECV0 = 50_000 * MS  # the injected clock; the cameras' clocks start at 10 s


def test_a_frame_going_back_in_time_is_dropped_whole() -> None:
    decoder = VisionDecoder(FIELD)
    assert cameras(decoder.decode(encode_detection(frame(10.0, blue=(robot(),))), RECV0))
    assert decoder.decode(encode_detection(frame(9.99, blue=(robot(),))), RECV0 + 2 * MS) == []
    assert decoder.decode(encode_detection(frame(10.0)), RECV0 + 3 * MS) == []  # not newer
    assert cameras(decoder.decode(encode_detection(frame(9.0, camera=1)), RECV0))  # own clock
    assert cameras(decoder.decode(encode_detection(frame(10.02)), RECV0 + 21 * MS))
    assert decoder.rejections == {"time_went_back": 2}


def feed_camera(
    decoder: VisionDecoder, captures_s: list[float], recv_ns: list[int], camera: int = 0
) -> list[CameraFrame | None]:
    out: list[CameraFrame | None] = []
    for t, r in zip(captures_s, recv_ns, strict=True):
        got = cameras(decoder.decode(encode_detection(frame(t, camera, blue=(robot(),))), r))
        out.append(got[0] if got else None)
    return out


def test_a_spoofed_capture_time_is_rejected_and_moves_nothing() -> None:
    decoder = VisionDecoder(FIELD)
    period = 16_666_667
    captures = [10.0 + k * period / 1e9 for k in range(40)]
    recv = [RECV0 + 3 * MS + k * period for k in range(40)]
    for k in (5, 12, 13, 14, 15, 30):  # isolated, and four in a row with t_capture = 1e10
        captures[k] = 1e10
    got = feed_camera(decoder, captures, recv)
    assert [k for k, f in enumerate(got) if f is None] == [5, 12, 13, 14, 15, 30]
    assert decoder.rejections == {"implausible_time": 6}
    assert decoder.accepted["camera_restart"] == 0
    # every real frame keeps its receive time as its stamp: the clock did not move
    assert all(f.stamp_ns == f.t_recv_ns for f in got if f is not None)
    assert decoder.clocks[0].offset_ns == RECV0 + 3 * MS - 10 * 10**9
    # a capture time just ahead of the clock (more than vision.clock_tolerance_ms) too
    ahead = feed_camera(decoder, [captures[-1] + period / 1e9 + 0.05], [recv[-1] + period])
    assert ahead == [None] and decoder.rejections["implausible_time"] == 7


def test_a_restarted_camera_is_followed_after_time_reset_frames() -> None:
    decoder = VisionDecoder(FIELD, DecoderLimits(time_reset_frames=4))
    period = 16_666_667
    before = [1.8e9 + k * period / 1e9 for k in range(10)]  # unix seconds
    after = [-1.0 + k * period / 1e9 for k in range(10)]  # a simulator restarted at -1.0 s
    recv = [RECV0 + k * period for k in range(22)]
    # two stray frames first (the same time twice: not a clock), then the new clock
    got = feed_camera(decoder, [*before, 1.0, 1.0, *after], recv)
    assert all(got[:10])
    assert got[10:15] == [None] * 5  # the strays, then three of the four that agree
    assert all(got[15:])
    assert decoder.rejections == {"implausible_time": 5}
    assert decoder.accepted["camera_restart"] == 1
    assert all(f.stamp_ns == f.t_recv_ns for f in got if f is not None)


def test_a_camera_restarted_a_little_back_in_time_is_followed_too() -> None:
    decoder = VisionDecoder(FIELD)  # vision.time_reset_frames = 5
    period = 16_666_667
    captures = [10.0 + k * period / 1e9 for k in range(10)]
    captures += [9.5 + k * period / 1e9 for k in range(10)]  # plausible, but older
    got = feed_camera(decoder, captures, [RECV0 + k * period for k in range(20)])
    assert all(got[:10]) and got[10:14] == [None] * 4 and all(got[14:])
    assert decoder.rejections == {"time_went_back": 4}
    assert decoder.accepted["camera_restart"] == 1


def test_a_backlog_keeps_its_capture_spacing() -> None:
    decoder = VisionDecoder(FIELD)  # vision.delay_jitter_ms = 10
    period = 16_666_667
    captures = [10.0 + k * period / 1e9 for k in range(30)]
    recv = [RECV0 + 2 * MS + k * period for k in range(30)]
    for k in range(10, 27):  # a stall: frames 10-26 arrive 1 us apart, just before frame 27
        recv[k] = recv[27] - (27 - k) * 1000
    got = feed_camera(decoder, captures, recv)
    assert all(got) and not decoder.rejections
    stamps = [f.stamp_ns for f in got if f is not None]
    assert stamps[:10] == recv[:10] and stamps[27:] == recv[27:]
    # late frames: capture time on the camera's clock plus the jitter allowance, 10 ms
    for k in range(10, 27):
        assert stamps[k] == RECV0 + 2 * MS + k * period + 10 * MS
    # delayed beyond vision.max_delay_ms (1 s): implausible
    assert feed_camera(decoder, [captures[-1] + 0.02], [recv[-1] + 1100 * MS]) == [None]


def test_absurd_geometry_is_rejected() -> None:
    decoder = VisionDecoder(FIELD)
    packet = wrap_pb.SSL_WrapperPacket()
    packet.ParseFromString(encode_geometry(FIELD))
    packet.geometry.field.field_length = -5
    assert decoder.decode(packet.SerializeToString(), 1) == []
    assert decoder.rejections == {"bad_geometry": 1}
    assert decoder.field == FIELD


# ---------------------------------------------------------------------------------------------
# Properties: nothing raises, nothing invalid comes out.


def check_valid(out: list[VisionFrame], decoder: VisionDecoder) -> None:
    for f in out:
        if isinstance(f, GeometryFrame):
            g = f.field
            values = (g.length, g.width, g.penalty_depth, g.penalty_width, g.boundary_width)
            assert all(math.isfinite(v) and v >= 0 for v in values)
            assert 0 < g.penalty_depth < g.length / 2 and 0 < g.penalty_width < g.width
            continue
        assert 0 <= f.camera_id <= 31 and abs(f.t_capture_ns) <= 1e20
        assert f.stamp_ns <= f.t_recv_ns
        area = decoder.field.outer_area()
        margin = decoder.limits.outside_margin_mm
        for robots in (f.blue, f.yellow):
            assert len({r.id for r in robots}) == len(robots)
            for r in robots:
                assert 0 <= r.id <= 15
                assert math.isfinite(r.x) and math.isfinite(r.y) and area.contains(r.x, r.y, margin)
                assert 0.0 <= r.confidence <= 1.0
                assert r.orientation is None or -math.pi <= r.orientation < math.pi
        for b in f.balls:
            assert math.isfinite(b.x) and area.contains(b.x, b.y, margin)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_arbitrary_bytes_never_raise(data: bytes) -> None:
    decoder = VisionDecoder(FIELD)
    check_valid(decoder.decode(data, 0), decoder)


absurd = st.one_of(
    st.floats(width=32),
    st.sampled_from([0.0, math.nan, math.inf, -math.inf, 1e30, -1e30, 6000.0, -4800.0]),
)
GOOD_ROBOT = {"robot_id": 1, "x": 1.0, "y": 2.0, "confidence": 1.0, "pixel_x": 0.0, "pixel_y": 0.0}
robot_st = st.fixed_dictionaries(
    {"confidence": absurd, "x": absurd, "y": absurd, "pixel_x": absurd, "pixel_y": absurd},
    optional={"robot_id": st.integers(0, 1000), "orientation": absurd},
)
ball_st = st.fixed_dictionaries(
    {"confidence": absurd, "x": absurd, "y": absurd, "pixel_x": absurd, "pixel_y": absurd}
)
frame_st = st.fixed_dictionaries(
    {
        "frame_number": st.integers(0, 2**32 - 1),
        "t_capture": st.one_of(st.floats(), st.floats(0, 20)),
        "t_sent": st.one_of(st.floats(), st.floats(0, 20)),
        "camera_id": st.integers(0, 40),
        "robots_blue": st.lists(robot_st, max_size=6),
        "robots_yellow": st.lists(
            st.one_of(
                robot_st,
                st.just(
                    {
                        "robot_id": 1,
                        "x": 1.0,
                        "y": 2.0,
                        "confidence": 1.0,
                        "pixel_x": 0.0,
                        "pixel_y": 0.0,
                    }
                ),
            ),
            max_size=6,
        ),
        "balls": st.lists(ball_st, max_size=3),
    }
)
geometry_st = st.fixed_dictionaries(
    {
        "field_length": st.integers(-(2**31), 2**31 - 1),
        "field_width": st.sampled_from([9000, 0, -1, 2**31 - 1]),
        "goal_width": st.integers(-10, 20000),
        "goal_depth": st.integers(-10, 3000),
        "boundary_width": st.integers(-10, 6000),
    },
    optional={
        "penalty_area_depth": st.integers(-(2**31), 2**31 - 1),
        "penalty_area_width": st.integers(-10, 20000),
        "ball_radius": absurd,
        "max_robot_radius": absurd,
    },
)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(frame_st, geometry_st), min_size=1, max_size=8))
def test_absurd_packets_never_raise_and_never_pass_invalid_values(
    packets: list[dict[str, Any]],
) -> None:
    decoder = VisionDecoder(FIELD)
    for i, content in enumerate(packets):
        packet = wrap_pb.SSL_WrapperPacket()
        if "camera_id" in content:
            packet.detection.CopyFrom(det_pb.SSL_DetectionFrame(**content))
        else:
            packet.geometry.field.CopyFrom(geo_pb.SSL_GeometryFieldSize(**content))
        out = decoder.decode(packet.SerializePartialToString(), i)
        check_valid(out, decoder)
    # every packet was either accepted or counted
    accepted = decoder.accepted["detection"] + decoder.accepted["geometry"]
    assert accepted + sum(decoder.rejections.values()) >= len(packets)
