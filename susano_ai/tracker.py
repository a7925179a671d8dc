"""The tracked world: camera frames in, ``predict(t_ns) -> WorldState`` out (pure).

One filter per robot (team colour, id) and one for the ball, fed by every camera: a robot in the
overlap of two cameras is one robot with two measurements. Each filter is a constant-velocity
Kalman filter, run as independent 2-state (position, velocity) filters per axis in plain floats
(x, y in mm and the orientation in rad with wrapped innovations); that is exact for a diagonal
measurement noise and several times faster than numpy for 2x2 matrices. The x and y filters always
have the same covariance, so it is kept once. Process noise is a
piecewise-constant white acceleration (``robot_accel_noise``, ``ball_accel_noise``).

Measurements are stamped with the frame's ``stamp_ns``, on the injected clock the tick uses: the
receive time, or for a frame that arrived late (a backlog after a stall) its capture time on its
camera's estimated clock (the decoder sets it, see susano_ai/sourceclock.py), so a backlog keeps
its true spacing; the cameras' own clocks are never mixed. ``last_seen_ns`` is such a stamp.
Gating: a detection further than ``merge_distance_mm`` + speed x time from a robot's
prediction is an outlier (a ghost); ``outlier_resets`` outliers in a row restart the filter at
the new place (a robot that was moved by hand). The ball takes, per camera frame, the detection
nearest to its prediction. Anything unseen for ``forget_s`` is dropped.

Filters live in SSL-Vision's frame; :meth:`Tracker.predict` normalises the output to the project
frame (own team by ``team.color``; everything turned by 180 degrees when ``side == "positive"``
so the own goal is at negative x).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import replace

from .field import FieldGeometry
from .settings import Side, TeamColor, TeamSettings, TrackerSettings
from .units import s_to_ns
from .vision.frames import CameraFrame, DetectedBall, GeometryFrame
from .world import BallState, RobotState, WorldState

_TWO_PI = 2.0 * math.pi
# Speeds used to widen the gates with the time since the last measurement (mm/s).
_ROBOT_GATE_SPEED = 6000.0
_BALL_GATE_SPEED = 12000.0
# Initial velocity uncertainty of a new filter (mm/s, rad/s).
_INIT_SPEED_SD = 3000.0
_INIT_OMEGA_SD = 10.0
_NEVER_NS = 2**63  # later than any time
_PI = math.pi
# A filter's noise: the process noise of position and angle, the measurement noise of position
# and angle (q, qa, r, ra), as :meth:`_Track.measure` takes it.
_Noise = tuple[float, float, float, float]


def _wrap(angle: float) -> float:
    return (angle + _PI) % _TWO_PI - _PI


class _Axis:
    """A 1-D constant-velocity Kalman filter: state (p, v), covariance (pp, pv, vv)."""

    __slots__ = ("p", "pp", "pv", "v", "vv")

    def __init__(self, p: float, r: float, v_var: float) -> None:
        self.p = p
        self.v = 0.0
        self.pp = r
        self.pv = 0.0
        self.vv = v_var

    def advance(self, dt: float, q: float) -> None:
        if dt <= 0.0:
            return
        dt2 = dt * dt
        self.p += self.v * dt
        self.pp += 2.0 * dt * self.pv + dt2 * self.vv + q * dt2 * dt2 * 0.25
        self.pv += dt * self.vv + q * dt2 * dt * 0.5
        self.vv += q * dt2

    def correct(self, innovation: float, r: float) -> None:
        s = self.pp + r
        k0 = self.pp / s
        k1 = self.pv / s
        self.p += k0 * innovation
        self.v += k1 * innovation
        self.vv -= k1 * self.pv
        self.pv *= 1.0 - k0
        self.pp *= 1.0 - k0


class _Track:
    """One robot's or the ball's filter: x and y share one covariance (pp, pv, vv). Both axes
    start with the same, advance with the same time step and noise and are corrected with the
    same measurement noise, so their covariances are always equal: it is kept, and computed,
    once (a third of the filter's arithmetic, which runs for every detection)."""

    __slots__ = (
        "a",
        "has_angle",
        "last_seen_ns",
        "outliers",
        "pp",
        "pv",
        "px",
        "py",
        "t_ns",
        "vv",
        "vx",
        "vy",
    )

    def __init__(self, x: float, y: float, angle: float | None, t_ns: int, r: float, ra: float):
        self.px = x
        self.py = y
        self.vx = 0.0
        self.vy = 0.0
        self.pp = r
        self.pv = 0.0
        self.vv = _INIT_SPEED_SD**2
        self.a = _Axis(angle if angle is not None else 0.0, ra, _INIT_OMEGA_SD**2)
        self.has_angle = angle is not None
        self.t_ns = t_ns
        self.last_seen_ns = t_ns
        self.outliers = 0

    def measure(self, x: float, y: float, angle: float | None, t_ns: int, noise: _Noise) -> None:
        """One accepted measurement at ``t_ns``: the filter advanced to it (x and y as
        :meth:`_Axis.advance` does, at once), the position corrected (:meth:`_Axis.correct`
        for x and y at once), the angle corrected with its innovation wrapped (or started,
        the first time there is one). One method: it runs for every detection of every
        camera."""
        q, qa, r, ra = noise
        dt = (t_ns - self.t_ns) * 1e-9
        a = self.a
        if dt > 0.0:  # advance
            dt2 = dt * dt
            pv, vv = self.pv, self.vv
            self.px += self.vx * dt
            self.py += self.vy * dt
            self.pp += 2.0 * dt * pv + dt2 * vv + q * dt2 * dt2 * 0.25
            self.pv = pv + (dt * vv + q * dt2 * dt * 0.5)
            self.vv = vv + q * dt2
            a.advance(dt, qa)
            a.p = (a.p + _PI) % _TWO_PI - _PI  # _wrap
            self.t_ns = t_ns
        # correct
        pp, pv = self.pp, self.pv
        s = pp + r
        k0 = pp / s
        k1 = pv / s
        ix = x - self.px
        iy = y - self.py
        self.px += k0 * ix
        self.vx += k1 * ix
        self.py += k0 * iy
        self.vy += k1 * iy
        self.vv -= k1 * pv
        self.pv = pv * (1.0 - k0)
        self.pp = pp * (1.0 - k0)
        if angle is not None:
            if self.has_angle:
                a.correct((angle - a.p + _PI) % _TWO_PI - _PI, ra)  # the innovation, wrapped
                a.p = (a.p + _PI) % _TWO_PI - _PI
            else:
                self.a = _Axis(angle, ra, _INIT_OMEGA_SD**2)
                self.has_angle = True
        self.outliers = 0
        if t_ns > self.last_seen_ns:
            self.last_seen_ns = t_ns

    def distance_to(self, x: float, y: float, t_ns: int) -> float:
        dt = max(0.0, (t_ns - self.t_ns) * 1e-9)
        return math.hypot(self.px + self.vx * dt - x, self.py + self.vy * dt - y)


def side_from_referee(color: TeamColor, blue_team_on_positive_half: bool) -> Side:
    """Our side given the game controller's ``blue_team_on_positive_half``."""
    ours_positive = blue_team_on_positive_half == (color == "blue")
    return "positive" if ours_positive else "negative"


class Tracker:
    def __init__(self, team: TeamSettings, tracker: TrackerSettings, field: FieldGeometry) -> None:
        self.team = team
        self.settings = tracker
        self.field = field
        self.counts: Counter[str] = Counter()
        self._robots: dict[tuple[str, int], _Track] = {}
        self._ball: _Track | None = None
        self._r = tracker.position_noise_mm**2
        self._ra = tracker.orientation_noise_rad**2
        self._q = (tracker.robot_accel_noise * 1000.0) ** 2
        self._qa = tracker.robot_angular_accel_noise**2
        self._qb = (tracker.ball_accel_noise * 1000.0) ** 2
        self._robot_noise: _Noise = (self._q, self._qa, self._r, self._ra)
        self._ball_noise: _Noise = (self._qb, 0.0, self._r, self._ra)
        self._forget_ns = s_to_ns(tracker.forget_s)
        # No robot's last_seen_ns is below this (it only grows; a new filter lowers it).
        self._seen_floor_ns = _NEVER_NS

    # -- inputs ----------------------------------------------------------------------------

    def set_side(self, side: Side) -> None:
        """Which half holds our goal (e.g. after a referee side change)."""
        if side != self.team.side:
            self.team = replace(self.team, side=side)

    def update_geometry(self, geometry: GeometryFrame | FieldGeometry) -> None:
        self.field = geometry.field if isinstance(geometry, GeometryFrame) else geometry

    def update(self, frame: CameraFrame) -> None:
        t = frame.stamp_ns
        self._forget(t)
        for color, robots in (("yellow", frame.yellow), ("blue", frame.blue)):
            for robot in robots:
                self._update_robot((color, robot.id), robot.x, robot.y, robot.orientation, t)
        if frame.balls:
            self._update_ball(frame.balls, t)

    def _update_robot(
        self, key: tuple[str, int], x: float, y: float, angle: float | None, t: int
    ) -> None:
        track = self._robots.get(key)
        if track is None:
            self._robots[key] = _Track(x, y, angle, t, self._r, self._ra)
            self._seen_floor_ns = min(self._seen_floor_ns, t)
            return
        gate = self.settings.merge_distance_mm + _ROBOT_GATE_SPEED * max(
            0.0, (t - track.last_seen_ns) * 1e-9
        )
        if track.distance_to(x, y, t) > gate:
            track.outliers += 1
            self.counts["robot_outlier"] += 1
            if track.outliers >= self.settings.outlier_resets:
                self._robots[key] = _Track(x, y, angle, t, self._r, self._ra)
                self._seen_floor_ns = min(self._seen_floor_ns, t)
                self.counts["robot_reset"] += 1
            return
        track.measure(x, y, angle, t, self._robot_noise)

    def _update_ball(self, balls: tuple[DetectedBall, ...], t: int) -> None:
        track = self._ball
        if track is None:
            best = max(balls, key=lambda b: b.confidence)
            self._ball = _Track(best.x, best.y, None, t, self._r, self._ra)
            return
        nearest = min(balls, key=lambda b: track.distance_to(b.x, b.y, t))
        gate = self.settings.merge_distance_mm + _BALL_GATE_SPEED * max(
            0.0, (t - track.last_seen_ns) * 1e-9
        )
        if track.distance_to(nearest.x, nearest.y, t) > gate:
            track.outliers += 1
            self.counts["ball_outlier"] += 1
            if track.outliers >= self.settings.outlier_resets:
                best = max(balls, key=lambda b: b.confidence)
                self._ball = _Track(best.x, best.y, None, t, self._r, self._ra)
                self.counts["ball_reset"] += 1
            return
        track.measure(nearest.x, nearest.y, None, t, self._ball_noise)

    def _forget(self, t: int) -> None:
        limit = t - self._forget_ns
        if limit > self._seen_floor_ns:  # else no robot can be stale: skip the scan
            stale = [key for key, track in self._robots.items() if track.last_seen_ns < limit]
            for key in stale:
                del self._robots[key]
            self._seen_floor_ns = min(
                (track.last_seen_ns for track in self._robots.values()), default=_NEVER_NS
            )
        if self._ball is not None and self._ball.last_seen_ns < limit:
            self._ball = None

    # -- output ----------------------------------------------------------------------------

    def predict(self, t_ns: int) -> WorldState:
        """The world extrapolated to ``t_ns`` in the project frame."""
        limit = t_ns - self._forget_ns
        flip = self.team.side == "positive"
        own_color = self.team.color
        own: list[RobotState] = []
        opponents: list[RobotState] = []
        for (color, rid), track in self._robots.items():
            if track.last_seen_ns < limit:
                continue
            state = self._robot_state(rid, track, t_ns, flip)
            (own if color == own_color else opponents).append(state)
        own.sort(key=lambda r: r.id)
        opponents.sort(key=lambda r: r.id)
        ball = None
        if self._ball is not None and self._ball.last_seen_ns >= limit:
            ball = self._ball_state(self._ball, t_ns, flip)
        return WorldState(
            t_ns=t_ns, own=tuple(own), opponents=tuple(opponents), ball=ball, field=self.field
        )

    @staticmethod
    def _robot_state(rid: int, track: _Track, t_ns: int, flip: bool) -> RobotState:
        dt = (t_ns - track.t_ns) * 1e-9
        x = track.px + track.vx * dt
        y = track.py + track.vy * dt
        vx = track.vx * 1e-3
        vy = track.vy * 1e-3
        omega = track.a.v if track.has_angle else 0.0
        theta = track.a.p + omega * dt if track.has_angle else 0.0
        if flip:
            x, y, vx, vy, theta = -x, -y, -vx, -vy, theta + math.pi
        # positional (id, x, y, theta, vx, vy, omega, last_seen_ns): cheaper than keywords
        return RobotState(rid, x, y, _wrap(theta), vx, vy, omega, track.last_seen_ns)

    @staticmethod
    def _ball_state(track: _Track, t_ns: int, flip: bool) -> BallState:
        dt = (t_ns - track.t_ns) * 1e-9
        x = track.px + track.vx * dt
        y = track.py + track.vy * dt
        vx = track.vx * 1e-3
        vy = track.vy * 1e-3
        if flip:
            x, y, vx, vy = -x, -y, -vx, -vy
        return BallState(x=x, y=y, vx=vx, vy=vy, last_seen_ns=track.last_seen_ns)

    def tracked(self) -> int:
        """How many robots have a filter (seen within ``forget_s`` of the last frame)."""
        return len(self._robots)
