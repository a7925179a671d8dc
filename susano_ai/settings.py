"""The configuration sections: one frozen dataclass per part of the program.

Every field has a TOML key of the same name under the section's table (``[vision] port = 10006``).
A field without a default is required. :func:`rng` declares a range that the loader checks.
Robot hardware limits (``[robot]``) are kept apart from planner limits (``[planner]``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal


def rng(default: Any, lo: float | None = None, hi: float | None = None) -> Any:
    """A dataclass field with a default and an inclusive range checked at load time."""
    meta: dict[str, float] = {}
    if lo is not None:
        meta["min"] = lo
    if hi is not None:
        meta["max"] = hi
    if isinstance(default, list | dict):
        raise TypeError("use a tuple default")
    return field(default=default, metadata=meta)


TeamColor = Literal["blue", "yellow"]
Side = Literal["negative", "positive"]


@dataclass(frozen=True)
class TeamSettings:
    """Who we are. ``side`` is the half of SSL-Vision's x axis that holds our own goal."""

    color: TeamColor
    side: Side
    keeper_id: int = rng(0, 0, 15)
    # Robot ids this AI commands; empty means every own robot that vision sees.
    robot_ids: tuple[int, ...] = rng((), 0, 15)
    # Follow the game controller's blue_team_on_positive_half when it is sent.
    side_from_referee: bool = True


@dataclass(frozen=True)
class FieldSettings:
    """``profile`` names config/fields/NAME.toml. Vision geometry replaces it unless ``pin``."""

    profile: str = "div-a-2026"
    pin: bool = False


@dataclass(frozen=True)
class VisionSettings:
    group: str = "224.5.23.2"
    port: int = rng(10006, 1, 65535)
    # Address of the local interface to join the group on; 0.0.0.0 lets the kernel choose.
    interface: str = "0.0.0.0"
    # Bounded queue between the receiver and the tick (oldest dropped when full).
    queue_size: int = rng(256, 1, 65536)
    # Positions further than this outside the field plus boundary are rejected (mm).
    outside_margin_mm: float = rng(500.0, 0.0, 10000.0)
    # A camera whose frames go back in time this many times in a row has restarted (accept it).
    time_reset_frames: int = rng(30, 1, 100000)


@dataclass(frozen=True)
class RefereeSettings:
    enabled: bool = True
    group: str = "224.5.23.1"
    port: int = rng(10003, 1, 65535)
    interface: str = "0.0.0.0"
    # A controller whose packets go back in time this many times in a row has restarted.
    time_reset_packets: int = rng(10, 1, 100000)


@dataclass(frozen=True)
class TrackerSettings:
    # A robot or ball not seen for this long is forgotten (s).
    forget_s: float = rng(0.5, 0.01, 10.0)
    # Standard deviation of vision position noise assumed by the filter (mm).
    position_noise_mm: float = rng(2.0, 0.01, 100.0)
    # Standard deviation of vision orientation noise assumed by the filter (rad).
    orientation_noise_rad: float = rng(0.02, 0.0001, 1.0)
    # White-acceleration process noise of the filter (m/s^2).
    # 2 m/s^2 keeps the velocity error at 2 mm noise and 60 Hz under 0.1 m/s (measured in
    # tests/test_tracker.py) while lagging a 3 m/s^2 braking robot by about 0.15 m/s.
    robot_accel_noise: float = rng(2.0, 0.01, 100.0)
    ball_accel_noise: float = rng(10.0, 0.01, 1000.0)
    # Detections of one robot id further apart than this are not merged (mm).
    merge_distance_mm: float = rng(200.0, 1.0, 2000.0)
    # White angular-acceleration process noise of the orientation filter (rad/s^2).
    robot_angular_accel_noise: float = rng(40.0, 0.01, 1000.0)
    # This many outlying detections in a row restart a filter at the new place.
    outlier_resets: int = rng(3, 1, 1000)


@dataclass(frozen=True)
class PlannerSettings:
    """The paper's planner constants (section 2.2 and 3). Distances mm, speeds m/s."""

    r_cr: float = rng(250.0, 1.0, 2000.0)
    e_cr: float = rng(300.0, 1.0, 2000.0)
    pass_width: float = rng(500.0, 0.0, 5000.0)
    virtual_obstacle_inset: float = rng(100.0, 0.0, 1000.0)
    sp0: float = rng(1.2, 0.0, 5.0)
    sp0_cycles: int = rng(5, 0, 100)
    sp_max: float = rng(3.0, 0.0, 6.0)
    sp_min: float = rng(0.01, 0.0, 1.0)
    sp_low: float = rng(0.03, 0.0, 1.0)
    dsp_up: float = rng(0.04, 0.0, 1.0)
    dsp_down: float = rng(0.04, 0.0, 1.0)
    dsp_down_low: float = rng(0.02, 0.0, 1.0)
    stop_distance: float = rng(60.0, 0.0, 1000.0)
    settle_distance: float = rng(20.0, 0.0, 500.0)
    turning_cap: bool = True
    # Rotation toward the goal heading: proportional gain (1/s) and limit (rad/s).
    heading_gain: float = rng(4.0, 0.0, 100.0)
    max_angular: float = rng(6.0, 0.0, 50.0)
    # Keep-out margin around the robot's own defense area when it is not the keeper (mm).
    penalty_margin: float = rng(100.0, 0.0, 1000.0)


@dataclass(frozen=True)
class RobotSettings:
    """The paper's robot (section 2.1): kinematics, compensation and motor model constants."""

    wheel_angles_deg: tuple[float, float, float, float] = (40.0, 140.0, 220.0, 320.0)
    wheel_radius_mm: float = rng(25.0, 1.0, 200.0)
    # Distance from the robot centre to each wheel contact point (mm).
    wheel_distance_mm: float = rng(78.0, 1.0, 300.0)
    # Hardware limits of the robot (distinct from the planner's limits).
    max_speed: float = rng(3.0, 0.0, 10.0)
    max_accel: float = rng(3.0, 0.0, 50.0)
    # Eq. 2 compensation V' = (c0*theta_deg + c1 + c2) * V; off by default for simulated robots.
    compensation: bool = False
    compensation_coeffs: tuple[float, float, float] = (1e-5, 3.05e-3, 0.976)


RadioBackend = Literal["xbee", "sim", "grsim", "none"]


@dataclass(frozen=True)
class RadioSettings:
    backend: RadioBackend = "xbee"
    # Serial device of the XBee; when ``port_file`` names a file, its content is used instead
    # (the embedded simulator writes its emulated XBee's pseudo-terminal path there).
    port: str = "/dev/ttyUSB0"
    port_file: str = ""
    baudrate: int = rng(115200, 1200, 4000000)
    api_mode: int = rng(1, 1, 2)
    # 0xFFFF broadcasts with TX16; any other 64-bit address sends TX64 unicast frames.
    address64: int = rng(0xFFFF, 0, 0xFFFFFFFFFFFFFFFF)
    sim_host: str = "127.0.0.1"
    sim_blue_port: int = rng(10301, 1, 65535)
    sim_yellow_port: int = rng(10302, 1, 65535)
    grsim_host: str = "127.0.0.1"
    grsim_port: int = rng(20011, 1, 65535)
    reopen_min_s: float = rng(0.05, 0.001, 10.0)
    reopen_max_s: float = rng(1.0, 0.001, 60.0)


@dataclass(frozen=True)
class TickSettings:
    period_ms: float = rng(16.0, 1.0, 1000.0)
    # The world is predicted to tick time + this, to cover vision-to-wheel latency (ms).
    command_latency_ms: float = rng(16.0, 0.0, 500.0)
    # Sleep until this long before the deadline, then spin (us). 0 disables spinning.
    spin_us: float = rng(1500.0, 0.0, 20000.0)


@dataclass(frozen=True)
class SafetySettings:
    # No vision frame for this long: every robot is commanded to stop (ms).
    vision_stale_ms: float = rng(100.0, 1.0, 10000.0)
    # Stop frames sent on shutdown (SIGINT / SIGTERM).
    stop_ticks_on_exit: int = rng(10, 1, 1000)
    # Speed cap during STOP and similar commands (m/s); the rules say under 1.5.
    stop_speed: float = rng(1.4, 0.0, 1.5)


@dataclass(frozen=True)
class GoalSettings:
    """Where robots go. ``source`` picks the goal source used at start."""

    source: Literal["formation", "scenario", "idle"] = "formation"
    # A scenario file (same format as the benchmark's) when source = "scenario".
    scenario: str = ""
    # Per game state (halt, stop, running, ...) a list of [x, y] positions, own frame, mm.
    formations: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class ControlSettings:
    # Unix socket for live commands (goto, halt); empty means $XDG_RUNTIME_DIR or /tmp.
    socket: str = ""
    enabled: bool = True


@dataclass(frozen=True)
class RecordingSettings:
    enabled: bool = True
    dir: Path = Path("recordings")
    # A chunk is closed and flushed at least this often (s).
    flush_s: float = rng(1.0, 0.05, 60.0)
    queue_size: int = rng(1024, 8, 1000000)
    scene_hz: float = rng(15.0, 0.0, 60.0)
    compression: Literal["zstd", "lz4", "none"] = "zstd"


@dataclass(frozen=True)
class SimSettings:
    """The embedded simulator (``susano-ai simulator``)."""

    physics_dt_ms: float = rng(1.0, 0.05, 10.0)
    vision_group: str = "224.5.23.2"
    vision_port: int = rng(10006, 1, 65535)
    vision_interface: str = "127.0.0.1"
    cameras: int = rng(4, 1, 8)
    camera_hz: float = rng(60.0, 1.0, 200.0)
    camera_overlap_mm: float = rng(400.0, 0.0, 3000.0)
    noise_mm: float = rng(2.0, 0.0, 100.0)
    noise_rad: float = rng(0.01, 0.0, 1.0)
    latency_ms: float = rng(10.0, 0.0, 1000.0)
    loss: float = rng(0.0, 0.0, 1.0)
    geometry_period_s: float = rng(1.0, 0.05, 60.0)
    seed: int = 0
    # Traction limit of the wheels (m/s^2); lower for a slippery field profile.
    friction_accel: float = rng(6.0, 0.1, 100.0)
    watchdog_ms: float = rng(100.0, 1.0, 10000.0)
    speed: float = rng(1.0, 0.01, 100.0)
    # Where the simulator writes the path of its emulated XBee's pseudo-terminal.
    xbee_port_file: str = "recordings/sim-xbee-port"
    control_port: int = rng(10300, 1, 65535)
    blue_port: int = rng(10301, 1, 65535)
    yellow_port: int = rng(10302, 1, 65535)


@dataclass(frozen=True)
class LogSettings:
    level: Literal["debug", "info", "warning", "error"] = "info"
    # auto: readable console output on a terminal, JSON lines otherwise.
    format: Literal["auto", "json", "console"] = "auto"


__all__ = [
    "ControlSettings",
    "FieldSettings",
    "GoalSettings",
    "LogSettings",
    "Path",
    "PlannerSettings",
    "RadioSettings",
    "RecordingSettings",
    "RefereeSettings",
    "RobotSettings",
    "SafetySettings",
    "SimSettings",
    "TeamSettings",
    "TickSettings",
    "TrackerSettings",
    "VisionSettings",
    "rng",
]
