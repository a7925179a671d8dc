"""SSL-Vision ``SSL_WrapperPacket`` bytes <-> the project's vision dataclasses.

:class:`VisionDecoder` is pure (no I/O, no clock): it takes bytes plus their receive time and
returns :class:`CameraFrame` / :class:`GeometryFrame` values in SSL-Vision's frame and colours
(mm, rad, ns). Everything it cannot trust is dropped and counted in ``decoder.rejections`` by
reason (see docs/vision.md):

- ``undecodable``: not a protobuf ``SSL_WrapperPacket``.
- ``missing_required``: a frame, robot or ball lacks a field the decoder needs
  (robots: ``robot_id``, ``x``, ``y``, ``confidence``).
- ``non_finite``: NaN or infinity in a position, orientation, confidence or time.
- ``outside_field``: a robot or ball further than ``outside_margin_mm`` outside field + boundary.
- ``bad_robot_id``: robot id outside 0-15.
- ``duplicate_id``: the same id twice in one colour of one camera frame (every copy is dropped).
- ``bad_camera_id``: camera id above 31.
- ``bad_time``: capture or send time beyond +-1e11 s (not a time).
- ``implausible_time``: a capture time far from its camera's clock (estimated from the camera's
  least delayed recent frame, :mod:`susano_ai.sourceclock`): ahead of it by more than
  ``clock_tolerance_ns`` or delayed by more than ``max_delay_ns`` (a spoofed or damaged time, or a
  camera whose clock jumped). Dropped whole; it never moves the clock.
- ``time_went_back``: a frame not newer than the last accepted one of its camera (a repeat, a
  reordered datagram). Dropped whole.
- Either kind, ``time_reset_frames`` in a row that agree on a new clock (times increasing, offsets
  within ``clock_tolerance_ns``): the camera restarted; the last of them is accepted and the
  camera followed on its new clock (``accepted["camera_restart"]``).
- ``bad_geometry``: a geometry packet with impossible sizes.
- ``geometry_mismatch``: a geometry packet whose field differs from the configured profile by
  more than ``geometry_tolerance`` (a fraction) in length, width, goal width or penalty area.

Every accepted detection frame carries ``t_stamp_ns``, the time the tracker stamps it with: its
receive time, but no later than its capture time on the camera's clock plus ``delay_jitter_ns``
(a backlog keeps the spacing of its capture times; a steady feed keeps its receive times).

Robots and balls are rejected one by one; a frame is dropped whole only for frame-level problems.
The ``encode_*`` functions build packets (for tests and the embedded vision source).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace

from google.protobuf.message import DecodeError

from ..field import FieldGeometry
from ..proto import ssl_vision_detection_pb2 as det_pb
from ..proto import ssl_vision_geometry_pb2 as geo_pb
from ..proto import ssl_vision_wrapper_pb2 as wrap_pb
from ..sourceclock import OK, ClockLimits, SourceClock
from ..units import ms_to_ns, s_to_ns
from .frames import CameraFrame, DetectedBall, DetectedRobot, GeometryFrame

MAX_ROBOT_ID = 15
MAX_CAMERA_ID = 31
# Largest time magnitude accepted (s; year 5138): SSL-Vision sends unix seconds, simulators their
# own time (which may start below zero). Whether a time fits its camera is the clock's question.
MAX_TIME_S = 1e11
# Geometry sanity limits (mm).
MAX_FIELD_MM = 50000
MAX_BOUNDARY_MM = 5000

VisionFrame = CameraFrame | GeometryFrame

REJECTION_REASONS = (
    "undecodable",
    "missing_required",
    "non_finite",
    "outside_field",
    "bad_robot_id",
    "duplicate_id",
    "bad_camera_id",
    "bad_time",
    "implausible_time",
    "time_went_back",
    "bad_geometry",
    "geometry_mismatch",
)


@dataclass(frozen=True, slots=True)
class DecoderLimits:
    """What the decoder accepts (from VisionSettings; times in ns)."""

    outside_margin_mm: float = 500.0
    time_reset_frames: int = 5
    clock_tolerance_ns: int = ms_to_ns(20.0)
    max_delay_ns: int = ms_to_ns(1000.0)
    delay_jitter_ns: int = ms_to_ns(10.0)
    geometry_tolerance: float = 0.1

    def clock(self) -> ClockLimits:
        return ClockLimits(
            early_ns=self.clock_tolerance_ns,
            late_ns=self.max_delay_ns,
            reset_count=self.time_reset_frames,
        )


_PI = math.pi
_TWO_PI = 2.0 * math.pi


def _unit(value: float) -> float:
    """A finite ``value`` clamped to [0, 1] (as ``min(max(value, 0.0), 1.0)``, -0.0 kept)."""
    return 0.0 if value < 0.0 else (1.0 if value > 1.0 else value)


class VisionDecoder:
    """Decodes SSL-Vision packets; remembers only each camera's clock and the last geometry."""

    def __init__(self, fallback: FieldGeometry, limits: DecoderLimits | None = None) -> None:
        self.fallback = fallback
        self.field = fallback
        self.limits = limits or DecoderLimits()
        self.rejections: Counter[str] = Counter()
        self.accepted: Counter[str] = Counter()
        self.clocks: dict[int, SourceClock] = {}
        self._bounds_key: tuple[FieldGeometry, DecoderLimits] | None = None
        self._bounds_value = (0.0, 0.0, 0.0, 0.0)

    def _bounds(self) -> tuple[float, float, float, float]:
        """Where a detection may be: the field's outer area grown by ``outside_margin_mm``, as
        ``(x_lo, x_hi, y_lo, y_hi)`` (the sums ``Rect.contains`` makes), for the current field
        and limits; computed again only when either is replaced."""
        field, limits = self.field, self.limits
        key = self._bounds_key
        if key is None or key[0] is not field or key[1] is not limits:
            area = field.outer_area()
            m = limits.outside_margin_mm
            self._bounds_value = (area.x_min - m, area.x_max + m, area.y_min - m, area.y_max + m)
            self._bounds_key = (field, limits)
        return self._bounds_value

    def decode(self, data: bytes, t_recv_ns: int) -> list[VisionFrame]:
        packet = wrap_pb.SSL_WrapperPacket()
        try:
            packet.ParseFromString(data)
        except (DecodeError, ValueError, RuntimeError):
            self.rejections["undecodable"] += 1
            return []
        out: list[VisionFrame] = []
        if packet.HasField("geometry"):
            geometry = self._geometry(packet.geometry, t_recv_ns)
            if geometry is not None:
                out.append(geometry)
        if packet.HasField("detection"):
            frame = self._detection(packet.detection, t_recv_ns)
            if frame is not None:
                out.append(frame)
        return out

    # -- detection -------------------------------------------------------------------------

    def _detection(self, d: det_pb.SSL_DetectionFrame, t_recv_ns: int) -> CameraFrame | None:
        reject = self.rejections
        for name in ("frame_number", "t_capture", "t_sent", "camera_id"):
            if not d.HasField(name):
                reject["missing_required"] += 1
                return None
        t_capture, t_sent = d.t_capture, d.t_sent
        if not (math.isfinite(t_capture) and math.isfinite(t_sent)):
            reject["non_finite"] += 1
            return None
        if not (abs(t_capture) <= MAX_TIME_S and abs(t_sent) <= MAX_TIME_S):
            reject["bad_time"] += 1
            return None
        camera = d.camera_id
        if camera > MAX_CAMERA_ID:
            reject["bad_camera_id"] += 1
            return None
        t_capture_ns = s_to_ns(t_capture)
        clock = self.clocks.get(camera)
        if clock is None:
            clock = self.clocks[camera] = SourceClock(self.limits.clock())
        verdict = clock.check(t_capture_ns, t_recv_ns)
        if verdict == OK:
            clock.accept(t_capture_ns, t_recv_ns)
        elif clock.suspect(t_capture_ns, t_recv_ns):
            # A run of frames that agree on a new clock: the camera restarted. Follow it.
            self.accepted["camera_restart"] += 1
        else:
            reject[verdict] += 1
            return None
        x_lo, x_hi, y_lo, y_hi = bounds = self._bounds()
        balls: list[DetectedBall] = []
        for b in d.balls:
            if not (b.HasField("x") and b.HasField("y") and b.HasField("confidence")):
                reject["missing_required"] += 1
                continue
            x, y, conf = b.x, b.y, b.confidence
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(conf)):
                reject["non_finite"] += 1
                continue
            if not (x_lo <= x <= x_hi and y_lo <= y <= y_hi):
                reject["outside_field"] += 1
                continue
            balls.append(DetectedBall(x, y, _unit(conf)))
        self.accepted["detection"] += 1
        return CameraFrame(
            camera_id=camera,
            frame_number=d.frame_number,
            t_capture_ns=t_capture_ns,
            t_sent_ns=s_to_ns(t_sent),
            t_recv_ns=t_recv_ns,
            balls=tuple(balls),
            yellow=self._robots(d.robots_yellow, bounds),
            blue=self._robots(d.robots_blue, bounds),
            t_stamp_ns=clock.stamp(t_capture_ns, t_recv_ns, self.limits.delay_jitter_ns),
        )

    def _robots(
        self,
        robots: Sequence[det_pb.SSL_DetectionRobot],
        bounds: tuple[float, float, float, float],
    ) -> tuple[DetectedRobot, ...]:
        reject = self.rejections
        x_lo, x_hi, y_lo, y_hi = bounds
        isfinite = math.isfinite
        good: dict[int, DetectedRobot] = {}
        duplicates: set[int] = set()
        for r in robots:
            if not (
                r.HasField("robot_id")
                and r.HasField("x")
                and r.HasField("y")
                and r.HasField("confidence")
            ):
                reject["missing_required"] += 1
                continue
            rid, x, y, conf = r.robot_id, r.x, r.y, r.confidence
            orientation: float | None = r.orientation if r.HasField("orientation") else None
            if not (isfinite(x) and isfinite(y) and isfinite(conf)) or (
                orientation is not None and not isfinite(orientation)
            ):
                reject["non_finite"] += 1
                continue
            if rid > MAX_ROBOT_ID:
                reject["bad_robot_id"] += 1
                continue
            if not (x_lo <= x <= x_hi and y_lo <= y <= y_hi):
                reject["outside_field"] += 1
                continue
            if rid in duplicates:
                reject["duplicate_id"] += 1
                continue
            if rid in good:
                del good[rid]
                duplicates.add(rid)
                reject["duplicate_id"] += 2
                continue
            if orientation is not None:
                orientation = (orientation + _PI) % _TWO_PI - _PI  # in [-pi, pi)
            good[rid] = DetectedRobot(rid, x, y, orientation, _unit(conf))
        return tuple(good.values())

    # -- geometry --------------------------------------------------------------------------

    def _geometry(self, g: geo_pb.SSL_GeometryData, t_recv_ns: int) -> GeometryFrame | None:
        if not g.HasField("field"):
            self.rejections["missing_required"] += 1
            return None
        f = g.field
        for name in ("field_length", "field_width", "goal_width", "goal_depth", "boundary_width"):
            if not f.HasField(name):
                self.rejections["missing_required"] += 1
                return None
        field = geometry_from_sizes(f, self.fallback)
        if field is None:
            self.rejections["bad_geometry"] += 1
            return None
        if not agrees_with(field, self.fallback, self.limits.geometry_tolerance):
            self.rejections["geometry_mismatch"] += 1
            return None
        self.field = field
        self.accepted["geometry"] += 1
        return GeometryFrame(t_recv_ns=t_recv_ns, field=field)


def agrees_with(field: FieldGeometry, configured: FieldGeometry, tolerance: float) -> bool:
    """Whether ``field`` is the configured field within ``tolerance`` (a fraction of each size):
    length, width, goal width and the penalty area (the rules let a venue deviate by 10 %)."""
    for name in ("length", "width", "goal_width", "penalty_depth", "penalty_width"):
        want = getattr(configured, name)
        if abs(getattr(field, name) - want) > tolerance * want:
            return False
    return True


def geometry_from_sizes(
    f: geo_pb.SSL_GeometryFieldSize, fallback: FieldGeometry
) -> FieldGeometry | None:
    """A FieldGeometry from a geometry packet's sizes, or None when they are impossible.

    Optional sizes that are absent (grSim sends no penalty area) or implausible come from
    ``fallback``, the configured field profile.
    """
    length, width = f.field_length, f.field_width
    if not (1000 <= length <= MAX_FIELD_MM and 1000 <= width <= MAX_FIELD_MM):
        return None
    if not (0 < f.goal_width < width and 0 <= f.goal_depth <= 2000):
        return None
    if not 0 <= f.boundary_width <= MAX_BOUNDARY_MM:
        return None

    def opt_int(name: str, default: float, lo: float, hi: float) -> float:
        if f.HasField(name):
            value = float(getattr(f, name))
            if lo <= value <= hi:
                return value
        return default

    penalty_depth = opt_int("penalty_area_depth", fallback.penalty_depth, 1.0, length / 2.0)
    penalty_width = opt_int("penalty_area_width", fallback.penalty_width, 1.0, float(width))
    if penalty_depth >= length / 2.0 or penalty_width >= width:  # a fallback that does not fit
        return None
    boundary_goal = opt_int(
        "boundary_width_goal_line", float(f.boundary_width), 0.0, float(MAX_BOUNDARY_MM)
    )
    circle = opt_int("center_circle_radius", fallback.center_circle_radius, 1.0, width / 2.0)
    robot_radius = fallback.robot_radius
    if f.HasField("max_robot_radius") and 10.0 <= f.max_robot_radius <= 500.0:
        robot_radius = float(f.max_robot_radius)
    ball_radius = fallback.ball_radius
    if f.HasField("ball_radius") and 1.0 <= f.ball_radius <= 200.0:
        ball_radius = float(f.ball_radius)
    return replace(
        fallback,
        name="vision",
        length=float(length),
        width=float(width),
        goal_width=float(f.goal_width),
        goal_depth=float(f.goal_depth),
        boundary_width=float(f.boundary_width),
        boundary_width_goal_line=boundary_goal,
        penalty_depth=penalty_depth,
        penalty_width=penalty_width,
        center_circle_radius=circle,
        robot_radius=robot_radius,
        ball_radius=ball_radius,
    )


# ---------------------------------------------------------------------------------------------
# Encoding (tests, the embedded vision source, the simulator)


def _fill_robot(msg: det_pb.SSL_DetectionRobot, r: DetectedRobot) -> None:
    msg.confidence = r.confidence
    msg.robot_id = r.id
    msg.x = r.x
    msg.y = r.y
    if r.orientation is not None:
        msg.orientation = r.orientation
    msg.pixel_x = r.x
    msg.pixel_y = r.y
    msg.height = 150.0


def _fill_detection(msg: det_pb.SSL_DetectionFrame, frame: CameraFrame) -> None:
    msg.frame_number = frame.frame_number
    msg.t_capture = frame.t_capture_ns / 1e9
    msg.t_sent = frame.t_sent_ns / 1e9
    msg.camera_id = frame.camera_id
    for b in frame.balls:
        ball = msg.balls.add()
        ball.confidence = b.confidence
        ball.area = 100
        ball.x = b.x
        ball.y = b.y
        ball.z = 0.0
        ball.pixel_x = b.x
        ball.pixel_y = b.y
    for r in frame.yellow:
        _fill_robot(msg.robots_yellow.add(), r)
    for r in frame.blue:
        _fill_robot(msg.robots_blue.add(), r)


def _fill_geometry(msg: geo_pb.SSL_GeometryData, field: FieldGeometry, penalty: bool) -> None:
    f = msg.field
    f.field_length = round(field.length)
    f.field_width = round(field.width)
    f.goal_width = round(field.goal_width)
    f.goal_depth = round(field.goal_depth)
    f.boundary_width = round(field.boundary_width)
    f.boundary_width_goal_line = round(field.boundary_width_goal_line)
    f.center_circle_radius = round(field.center_circle_radius)
    f.ball_radius = field.ball_radius
    f.max_robot_radius = field.robot_radius
    if penalty:
        f.penalty_area_depth = round(field.penalty_depth)
        f.penalty_area_width = round(field.penalty_width)
    hl, hw = field.half_length, field.half_width
    for name, x1, y1, x2, y2 in (
        ("TopTouchLine", -hl, hw, hl, hw),
        ("BottomTouchLine", -hl, -hw, hl, -hw),
        ("LeftGoalLine", -hl, -hw, -hl, hw),
        ("RightGoalLine", hl, -hw, hl, hw),
        ("HalfwayLine", 0.0, -hw, 0.0, hw),
        ("CenterLine", -hl, 0.0, hl, 0.0),
    ):
        line = f.field_lines.add()
        line.name = name
        line.p1.x, line.p1.y, line.p2.x, line.p2.y = x1, y1, x2, y2
        line.thickness = 10.0
    arc = f.field_arcs.add()
    arc.name = "CenterCircle"
    arc.center.x = 0.0
    arc.center.y = 0.0
    arc.radius = field.center_circle_radius
    arc.a1 = 0.0
    arc.a2 = 2.0 * math.pi
    arc.thickness = 10.0


def encode_wrapper(
    detection: CameraFrame | None = None,
    geometry: FieldGeometry | None = None,
    *,
    penalty: bool = True,
    source: int | None = None,
) -> bytes:
    """``SSL_WrapperPacket`` bytes with a detection frame and/or geometry.

    ``penalty=False`` leaves out the penalty-area sizes (as grSim does); ``source`` is an
    ``SSL_Source`` number, left out when None (as grSim does).
    """
    packet = wrap_pb.SSL_WrapperPacket()
    if detection is not None:
        _fill_detection(packet.detection, detection)
    if geometry is not None:
        _fill_geometry(packet.geometry, geometry, penalty)
    if source is not None:
        packet.source = source  # type: ignore[assignment]
    return packet.SerializeToString()


def encode_detection(frame: CameraFrame, *, source: int | None = None) -> bytes:
    return encode_wrapper(detection=frame, source=source)


def encode_geometry(field: FieldGeometry, *, penalty: bool = True) -> bytes:
    return encode_wrapper(geometry=field, penalty=penalty)


SOURCE_OTHER = wrap_pb.SSL_SOURCE_OTHER
