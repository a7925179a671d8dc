"""The configuration sections: one frozen dataclass per part of the program.

Every field has a TOML key of the same name under the section's table (``[vision] port = 10006``).
A field without a default is required. :func:`rng` declares a range that the loader checks.
Robot hardware limits (``[robot]``) are kept apart from planner limits (``[planner]``).
"""

from __future__ import annotations

import ipaddress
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
PlannerMode = Literal["paper", "improved"]


@dataclass(frozen=True)
class TeamSettings:
    """Who we are. ``side`` is the half of SSL-Vision's x axis that holds our own goal."""

    # Our team colour, as the game controller assigned it.
    color: TeamColor
    # Which half of SSL-Vision's x axis holds our goal; internally our goal is always at -x.
    side: Side
    # The robot that may enter our defense area (the game controller's goalkeeper id).
    keeper_id: int = rng(0, 0, 15)
    # Robot ids this AI commands; empty means every own robot that vision sees.
    robot_ids: tuple[int, ...] = rng((), 0, 15)
    # Follow the game controller's blue_team_on_positive_half when it is sent.
    side_from_referee: bool = True


@dataclass(frozen=True)
class FieldSettings:
    """``profile`` names config/fields/NAME.toml. Vision geometry replaces it unless ``pin``."""

    # A field profile under config/fields/ (div-a-2026, div-b-2026, div-a-2019) or a .toml path.
    profile: str = "div-a-2026"
    # Keep the profile even when SSL-Vision sends geometry.
    pin: bool = False


def _check_ipv4(key: str, addresses: tuple[str, ...]) -> None:
    """Each of ``addresses`` a dotted IPv4 address (the loader names the section)."""
    for i, address in enumerate(addresses):
        try:
            ipaddress.IPv4Address(address)
        except ValueError:
            raise ValueError(f"{key}[{i}]: '{address}' is not an IPv4 address") from None


@dataclass(frozen=True)
class VisionSettings:
    # SSL-Vision multicast group and port (224.5.23.2:10006; grSim sends on 10020).
    group: str = "224.5.23.2"
    port: int = rng(10006, 1, 65535)
    # Address of the local interface to join the group on; 0.0.0.0 lets the kernel choose.
    interface: str = "0.0.0.0"
    # Bounded queue between the receiver and the tick (oldest dropped when full).
    queue_size: int = rng(256, 1, 65536)
    # Positions further than this outside the field plus boundary are rejected (mm).
    outside_margin_mm: float = rng(500.0, 0.0, 10000.0)
    # A camera whose capture times stop fitting its clock (implausible_time, time_went_back) for
    # this many frames in a row, increasing and agreeing on a new clock, has restarted: follow it.
    time_reset_frames: int = rng(5, 1, 100000)
    # A capture time further ahead of its camera's clock (estimated from the least delayed recent
    # frame) is implausible: dropped, counted, the clock unmoved; also how closely a restarted
    # camera's frames must agree on their new clock (ms).
    clock_tolerance_ms: float = rng(20.0, 0.1, 10000.0)
    # A frame delayed more than this beyond its camera's least delay is implausible (ms).
    max_delay_ms: float = rng(1000.0, 1.0, 60000.0)
    # Frames are stamped with their receive time, but a frame delayed more than this beyond its
    # camera's least delay (a backlog after a stall) with its capture time on the camera's clock
    # plus this, so a backlog keeps its spacing (ms). The shipped recordings' receive jitter is
    # up to 8.2 ms; 0 stamps every frame at its capture time on the camera's clock.
    delay_jitter_ms: float = rng(10.0, 0.0, 1000.0)
    # A geometry packet is used only when its field length, width, goal width and penalty area
    # are each within this fraction of the configured field profile's (the rules let a venue
    # deviate by 10 %); another is counted (geometry_mismatch) and ignored.
    geometry_tolerance: float = rng(0.1, 0.0, 1.0)
    # Sender IPv4 addresses accepted (e.g. ["192.168.1.10"]); empty accepts any. A datagram from
    # another sender is dropped and counted (vision.rejected_sender in the tick record).
    sources: tuple[str, ...] = rng(())

    def __post_init__(self) -> None:
        _check_ipv4("sources", self.sources)


@dataclass(frozen=True)
class RefereeSettings:
    # Listen to the game controller (group and port as it sends, 224.5.23.1:10003).
    enabled: bool = True
    group: str = "224.5.23.1"
    port: int = rng(10003, 1, 65535)
    interface: str = "0.0.0.0"
    # This many rejected packets in a row that agree (times increasing on one clock, or the same
    # counter, command and command timestamp) are the controller's new state: a restart, or a
    # counter jump after lost packets. Accept it.
    time_reset_packets: int = rng(5, 1, 100000)
    # A packet_timestamp further ahead of the controller's clock (estimated from the least
    # delayed recent packet) is implausible: dropped and counted (ms).
    clock_tolerance_ms: float = rng(20.0, 0.1, 10000.0)
    # A packet delayed more than this beyond the controller's least delay is implausible (ms).
    max_delay_ms: float = rng(1000.0, 1.0, 60000.0)
    # The command counter may rise by at most this much from one accepted packet to the next.
    max_counter_jump: int = rng(10, 1, 1000000)
    # With the referee enabled and no packet for this long, every robot behaves as in STOP (s).
    timeout_s: float = rng(1.0, 0.05, 60.0)
    # Sender IPv4 addresses accepted (the game controller's host); empty accepts any. A datagram
    # from another sender is dropped and counted (referee.rejected_sender in the tick record).
    sources: tuple[str, ...] = rng(())

    def __post_init__(self) -> None:
        _check_ipv4("sources", self.sources)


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

    # Collision range R_CR and expanded circle E_CR around an obstacle (mm, section 3.1).
    r_cr: float = rng(250.0, 1.0, 2000.0)
    e_cr: float = rng(300.0, 1.0, 2000.0)
    # Neighbours closer than this (centre to centre, mm) close the side between them.
    pass_width: float = rng(500.0, 0.0, 5000.0)
    # Virtual obstacles +P/-P sit this far inside the penalty area's front corners (mm).
    virtual_obstacle_inset: float = rng(100.0, 0.0, 1000.0)
    # Start speed SP0 (m/s), held for sp0_cycles ticks; SP_max, SP_min and SP_low of Eqs. 6-8 (m/s).
    sp0: float = rng(1.2, 0.0, 5.0)
    sp0_cycles: int = rng(5, 0, 100)
    sp_max: float = rng(3.0, 0.0, 6.0)
    sp_min: float = rng(0.01, 0.0, 1.0)
    sp_low: float = rng(0.03, 0.0, 1.0)
    # Ramp steps per tick (Eq. 8, m/s): up, down, down at or below SP_low.
    dsp_up: float = rng(0.04, 0.0, 1.0)
    dsp_down: float = rng(0.04, 0.0, 1.0)
    dsp_down_low: float = rng(0.02, 0.0, 1.0)
    # Under this distance to the target (mm) Eq. 6 gives way to the final approach; settled within
    # settle_distance (mm).
    stop_distance: float = rng(60.0, 0.0, 1000.0)
    settle_distance: float = rng(20.0, 0.0, 500.0)
    # Apply the Eq. 17-18 turning-radius cap.
    turning_cap: bool = True
    # Rotation toward the goal heading: proportional gain (1/s) and limit (rad/s).
    heading_gain: float = rng(4.0, 0.0, 100.0)
    max_angular: float = rng(6.0, 0.0, 50.0)
    # Keep-out margin around the robot's own defense area when it is not the keeper (mm).
    penalty_margin: float = rng(100.0, 0.0, 1000.0)
    # Additions to the paper (docs/planner.md says why):
    # Final approach: below the Eq. 6 curve the cap is final_gain * D (1/s, D in m), at most
    # final_speed, instead of creeping at SP_min; settled when within settle_distance and under
    # settle_speed; a settled robot moves again when pushed further than settle_release (mm).
    final_gain: float = rng(4.0, 0.0, 100.0)
    final_speed: float = rng(0.25, 0.0, 3.0)
    settle_speed: float = rng(0.05, 0.0, 1.0)
    settle_release: float = rng(40.0, 0.0, 1000.0)
    # The held avoidance side changes only when the other side is cheaper by this angle (rad).
    side_hysteresis: float = rng(0.35, 0.0, 3.2)
    # The Eq. 18 cap is never below this (m/s), so a sharp turn slows the robot, never stalls it.
    turning_cap_floor: float = rng(0.3, 0.0, 3.0)
    # Closing cap: the speed toward any obstacle centre stays under sqrt(2 a d), d the distance
    # to its R_CR circle, a this deceleration (m/s^2; 0 turns the cap off).
    closing_decel: float = rng(2.4, 0.0, 50.0)
    # A target closer than this to an obstacle centre is moved out to this distance (mm).
    target_clearance: float = rng(200.0, 0.0, 1000.0)
    # Contesting the ball (paper mode): a robot with its dribbler on may come this close (centre
    # to centre, mm; R_CR shrinks to it, and the target is not pushed off them) to a robot
    # within contest_range (mm) of the ball, so an opponent (or a teammate) standing at the
    # ball does not keep it (the closing and crash caps still slow the approach). 0: off.
    contest_clearance: float = rng(195.0, 0.0, 1000.0)
    contest_range: float = rng(400.0, 0.0, 5000.0)
    # Moving robots are avoided where they will be when this robot passes them, both going
    # straight on, looking at most this far ahead (s; 0 turns prediction off), if they move
    # faster than predict_min_speed (m/s; tracker noise on a standing robot stays below it).
    predict_horizon_s: float = rng(1.0, 0.0, 5.0)
    predict_min_speed: float = rng(0.2, 0.0, 10.0)
    # Which planner runs: "paper" (the TDP's method with the additions above) or "improved"
    # (docs/planner.md: tighter tangents, a bang-bang speed profile, swept moving obstacles,
    # teammates' planned paths, the crash-rule cap).
    mode: PlannerMode = "paper"
    # Improved mode: every robot is kept this far (centre to centre, mm) from our centre, and the
    # tangent is drawn on a circle improved_tangent_extra (mm) larger.
    improved_clearance: float = rng(290.0, 1.0, 2000.0)
    improved_tangent_extra: float = rng(25.0, 0.0, 500.0)
    # Improved mode: the clearance round a moving robot grows by predict_margin_per_s (mm per
    # second of prediction) and by speed_margin_s (mm per mm/s of its speed, i.e. seconds).
    predict_margin_per_s: float = rng(250.0, 0.0, 5000.0)
    speed_margin_s: float = rng(0.04, 0.0, 2.0)
    # Improved mode: acceleration of the commanded speed, braking deceleration toward the
    # target and lateral acceleration allowed in a turn (m/s^2); final-approach gain (1/s).
    improved_accel: float = rng(3.0, 0.0, 50.0)
    improved_decel: float = rng(2.7, 0.0, 50.0)
    improved_lat_accel: float = rng(2.4, 0.0, 50.0)
    improved_final_gain: float = rng(7.0, 0.0, 100.0)
    # Improved mode: a smooth curve round a standing scene is driven in time at this
    # acceleration (m/s^2, along and across the path together), a little under the robot's own.
    improved_path_accel: float = rng(2.9, 0.0, 50.0)
    # Improved mode: the commanded speed falls by at most this much per second (m/s^2; the
    # robot cannot brake harder), except under the closing, crash and rule caps (at once).
    improved_brake: float = rng(3.5, 0.0, 1000.0)
    # Improved mode: a bend at the TTP is taken on the arc that cuts this far (mm) inside its
    # corner, at the lateral acceleration above.
    turn_swing_mm: float = rng(40.0, 1.0, 5000.0)
    # Improved mode, the crash rule (RULES.md): within crash_range (mm, centre to centre) of
    # another robot, the component of the relative velocity along the line between the centres
    # stays under crash_speed (m/s; the rule's 1.5 minus a margin) at a touch, and under
    # sqrt(crash_speed^2 + 2 improved_decel gap) before it.
    crash_speed: float = rng(1.2, 0.0, 1.5)
    crash_range: float = rng(600.0, 0.0, 5000.0)
    # Paper mode too: the same crash-rule cap against the opponents (crash_speed, crash_range,
    # improved_decel), clamping the speed at once like the closing cap. On in matches (the
    # match profile, sim --match, bench match): it brakes for any opponent closing in, which
    # among scripted robots that never give way (bench planner's moving-crowd-eleven) can stop
    # a robot in a mover's way.
    paper_crash_cap: bool = False
    # Improved mode: a teammate's track is swept at most this far ahead (s): they re-plan too.
    team_horizon_s: float = rng(0.5, 0.0, 5.0)


@dataclass(frozen=True)
class RobotSettings:
    """The paper's robot (section 2.1): kinematics, compensation and motor model constants.

    Axes: x forward, y left, angles CCW from the forward axis. Wheel i sits at
    ``wheel_angles_deg[i]`` and rolls along (-sin, cos) of that angle (susano_ai.robot.kinematics).
    """

    # Eq. 1: wheel mounting angles (degrees from forward) and wheel radius (mm).
    wheel_angles_deg: tuple[float, float, float, float] = (40.0, 140.0, 220.0, 320.0)
    wheel_radius_mm: float = rng(25.0, 1.0, 200.0)
    # Distance from the robot centre to each wheel contact point (mm).
    wheel_distance_mm: float = rng(78.0, 1.0, 300.0)
    # Hardware limits of the robot (distinct from the planner's limits). The firmware clamps the
    # commanded body speed to max_speed / max_angular and ramps its setpoint at max_accel /
    # max_angular_accel (0 disables the ramp).
    max_speed: float = rng(3.0, 0.0, 10.0)
    max_accel: float = rng(3.0, 0.0, 50.0)
    max_angular: float = rng(10.0, 0.0, 100.0)
    max_angular_accel: float = rng(40.0, 0.0, 1000.0)
    # Deceleration of a brake (watchdog, stop flag), m/s^2; just under the forward traction limit
    # of the default field (0.64 * 6 m/s^2), so the wheels do not skid. 0 brakes at once.
    brake_decel: float = rng(3.5, 0.0, 100.0)
    # Eq. 2 compensation V' = (c0*theta_deg + c1 + c2) * V; off by default for simulated robots.
    compensation: bool = False
    compensation_coeffs: tuple[float, float, float] = (1e-5, 3.05e-3, 0.976)
    # Body: the paper's 2.5 kg; yaw inertia of a 90 mm disc, 0.5 * m * r^2 (kg m^2).
    mass_kg: float = rng(2.5, 0.1, 50.0)
    inertia_kgm2: float = rng(0.0101, 1e-5, 10.0)
    # Battery (Vcc of Eq. 5, V).
    battery_v: float = rng(11.1, 1.0, 60.0)
    # Motor: maxon EC 45 flat, 50 W, part 651607 (18 V winding), maxon catalogue data sheet:
    # terminal resistance 0.447 ohm phase to phase, torque constant 29.5 mNm/A, speed constant
    # 324 rpm/V, rotor inertia 135 g cm^2, no-load current 277 mA at 5740 rpm (friction torque
    # Km * I0 = 8.2 mNm there, split here into Coulomb + viscous parts).
    motor_r_ohm: float = rng(0.447, 0.001, 100.0)
    motor_km_nm_per_a: float = rng(0.0295, 1e-5, 10.0)
    motor_kn_rpm_per_v: float = rng(324.0, 1.0, 100000.0)
    rotor_inertia_gcm2: float = rng(135.0, 0.0, 100000.0)
    motor_friction_nm: float = rng(0.004, 0.0, 1.0)
    motor_viscous_nms: float = rng(7e-6, 0.0, 1.0)
    # One omni wheel (50 mm, about 30 g) about its axle (kg m^2).
    wheel_inertia_kgm2: float = rng(1e-5, 0.0, 1.0)
    # Reduction gear 35:80 (motor pinion : wheel gear teeth): the wheel turns 35/80 of the motor.
    gear_motor_teeth: int = rng(35, 1, 1000)
    gear_wheel_teeth: int = rng(80, 1, 1000)
    # Magnetic rotary encoder on the motor shaft (pulses per motor turn).
    encoder_ppr: int = rng(1440, 1, 1000000)
    # The motor drivers' PI interval (Eqs. 3-5, ms) and gains: kp in N m per rad/s of motor speed
    # error change, ki in N m per rad/s of error per interval (tuned in the simulator; the paper
    # settled its gains experimentally and does not print them).
    control_period_ms: float = rng(20.0, 1.0, 100.0)
    # Acceleration feedforward added to the PI torque while the setpoint ramps, in units of a
    # quarter of the body's mass per motor; through the 40-degree wheel angles each wheel sees
    # m / (4 sin^2) forward and m / (4 cos^2) sideways, about twice that on average. 0: off.
    feedforward: float = rng(2.0, 0.0, 10.0)
    kp: float = rng(0.005, 0.0, 10.0)
    ki: float = rng(0.001, 0.0, 10.0)


RadioBackend = Literal["xbee", "sim", "grsim", "none"]


@dataclass(frozen=True)
class RadioSettings:
    # xbee: the USB XBee; sim: the official simulation protocol; grsim: grSim's legacy port; none:
    # send nothing.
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
    # Ask the module for a TX status frame (0x89) per transmit (frame id != 0), counted as
    # tx_ok / tx_no_ack / tx_cca_failure / tx_other in the link status.
    tx_status: bool = True
    # With tx_status on: frames sent and no TX status at all for this long means the module stopped
    # answering; the link is failing, closes the port and reopens it with the AT identity check (s).
    tx_status_timeout_s: float = rng(0.5, 0.05, 60.0)
    # How long the AT identity queries at open may take before the port is given up (s).
    at_timeout_s: float = rng(0.5, 0.01, 10.0)
    # Simulator links (sim, grsim): every send failing (ICMP errors: nobody listens) for this long
    # makes the link failing; its socket is recreated until a send goes through again (s).
    sim_fail_timeout_s: float = rng(0.5, 0.05, 60.0)
    # Simulator links: the kick angle of a chip (degrees) and the dribbler speed at 1.0 (rpm).
    chip_angle_deg: float = rng(45.0, 0.0, 90.0)
    dribbler_max_rpm: float = rng(1000.0, 0.0, 100000.0)


@dataclass(frozen=True)
class TickSettings:
    # The tick period (ms): 16 in the paper.
    period_ms: float = rng(16.0, 1.0, 1000.0)
    # The world is predicted to tick time + this, to cover vision-to-wheel latency (ms).
    command_latency_ms: float = rng(16.0, 0.0, 500.0)
    # The tick sleeps until a margin before its deadline, then spins (us). This is the starting
    # margin; it then follows how late sleeps wake up (0.5 to 5 ms). 0: no spin, plain sleep.
    spin_us: float = rng(1500.0, 0.0, 20000.0)
    # Run Python's garbage collector between ticks (after a tick's work) instead of whenever it
    # triggers, where a 1-2 ms pass makes a tick late. false: CPython's automatic collection.
    gc_between_ticks: bool = True


@dataclass(frozen=True)
class SafetySettings:
    # No vision frame for this long: every robot is commanded to stop (ms).
    vision_stale_ms: float = rng(100.0, 1.0, 10000.0)
    # An own robot no camera has seen for this long is commanded to stop; the others go on (ms).
    robot_stale_ms: float = rng(100.0, 1.0, 10000.0)
    # Stop frames sent on shutdown (SIGINT / SIGTERM).
    stop_ticks_on_exit: int = rng(10, 1, 1000)
    # Speed cap during STOP and similar commands (m/s); the rules say under 1.5 (a robot held
    # at 1.4 was measured at 1.51 in a turn: the motors overshoot).
    stop_speed: float = rng(1.3, 0.0, 1.5)


@dataclass(frozen=True)
class GoalSettings:
    """Where robots go. ``source`` picks the goal source used at start."""

    # formation: spots per game state below; scenario: the targets of goals.scenario; idle: only
    # live commands; play: the game layer (skills, roles and plays: docs/play.md), with the
    # formations for any robot it leaves without a goal.
    source: Literal["formation", "scenario", "idle", "play"] = "formation"
    # A scenario file (same format as the benchmark's) when source = "scenario".
    scenario: str = ""
    # Per game state (docs/rules.md: halt, stop, kickoff, kickoff_theirs_prepare, free_kick,
    # penalty_ours, placement, keeper, default, ...) a list of [x, y] positions, own frame, mm.
    formations: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    # Formations whose spots are offsets from the ball (mm), for the robots other than the
    # keeper; the rules then move them to legal places.
    ball_relative: tuple[str, ...] = ("stop", "free_kick", "penalty")


@dataclass(frozen=True)
class PlaySettings:
    """The game layer (docs/play.md): skills, roles and plays, when goals.source = "play"."""

    # Field robots (not the keeper) that defend the goal while we play, when there are enough.
    defenders: int = rng(2, 0, 10)
    # Radius of the keeper's arc about the goal centre (mm).
    keeper_arc_mm: float = rng(500.0, 100.0, 2000.0)
    # Speed a pass should have when it reaches the receiver (m/s).
    pass_arrival_speed: float = rng(2.5, 0.3, 5.0)
    # With nobody near and no shot or pass open the attacker pushes the ball on with soft kicks
    # of this speed and follows it (m/s; the rules limit dribbling to 1 m).
    dribble_kick_speed: float = rng(1.5, 0.1, 6.5)
    # Kick speed of a shot (m/s): the rules allow 6.5 m/s; keep a margin below it.
    shot_speed: float = rng(6.0, 1.0, 6.5)
    # The hardest kick the layer ever asks for (m/s); a pass needing more is not played.
    max_kick_speed: float = rng(6.0, 1.0, 6.5)
    # A shot is taken from within this distance of the opponent goal (mm).
    shot_range_mm: float = rng(6000.0, 500.0, 20000.0)
    # The widest open angle to the goal (rad) below which a pass is preferred to a shot.
    shot_min_angle: float = rng(0.08, 0.0, 1.0)
    # A shot is taken only when the ball gets to every point of its way this much sooner (s)
    # than any opponent can (a keeper counts where it can get to, not where it stands).
    shot_lead_s: float = rng(0.05, -1.0, 2.0)
    # For that lead the opponents start from rest and gain speed at this rate up to
    # robot_speed (m/s^2; 0: at robot_speed at once, the most a keeper could do).
    shot_keeper_accel: float = rng(3.0, 0.0, 50.0)
    # Distance from the robot's centre to its front, where the ball sits at the mouth (mm).
    mouth_mm: float = rng(80.0, 0.0, 200.0)
    # Get the ball: the robot lines up this far behind the ball before going in (mm).
    behind_mm: float = rng(250.0, 120.0, 1000.0)
    # Rolling deceleration of the ball the layer predicts with (m/s^2).
    ball_decel: float = rng(0.35, 0.0, 5.0)
    # Speed the layer assumes a robot covers ground at, for times to the ball (m/s).
    robot_speed: float = rng(2.0, 0.1, 6.0)
    # Dribbling: the turn rate kept while the robot holds the ball (rad/s; the simulator loses
    # it above sim.dribbler_max_turn).
    dribble_turn_rate: float = rng(3.0, 0.1, 20.0)
    # Chip: the launch angle above the ground (deg; the robot's sim.chip_angle_deg) and the
    # height the ball must clear over a blocker (mm).
    chip_angle_deg: float = rng(45.0, 1.0, 89.0)
    chip_clear_mm: float = rng(180.0, 0.0, 1000.0)
    # Role hysteresis: a new attacker must reach the ball this much sooner (s) to take over.
    attacker_hysteresis_s: float = rng(0.3, 0.0, 5.0)
    # Supporter spots: a new spot must score this much better to replace the held one.
    spot_hysteresis: float = rng(0.15, 0.0, 10.0)
    # Ball placement: where the placer leaves the ball, and how far it backs off after (mm).
    placement_tolerance_mm: float = rng(100.0, 10.0, 150.0)
    placement_leave_mm: float = rng(600.0, 100.0, 2000.0)


@dataclass(frozen=True)
class ControlSettings:
    # Unix socket for live commands (goto, halt); empty means $XDG_RUNTIME_DIR/susano-ai-UID.sock
    # or /tmp/susano-ai-UID/susano-ai.sock. Its directory must be the user's and not writable by
    # others (the default /tmp one is created with mode 0700), else the daemon and client refuse.
    socket: str = ""
    # Serve the control socket at all.
    enabled: bool = True
    # Connections held at once; at the limit a new one takes the place of the longest idle one.
    max_connections: int = rng(16, 1, 256)
    # A connection that sends no complete request for this long is answered and closed (s).
    idle_timeout_s: float = rng(10.0, 0.05, 3600.0)
    # The longest request line accepted (bytes, newline excluded); a longer one is answered and
    # its connection closed.
    max_line_bytes: int = rng(4096, 256, 65536)


@dataclass(frozen=True)
class RecordingSettings:
    # Record every tick to MCAP files under dir (docs/recording.md).
    enabled: bool = True
    dir: Path = Path("recordings")
    # A chunk is closed and flushed at least this often (s); a write that failed (a full disk) is
    # tried again this often.
    flush_s: float = rng(1.0, 0.05, 60.0)
    # Items (tick records and datagrams) waiting for the writer thread; a full queue drops the
    # new item and counts it (record_dropped in every tick record).
    queue_size: int = rng(4096, 8, 1000000)
    # Datagrams may fill only this share of the queue: under a flood they are dropped (counted)
    # first and the rest is kept for the tick records (1: nothing kept for them).
    datagram_share: float = rng(0.75, 0.05, 1.0)
    # Pictures for Foxglove's 3D panel on /scene per second (0: none).
    scene_hz: float = rng(15.0, 0.0, 60.0)
    # Chunk compression.
    compression: Literal["zstd", "lz4", "none"] = "zstd"


@dataclass(frozen=True)
class SimSettings:
    """The embedded simulator (``susano-ai simulator``). Ports of 0 bind an ephemeral port."""

    # Physics step (ms).
    physics_dt_ms: float = rng(1.0, 0.05, 10.0)
    # Where the simulator sends SSL-Vision packets (loopback multicast by default).
    vision_group: str = "224.5.23.2"
    vision_port: int = rng(10006, 1, 65535)
    vision_interface: str = "127.0.0.1"
    # Cameras (a grid over the field, overlapping by camera_overlap_mm) and their frame rate (Hz).
    cameras: int = rng(4, 1, 8)
    camera_hz: float = rng(60.0, 1.0, 200.0)
    camera_overlap_mm: float = rng(400.0, 0.0, 3000.0)
    # Gaussian noise on detected positions (mm) and orientations (rad).
    noise_mm: float = rng(2.0, 0.0, 100.0)
    noise_rad: float = rng(0.01, 0.0, 1.0)
    # Vision packets are sent this long after their capture time (ms).
    latency_ms: float = rng(10.0, 0.0, 1000.0)
    # Probability that one camera packet is lost.
    loss: float = rng(0.0, 0.0, 1.0)
    geometry_period_s: float = rng(1.0, 0.05, 60.0)
    seed: int = 0
    # Traction limit of the wheels (m/s^2): the body's linear acceleration never exceeds it, and
    # each wheel transmits at most mass * friction_accel / 4 along its rolling direction.
    # A carpet gives about 6; config/sim-slippery.toml lowers it.
    friction_accel: float = rng(6.0, 0.1, 100.0)
    # Slip speed at which a wheel's traction force saturates (regularised Coulomb friction, m/s).
    slip_speed: float = rng(0.05, 0.001, 10.0)
    watchdog_ms: float = rng(100.0, 1.0, 10000.0)
    speed: float = rng(1.0, 0.01, 100.0)
    # Where the simulator writes the path of its emulated XBee's pseudo-terminal.
    xbee_port_file: str = "recordings/sim-xbee-port"
    # Address the simulation-protocol UDP ports bind to.
    host: str = "127.0.0.1"
    control_port: int = rng(10300, 0, 65535)
    blue_port: int = rng(10301, 0, 65535)
    yellow_port: int = rng(10302, 0, 65535)
    # A robot driven through the simulation protocol stops after this long without a command (ms).
    protocol_timeout_ms: float = rng(1000.0, 1.0, 60000.0)
    # Acceleration limit of robots driven kinematically (sim protocol, m/s^2 and rad/s^2).
    kinematic_accel: float = rng(3.0, 0.1, 100.0)
    kinematic_angular_accel: float = rng(30.0, 0.1, 1000.0)
    # Robots per team placed when no scenario is given.
    robots_per_team: int = rng(6, 0, 11)
    # When a scenario's moving opponents begin their paths: first_command, at the first command
    # that moves an own robot (so every run meets them at the same place, however long the team
    # AI took to start); start, when the simulator starts.
    opponents_start: Literal["first_command", "start"] = "first_command"
    # Ball: deceleration while it rolls (m/s^2), after the sliding phase.
    ball_decel: float = rng(0.35, 0.0, 50.0)
    # Ball: deceleration while it slides (m/s^2): a kicked ball slides until the friction has
    # spun it up to rolling, at ball_roll_switch times the kick speed.
    ball_slide_decel: float = rng(3.0, 0.0, 50.0)
    # Ball: the share of its sliding speed a ball keeps when it starts rolling (5/7 for a solid
    # sphere; SSL_BallModelStraightTwoPhase's k_switch).
    ball_roll_switch: float = rng(0.714, 0.05, 0.95)
    # Ball: restitution of its bounces off robot bodies, goal frames and the boundary walls.
    ball_restitution: float = rng(0.5, 0.0, 1.0)
    # Ball: restitution of its bounces off a robot's mouth (the flat front) with the dribbler off.
    ball_mouth_restitution: float = rng(0.25, 0.0, 1.0)
    # Ball: restitution off a mouth whose dribbler turns (the bar damps the bounce).
    ball_dribbler_restitution: float = rng(0.05, 0.0, 1.0)
    # Chip: the share of the horizontal speed a landing ball keeps at its first hop and at the
    # later hops, and of its vertical speed at every hop (SSL_BallModelChipFixedLoss).
    chip_damping_xy_first: float = rng(0.75, 0.0, 1.0)
    chip_damping_xy: float = rng(0.95, 0.0, 1.0)
    chip_damping_z: float = rng(0.6, 0.0, 1.0)
    # Chip: launch angle above the ground (degrees) of a chip sent in the radio payload (the
    # simulation protocol's RobotCommand brings its own kick_angle).
    chip_angle_deg: float = rng(45.0, 1.0, 89.0)
    # Robots: width of the flat mouth at the front, as the angle (degrees) of the chord of the
    # 90 mm circle where the kicker and the dribbler bar sit (0: a round robot).
    mouth_angle_deg: float = rng(55.0, 0.0, 120.0)
    # Robots: height (mm); a chipped ball whose bottom is above it flies over.
    robot_height_mm: float = rng(150.0, 10.0, 500.0)
    # Kicker: the share of the robot's own velocity a kicked ball takes on top of the kick speed.
    kick_velocity_share: float = rng(0.25, 0.0, 1.0)
    # Kicker: time to recharge after a kick before it can kick again (s).
    kicker_recharge_s: float = rng(0.5, 0.0, 10.0)
    # Dribbler: the held ball comes loose when the robot accelerates away from it (backward or
    # sideways, m/s^2) faster than this.
    dribbler_max_accel: float = rng(4.0, 0.0, 100.0)
    # Dribbler: the held ball comes loose when the robot turns faster than this (rad/s).
    dribbler_max_turn: float = rng(4.0, 0.0, 100.0)
    # Goals: height of the goal walls (mm); a ball entirely below it that is entirely over the
    # goal line between the posts is a goal.
    goal_height_mm: float = rng(160.0, 10.0, 1000.0)
    # Goals: thickness of the goal's side and back walls (mm).
    goal_wall_mm: float = rng(20.0, 1.0, 200.0)
    # Cameras: height above the centre of its share of the field (mm); a ball in the air is
    # reported where the camera's ray through it meets the plane of a lying ball, as SSL-Vision
    # reports it.
    camera_height_mm: float = rng(4000.0, 500.0, 20000.0)
    # Ground-truth poses written to the --truth file at this rate (Hz; 0: contacts only).
    truth_hz: float = rng(50.0, 0.0, 1000.0)


@dataclass(frozen=True)
class LogSettings:
    # Log level of the structlog output.
    level: Literal["debug", "info", "warning", "error"] = "info"
    # auto: readable console output on a terminal, JSON lines otherwise.
    format: Literal["auto", "json", "console"] = "auto"


@dataclass(frozen=True)
class RulesSettings:
    """The rules layer (docs/rules.md): what the game state forbids, as constraints per robot."""

    # The league division, for the timers that differ (free kick in play after 5 s in A, 10 s in B).
    division: Literal["A", "B"] = "A"
    # Added to every distance the rules ask for (from the ball, the segment of a placement, the
    # defense areas, the centre circle), so that tracking noise never makes a robot too close (mm).
    margin_mm: float = rng(50.0, 0.0, 500.0)
    # After a kick-off, free kick or penalty the ball is in play once it moved this far (mm).
    ball_moved_mm: float = rng(50.0, 1.0, 1000.0)
    # Robots above the referee's max_allowed_bots leave the field at the halfway line: which
    # ones. highest_ids: the highest ids first; lowest_ids: the lowest first (never the keeper).
    excess_robots: Literal["highest_ids", "lowest_ids"] = "highest_ids"
    # In STOP and at their free kick a rolling ball's 500 mm also covers the way it rolls in
    # this long (s; straight on at its speed): robots step off its way before it comes (0: the
    # disc about the ball only).
    ball_path_s: float = rng(1.2, 0.0, 10.0)


@dataclass(frozen=True)
class MatchSettings:
    """The simulator's game controller (``susano-ai simulator --referee``, ``sim --match``,
    ``bench match``; docs/simulator.md). Times are match times (s), distances mm."""

    # Length of each half (s of playing time: the clock runs only while the ball is in play).
    half_s: float = rng(300.0, 1.0, 3600.0)
    # Length of the half-time break (s; 0: the second half follows at once).
    half_time_s: float = rng(300.0, 0.0, 3600.0)
    # How long STOP lasts before the next restart is commanded (s): robots get into place.
    stop_s: float = rng(3.0, 0.0, 60.0)
    # How long a PREPARE_KICKOFF or PREPARE_PENALTY lasts before NORMAL_START (s).
    prepare_s: float = rng(3.0, 0.0, 60.0)
    # FORCE_START after this long when the kicker has not kicked after NORMAL_START (s).
    force_start_s: float = rng(10.0, 0.5, 120.0)
    # A free kick counts as in play after this long without a kick (s; Division A: 5).
    free_kick_s: float = rng(5.0, 0.5, 60.0)
    # A penalty kick must be finished within this long (s).
    penalty_s: float = rng(10.0, 1.0, 60.0)
    # No progress: the ball kept within 100 mm of one point this long while the game runs is
    # NO_PROGRESS_IN_GAME, STOP then FORCE_START, not a foul (s; Division A: 5, Division B: 10).
    no_progress_s: float = rng(5.0, 0.5, 120.0)
    # The ball inside a team's own defense area longer than this while the game runs is that
    # team's KEEPER_HELD_BALL, a free kick for the other team (s; Division A: 5, Division B: 10).
    keeper_held_s: float = rng(5.0, 0.5, 120.0)
    # The simulator places the ball itself (a teleport) instead of commanding BALL_PLACEMENT.
    auto_placement: bool = True
    # Ball placement by a team: time allowed (s), tolerance around the target (mm), the ball at
    # rest below this speed (m/s), and the earliest continue after the command (s).
    placement_timeout_s: float = rng(30.0, 1.0, 300.0)
    placement_tolerance_mm: float = rng(150.0, 1.0, 2000.0)
    placement_rest_speed: float = rng(0.05, 0.0, 5.0)
    placement_min_s: float = rng(2.0, 0.0, 60.0)
    # Crashes (BOT_CRASH_UNIQUE / DRAWN) stop the game for a free kick to the other team, as
    # issue 12 asks; false: a non-stopping foul (counted only), as the 2026 rules have it.
    crash_stops: bool = True
    # Robots per team on the field (max_allowed_bots without cards: 11 in Division A).
    max_robots: int = rng(11, 1, 16)
    # Yellow card lifetime (s of playing time).
    yellow_card_s: float = rng(120.0, 1.0, 3600.0)
    # Timeouts per team, their total time (s), and how long one requested timeout lasts (s).
    timeouts: int = rng(4, 0, 100)
    timeout_total_s: float = rng(300.0, 0.0, 3600.0)
    timeout_s: float = rng(30.0, 1.0, 3600.0)
    # Referee packets are sent this often (ms; the real game controller: about 100) and at once
    # on every change.
    packet_period_ms: float = rng(100.0, 10.0, 1000.0)
    # The fouls that concern robots are checked this often (ms).
    check_period_ms: float = rng(10.0, 1.0, 100.0)
    # Team names in the Referee packets.
    blue_name: str = "blue"
    yellow_name: str = "yellow"
    # Which team takes the first kick-off (the other takes the second half's).
    first_kickoff: Literal["blue", "yellow"] = "blue"


__all__ = [
    "ControlSettings",
    "FieldSettings",
    "GoalSettings",
    "LogSettings",
    "MatchSettings",
    "Path",
    "PlannerSettings",
    "PlaySettings",
    "RadioSettings",
    "RecordingSettings",
    "RefereeSettings",
    "RobotSettings",
    "RulesSettings",
    "SafetySettings",
    "SimSettings",
    "TeamSettings",
    "TickSettings",
    "TrackerSettings",
    "VisionSettings",
    "rng",
]
