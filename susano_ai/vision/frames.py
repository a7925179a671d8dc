"""What the vision decoder hands to the tracker: SSL-Vision's content in the project's units.

These are in SSL-Vision's own frame and colours (x, y mm; orientation rad; times ns); the tracker
normalises team colour and playing side. No protobuf type leaves ``susano_ai.vision.codec``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..field import FieldGeometry


@dataclass(frozen=True, slots=True)
class DetectedRobot:
    id: int
    x: float
    y: float
    orientation: float | None
    confidence: float


@dataclass(frozen=True, slots=True)
class DetectedBall:
    x: float
    y: float
    confidence: float


@dataclass(frozen=True, slots=True)
class CameraFrame:
    """One camera's detection frame. ``t_capture_ns`` is SSL-Vision's capture time (the camera's
    clock: unix ns, or a simulator's own time); ``t_recv_ns`` is the receive time on the injected
    clock. ``t_stamp_ns``, set by the decoder, is what the tracker stamps the measurements with,
    on the injected clock: the receive time, or for a frame that arrived late (a backlog after a
    stall) its capture time on the camera's estimated clock (see susano_ai/sourceclock.py);
    None means ``t_recv_ns`` (:attr:`stamp_ns`)."""

    camera_id: int
    frame_number: int
    t_capture_ns: int
    t_sent_ns: int
    t_recv_ns: int
    balls: tuple[DetectedBall, ...]
    yellow: tuple[DetectedRobot, ...]
    blue: tuple[DetectedRobot, ...]
    t_stamp_ns: int | None = None

    @property
    def stamp_ns(self) -> int:
        """The measurement time on the injected clock (``t_stamp_ns``, else ``t_recv_ns``)."""
        return self.t_recv_ns if self.t_stamp_ns is None else self.t_stamp_ns


@dataclass(frozen=True, slots=True)
class GeometryFrame:
    """Field geometry from a vision geometry packet (fields grSim omits come from the profile)."""

    t_recv_ns: int
    field: FieldGeometry
