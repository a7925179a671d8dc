"""What the embedded vision source's cameras see: SSL-Vision packets for given robot and ball
positions (pure: values in, bytes out; seeded noise).

:func:`camera_grid` splits the field into N overlapping camera views, :func:`build_frames` makes
one ``SSL_WrapperPacket`` per camera for one instant, and :class:`FrameBuilder` adds per-camera
frame numbers and a geometry packet (with the penalty-area sizes) once per
``geometry_period_s``. :func:`demo_scene` is a scripted scene for demos and tests. The embedded
simulator drives the builder with its own physics; ``susano_ai.vision.publisher`` is the thin
asyncio edge that sends the packets on multicast.

A ball in the air is reported as SSL-Vision reports it: one camera cannot see height, so it puts
the ball where the ray from the camera through the ball meets the plane of a ball lying on the
carpet. Each camera hangs ``camera_height_mm`` above the centre of its share of the field, so two
cameras that both see a chipped ball report it at two different places; a ball on the ground is
reported where it is. The detection's ``z`` stays 0, as SSL-Vision sends it.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass

from ..field import FieldGeometry, Rect
from ..units import ms_to_ns, s_to_ns
from .codec import encode_detection, encode_geometry
from .frames import CameraFrame, DetectedBall, DetectedRobot

# (id, x mm, y mm, orientation rad) in SSL-Vision's frame.
RobotPose = tuple[int, float, float, float]


@dataclass(frozen=True, slots=True)
class Scene:
    """What the cameras look at, in SSL-Vision's frame (mm, rad)."""

    blue: tuple[RobotPose, ...] = ()
    yellow: tuple[RobotPose, ...] = ()
    ball: tuple[float, float] | None = None
    ball_z: float = 0.0  # height of the ball's bottom above the carpet (mm)


@dataclass(frozen=True, slots=True)
class CameraModel:
    """One camera: it reports what lies inside ``view`` (its share of the field plus overlap),
    looking down from ``height`` mm above ``centre`` (default: the centre of ``view``)."""

    camera_id: int
    view: Rect
    centre: tuple[float, float] | None = None
    height: float = 4000.0

    def sees(self, x: float, y: float) -> bool:
        return self.view.contains(x, y)

    def project(self, x: float, y: float, z: float, radius: float) -> tuple[float, float] | None:
        """Where this camera reports a ball whose bottom is ``z`` above the carpet: the ray from
        the camera through the ball's centre meets the plane of a lying ball's centre (None: the
        ball is at or above the camera)."""
        if z <= 0.0:
            return x, y
        cx, cy = self.centre or (
            (self.view.x_min + self.view.x_max) / 2.0,
            (self.view.y_min + self.view.y_max) / 2.0,
        )
        above = self.height - radius - z
        if above <= 0.0:
            return None
        k = (self.height - radius) / above
        return cx + (x - cx) * k, cy + (y - cy) * k


def camera_grid(
    field: FieldGeometry, count: int = 4, overlap_mm: float = 400.0, height_mm: float = 4000.0
) -> tuple[CameraModel, ...]:
    """``count`` cameras in a grid over the field and its boundary, neighbours overlapping by
    ``overlap_mm`` (an even count of 4 or more makes two rows; otherwise one row), each
    ``height_mm`` above the centre of its cell."""
    if count < 1:
        raise ValueError("at least one camera is needed")
    rows = 2 if count >= 4 and count % 2 == 0 else 1
    cols = count // rows
    area = field.outer_area()
    width = (area.x_max - area.x_min) / cols
    height = (area.y_max - area.y_min) / rows
    half = overlap_mm / 2.0
    cameras: list[CameraModel] = []
    for row in range(rows):
        for col in range(cols):
            x0 = area.x_min + col * width
            y0 = area.y_min + row * height
            view = Rect(
                x0 - (half if col > 0 else 0.0),
                x0 + width + (half if col < cols - 1 else 0.0),
                y0 - (half if row > 0 else 0.0),
                y0 + height + (half if row < rows - 1 else 0.0),
            )
            centre = (x0 + width / 2.0, y0 + height / 2.0)
            cameras.append(CameraModel(len(cameras), view, centre, height_mm))
    return tuple(cameras)


def _seen(
    camera: CameraModel,
    poses: tuple[RobotPose, ...],
    rng: random.Random,
    noise_mm: float,
    noise_rad: float,
) -> tuple[DetectedRobot, ...]:
    out = []
    for rid, x, y, theta in poses:
        if camera.sees(x, y):
            out.append(
                DetectedRobot(
                    id=rid,
                    x=x + rng.gauss(0.0, noise_mm),
                    y=y + rng.gauss(0.0, noise_mm),
                    orientation=math.remainder(theta + rng.gauss(0.0, noise_rad), math.tau),
                    confidence=0.9 + 0.1 * rng.random(),
                )
            )
    return tuple(out)


def build_frames(
    cameras: Sequence[CameraModel],
    scene: Scene,
    t_capture_ns: int,
    frame_numbers: Sequence[int],
    rng: random.Random,
    *,
    noise_mm: float = 2.0,
    noise_rad: float = 0.01,
    latency_ns: int = 0,
    ball_radius: float = 21.5,
) -> list[bytes]:
    """One detection packet per camera for the scene at ``t_capture_ns``, with Gaussian noise
    drawn from ``rng`` independently per camera (a robot in an overlap is reported twice; a
    ball in the air at the place each camera projects it to)."""
    packets = []
    for camera, number in zip(cameras, frame_numbers, strict=True):
        balls: tuple[DetectedBall, ...] = ()
        seen = None
        if scene.ball is not None:
            seen = camera.project(scene.ball[0], scene.ball[1], scene.ball_z, ball_radius)
        if seen is not None and camera.sees(*seen):
            bx, by = seen
            balls = (
                DetectedBall(
                    x=bx + rng.gauss(0.0, noise_mm),
                    y=by + rng.gauss(0.0, noise_mm),
                    confidence=0.8 + 0.2 * rng.random(),
                ),
            )
        frame = CameraFrame(
            camera_id=camera.camera_id,
            frame_number=number,
            t_capture_ns=t_capture_ns,
            t_sent_ns=t_capture_ns + latency_ns,
            t_recv_ns=0,
            balls=balls,
            yellow=_seen(camera, scene.yellow, rng, noise_mm, noise_rad),
            blue=_seen(camera, scene.blue, rng, noise_mm, noise_rad),
        )
        packets.append(encode_detection(frame))
    return packets


class FrameBuilder:
    """Per-camera frame numbers, seeded noise and a geometry packet once per period (pure)."""

    def __init__(
        self,
        field: FieldGeometry,
        *,
        cameras: int = 4,
        overlap_mm: float = 400.0,
        noise_mm: float = 2.0,
        noise_rad: float = 0.01,
        seed: int = 0,
        geometry_period_s: float = 1.0,
        latency_ms: float = 0.0,
        camera_height_mm: float = 4000.0,
    ) -> None:
        self.field = field
        self.cameras = camera_grid(field, cameras, overlap_mm, camera_height_mm)
        self.noise_mm = noise_mm
        self.noise_rad = noise_rad
        self.rng = random.Random(seed)
        self.geometry_period_ns = s_to_ns(geometry_period_s)
        self.latency_ns = ms_to_ns(latency_ms)
        self._frame_numbers = [0] * len(self.cameras)
        self._next_geometry_ns: int | None = None
        self._geometry = encode_geometry(field, penalty=True)

    def build(self, t_capture_ns: int, scene: Scene) -> list[bytes]:
        """The packets of one instant: geometry first when it is due, then one per camera."""
        packets = []
        if self._next_geometry_ns is None or t_capture_ns >= self._next_geometry_ns:
            packets.append(self._geometry)
            self._next_geometry_ns = t_capture_ns + self.geometry_period_ns
        packets += build_frames(
            self.cameras,
            scene,
            t_capture_ns,
            self._frame_numbers,
            self.rng,
            noise_mm=self.noise_mm,
            noise_rad=self.noise_rad,
            latency_ns=self.latency_ns,
            ball_radius=self.field.ball_radius,
        )
        self._frame_numbers = [n + 1 for n in self._frame_numbers]
        return packets


def demo_scene(t: float) -> Scene:
    """A scripted scene for demos and tests: blue robots circling in the negative half, yellow
    robots sweeping across the positive half, the ball on an ellipse through the centre."""
    blue = []
    for i in range(6):
        phase = t * 0.6 + i * math.tau / 6.0
        x = -2500.0 + 1500.0 * math.cos(phase)
        y = 1500.0 * math.sin(phase)
        blue.append((i, x, y, math.remainder(phase + math.pi / 2.0, math.tau)))
    yellow = []
    for i in range(6):
        x = 1000.0 + 700.0 * i
        y = 3000.0 * math.sin(t * 0.8 + i)
        yellow.append((i, x, y, math.pi))
    ball = (2000.0 * math.sin(t * 0.5), 1000.0 * math.sin(t * 1.0))
    return Scene(blue=tuple(blue), yellow=tuple(yellow), ball=ball)
