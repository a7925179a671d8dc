"""The simulator without its I/O: physics, robot firmware, opponents, vision capture (pure).

:class:`SimulatorCore` advances in fixed physics steps (``sim.physics_dt_ms``) on its own clock
``t_ns`` (0 at the start). Inputs are bytes with the time they arrive (radio payloads, simulation
protocol messages), outputs are bytes with the time they are due (vision packets after
``sim.latency_ms``, minus the ``sim.loss`` share) and the ground truth (:meth:`poses`,
:meth:`ball_state`, :attr:`contacts`, and the goals and outs drained by :meth:`events`). The
asyncio edge (``susano_ai.sim.simulator``) only moves these bytes.

Kicker and dribbler: an own robot's firmware passes on its command's kick, chip and dribbler
(radio payload or RobotControl), a protocol-driven opponent takes them from its RobotCommand
(``kick_speed``, ``kick_angle``: 0 straight, else a chip at that angle; ``dribbler_speed`` rpm,
on when above 0); the physics kicks when the ball touches the mouth.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass, replace

from ..config import Config
from ..radio.payload import PayloadError, decode_frame
from ..radio.types import RobotCommand
from ..robot.firmware import Firmware
from ..robot.kinematics import Kinematics
from ..settings import TeamColor
from ..units import ms_to_ns, s_to_ns
from ..vision.camera import FrameBuilder, RobotPose, Scene
from . import protocol
from .physics import (
    ABSENT,
    KINEMATIC,
    MOTOR,
    SCRIPTED,
    SLOTS_PER_TEAM,
    BallEvent,
    BallState,
    Contact,
    Pose,
    World,
    robot_of,
    slot_of,
)
from .setup import PathFn, SimSetup, default_setup


@dataclass(slots=True)
class CoreCounters:
    radio_payloads: int = 0
    radio_rejected: int = 0
    radio_commands: int = 0
    protocol_messages: int = 0
    protocol_errors: int = 0
    control_messages: int = 0
    vision_packets: int = 0
    vision_lost: int = 0


def other_color(color: TeamColor) -> TeamColor:
    return "yellow" if color == "blue" else "blue"


class SimulatorCore:
    """The whole simulated world. ``epoch_ns`` is added to capture times in vision packets
    (the wrapper passes the unix time of the start, so ``t_capture`` looks like SSL-Vision's)."""

    def __init__(self, config: Config, setup: SimSetup | None = None, *, epoch_ns: int = 0) -> None:
        self.config = config
        sim = config.sim
        self.own_color: TeamColor = config.team.color
        self.opp_color: TeamColor = other_color(self.own_color)
        self.world = World(
            config.robot, sim, config.geometry, self.own_color, own_side=config.team.side
        )
        self.chip_angle_rad = math.radians(sim.chip_angle_deg)
        self.kinematics = Kinematics.from_settings(config.robot)
        self.firmware: dict[int, Firmware] = {}
        self.paths: dict[int, PathFn] = {}
        # When the scripted opponents' paths began (ns of simulation time); None: not yet, they
        # wait at their start for the first command that moves an own robot.
        self.paths_t0_ns: int | None = 0 if sim.opponents_start == "start" else None
        self.protocol_ns: dict[int, int] = {}
        self.dt_ns = max(1, ms_to_ns(sim.physics_dt_ms))
        self.control_ns = max(1, ms_to_ns(config.robot.control_period_ms))
        self.next_control_ns = 0
        self.protocol_timeout_ns = ms_to_ns(sim.protocol_timeout_ms)
        self.epoch_ns = epoch_ns
        self.vision = FrameBuilder(
            config.geometry,
            cameras=sim.cameras,
            overlap_mm=sim.camera_overlap_mm,
            noise_mm=sim.noise_mm,
            noise_rad=sim.noise_rad,
            seed=sim.seed,
            geometry_period_s=sim.geometry_period_s,
            latency_ms=sim.latency_ms,
            camera_height_mm=sim.camera_height_mm,
        )
        self.vision_period_ns = round(1e9 / sim.camera_hz)
        self.next_capture_ns = 0
        self.latency_ns = ms_to_ns(sim.latency_ms)
        self.loss = sim.loss
        self._loss_rng = random.Random(sim.seed + 1)
        self.pending: deque[tuple[int, bytes]] = deque()
        self.counters = CoreCounters()
        self.requested_speed: float | None = None
        if setup is None:
            setup = default_setup(sim.robots_per_team, config.geometry, config.team.side)
        self._apply_setup(setup)

    # -- setup -----------------------------------------------------------------------------

    def _apply_setup(self, setup: SimSetup) -> None:
        for r in setup.own:
            self.add_own(r.id, r.x, r.y, r.theta)
        for o in setup.opponents:
            slot = slot_of(self.opp_color, o.id)
            if o.path is None:
                self.world.place(slot, SCRIPTED, o.x, o.y, o.theta)
            else:
                x, y = o.path(0.0)
                self.world.place(slot, SCRIPTED, x, y, o.theta)
                self.paths[slot] = o.path
        if setup.ball is not None:
            self.world.place_ball(*setup.ball)

    def add_own(self, robot_id: int, x: float, y: float, theta: float = 0.0) -> None:
        slot = slot_of(self.own_color, robot_id)
        self.world.place(slot, MOTOR, x, y, theta)
        if slot not in self.firmware:
            self.firmware[slot] = Firmware(
                robot_id, self.config.robot, self.config.sim.watchdog_ms, self.kinematics
            )

    # -- time ------------------------------------------------------------------------------

    @property
    def t_ns(self) -> int:
        return self.world.t_ns

    def step(self) -> None:
        """One physics step: firmware control when due, scripted and protocol-driven opponents,
        physics, then vision capture when due."""
        t = self.world.t_ns
        if t >= self.next_control_ns:
            self._control(t)
            self.next_control_ns += self.control_ns
        self._opponents(t)
        self.world.step(self.dt_ns * 1e-9)
        if self.world.t_ns >= self.next_capture_ns:
            self._capture(self.next_capture_ns)
            self.next_capture_ns += self.vision_period_ns

    def run_until(self, t_ns: int) -> int:
        """Step while a whole step fits before ``t_ns``; returns the steps taken."""
        steps = 0
        while self.world.t_ns + self.dt_ns <= t_ns:
            self.step()
            steps += 1
        return steps

    def run_for(self, seconds: float) -> None:
        self.run_until(self.world.t_ns + s_to_ns(seconds))

    def _control(self, t: int) -> None:
        ppr = self.config.robot.encoder_ppr
        for slot, fw in self.firmware.items():
            if self.world.kind[slot] == MOTOR:
                self.world.duty[slot] = fw.control(t, self.world.encoder_counts(slot, ppr))
                self._actuate(slot, fw, t)

    def _actuate(self, slot: int, fw: Firmware, t: int) -> None:
        """The firmware's kicker and dribbler into the physics."""
        kick, chip, dribbler = fw.actuators(t)
        self.world.arm(slot, kick, chip, dribbler)

    def _opponents(self, t: int) -> None:
        t0 = self.paths_t0_ns
        t_s = 0.0 if t0 is None else (t - t0) * 1e-9
        h = 0.0 if t0 is None else self.dt_ns * 1e-9
        for slot, path in self.paths.items():
            # Where the script puts it at the end of this step (scripted robots are not
            # integrated), with the velocity over the step.
            x0, y0 = path(t_s)
            x, y = path(t_s + h)
            vx, vy = ((x - x0) / (1000.0 * h), (y - y0) / (1000.0 * h)) if h else (0.0, 0.0)
            self.world.set_pose(slot, x, y, float(self.world.theta[slot]), vx, vy)
        for slot, last in self.protocol_ns.items():
            if t - last > self.protocol_timeout_ns:
                self.world.kin_cmd[slot] = 0.0
                self.world.arm(slot, 0.0, False, 0.0)

    def _capture(self, t_capture: int) -> None:
        blue: list[RobotPose] = []
        yellow: list[RobotPose] = []
        w = self.world
        for slot in w.present_slots():
            color, rid = robot_of(slot)
            pose = (rid, float(w.pos[slot, 0]), float(w.pos[slot, 1]), float(w.theta[slot]))
            (blue if color == "blue" else yellow).append(pose)
        b = w.ball
        ball = (b.x, b.y) if b.present else None
        scene = Scene(blue=tuple(blue), yellow=tuple(yellow), ball=ball, ball_z=b.z)
        due = t_capture + self.latency_ns
        for packet in self.vision.build(self.epoch_ns + t_capture, scene):
            if self.loss > 0.0 and self._loss_rng.random() < self.loss:
                self.counters.vision_lost += 1
                continue
            self.pending.append((due, packet))
            self.counters.vision_packets += 1

    # -- outputs ---------------------------------------------------------------------------

    def due_packets(self, t_ns: int | None = None) -> list[bytes]:
        """Vision packets whose send time is at or before ``t_ns`` (default: now), in order."""
        limit = self.world.t_ns if t_ns is None else t_ns
        out = []
        while self.pending and self.pending[0][0] <= limit:
            out.append(self.pending.popleft()[1])
        return out

    def next_packet_ns(self) -> int | None:
        return self.pending[0][0] if self.pending else None

    def poses(self) -> list[Pose]:
        return self.world.poses()

    def pose(self, color: TeamColor, robot_id: int) -> Pose | None:
        slot = slot_of(color, robot_id)
        return None if self.world.kind[slot] == ABSENT else self.world.pose(slot)

    def ball(self) -> tuple[float, float, float, float] | None:
        """The ball's x, y (mm) and vx, vy (m/s), or None without a ball."""
        b = self.world.ball
        return (b.x, b.y, b.vx, b.vy) if b.present else None

    def ball_state(self) -> BallState | None:
        """The ball with its height and vertical speed, and who holds it."""
        return self.world.ball_state()

    def last_touch(self) -> tuple[TeamColor, int] | None:
        """The robot that touched the ball last (None: nobody since it was placed)."""
        return self.world.ball.last_touch

    def events(self) -> list[BallEvent]:
        """Goals and outs since the last call, oldest first (the caller drains them)."""
        return self.world.drain_events()

    @property
    def contacts(self) -> list[Contact]:
        return self.world.contacts

    # -- inputs ----------------------------------------------------------------------------

    def receive_radio(self, payload: bytes) -> None:
        """One RF payload heard by every own robot (decoded once; each robot takes its id)."""
        self.counters.radio_payloads += 1
        try:
            frame = decode_frame(payload)
        except PayloadError:
            self.counters.radio_rejected += 1
            return
        t = self.world.t_ns
        for cmd in frame.commands:
            slot = slot_of(self.own_color, cmd.id)
            fw = self.firmware.get(slot)
            if fw is not None:
                fw.on_command(cmd, t)
                self.counters.radio_commands += 1
                self._note_command(cmd, t)
                self.world.chip_angle[slot] = self.chip_angle_rad
                self._actuate(slot, fw, t)

    def _note_command(self, cmd: RobotCommand, t: int) -> None:
        """The first command that moves an own robot starts the scripted opponents' paths."""
        if self.paths_t0_ns is None and not cmd.stop and (cmd.forward or cmd.left or cmd.angular):
            self.paths_t0_ns = t

    def handle_robot_control(self, color: TeamColor, data: bytes) -> bytes:
        """A RobotControl for the robots of ``color``; returns the RobotControlResponse."""
        self.counters.protocol_messages += 1
        errors: list[tuple[str, str]] = []
        ids: list[int] = []
        try:
            moves = protocol.decode_robot_control(data)
        except protocol.ProtocolError as exc:
            self.counters.protocol_errors += 1
            return protocol.encode_robot_control_response([(exc.code, str(exc))], [])
        for move in moves:
            problem = self._apply_move(color, move)
            if problem:
                code = "UNKNOWN_ROBOT" if "no robot" in problem else "BAD_COMMAND"
                errors.append((code, problem))
            else:
                ids.append(move.id)
        self.counters.protocol_errors += len(errors)
        holder = self.world.ball.state().holder if self.world.ball.present else None
        held = {holder[1]} if holder is not None and holder[0] == color else set()
        return protocol.encode_robot_control_response(errors, ids, held)

    def _apply_move(self, color: TeamColor, move: protocol.Move) -> str:
        if not 0 <= move.id < SLOTS_PER_TEAM:
            return f"no robot {color} {move.id}: ids are 0..15"
        slot = slot_of(color, move.id)
        w = self.world
        if w.kind[slot] == ABSENT:
            return f"no robot {color} {move.id} on the field"
        kicker = (move.kick_speed, move.kick_angle, move.dribbler_speed)
        if not all(math.isfinite(v) for v in kicker):
            return f"robot {color} {move.id}: kick or dribbler is not finite"
        if move.frame is None:
            return self._arm_only(slot, move) if any(kicker) else ""
        if not all(math.isfinite(v) for v in move.values):
            return f"robot {color} {move.id}: velocity is not finite"
        kick, chip, dribbler = self._kicker(move)
        if move.frame == "wheels":
            fr, br, bl, fl = move.values
            # Wheels 1-4 sit at 40, 140, 220, 320 degrees: front-left, back-left, back-right,
            # front-right.
            fwd, left, ang = self.kinematics.body_velocity((fl, bl, br, fr))
            frame = "local"
            values: tuple[float, ...] = (fwd, left, ang)
        else:
            frame = move.frame
            values = move.values
        if len(values) != 3:
            return f"robot {color} {move.id}: a move has three values"
        t = w.t_ns
        if w.kind[slot] == MOTOR:
            if frame == "global":
                c, s = math.cos(w.theta[slot]), math.sin(w.theta[slot])
                vx, vy, ang = values
                values = (c * vx + s * vy, -s * vx + c * vy, ang)
            cmd = RobotCommand(
                id=move.id,
                forward=values[0],
                left=values[1],
                angular=values[2],
                kick=0.0 if chip else kick,
                chip=kick if chip else 0.0,
                dribbler=dribbler,
            )
            fw = self.firmware[slot]
            fw.on_command(cmd, t)
            if color == self.own_color:
                self._note_command(cmd, t)
            if chip:
                w.chip_angle[slot] = math.radians(move.kick_angle)
            self._actuate(slot, fw, t)
            return ""
        w.arm(slot, kick, chip, dribbler, math.radians(move.kick_angle) if chip else None)
        w.kind[slot] = KINEMATIC
        self.paths.pop(slot, None)
        w.kin_cmd[slot] = values
        w.kin_local[slot] = frame == "local"
        self.protocol_ns[slot] = t
        return ""

    def _arm_only(self, slot: int, move: protocol.Move) -> str:
        """A RobotCommand without a move: the velocity stays as commanded, the kicker and the
        dribbler take the new values."""
        w = self.world
        kick, chip, dribbler = self._kicker(move)
        t = w.t_ns
        if w.kind[slot] == MOTOR:
            fw = self.firmware[slot]
            last = fw.command
            if last is None or last.stop or fw.target(t) is None:
                last = RobotCommand(id=move.id)
            fw.on_command(
                replace(
                    last, kick=0.0 if chip else kick, chip=kick if chip else 0.0, dribbler=dribbler
                ),
                t,
            )
            if chip:
                w.chip_angle[slot] = math.radians(move.kick_angle)
            self._actuate(slot, fw, t)
            return ""
        w.arm(slot, kick, chip, dribbler, math.radians(move.kick_angle) if chip else None)
        self.protocol_ns[slot] = t
        return ""

    def _kicker(self, move: protocol.Move) -> tuple[float, bool, float]:
        """A RobotCommand's kick speed (m/s), chip or not, and dribbler level 0..1."""
        kick = max(0.0, move.kick_speed)
        chip = kick > 0.0 and move.kick_angle > 0.0
        rpm = self.config.radio.dribbler_max_rpm
        dribbler = 0.0
        if move.dribbler_speed > 0.0:
            dribbler = min(1.0, move.dribbler_speed / rpm) if rpm > 0.0 else 1.0
        return kick, chip, dribbler

    def handle_simulator_command(self, data: bytes) -> bytes:
        """A SimulatorCommand (teleports, speed); returns the SimulatorResponse."""
        self.counters.control_messages += 1
        try:
            control = protocol.decode_simulator_command(data)
        except protocol.ProtocolError as exc:
            self.counters.protocol_errors += 1
            return protocol.encode_simulator_response([(exc.code, str(exc))])
        errors: list[tuple[str, str]] = []
        if control.ball is not None:
            self._teleport_ball(control.ball)
        for tele in control.robots:
            problem = self._teleport_robot(tele)
            if problem:
                errors.append(("TELEPORT", problem))
        if control.speed is not None:
            if math.isfinite(control.speed) and control.speed > 0.0:
                self.requested_speed = control.speed
            else:
                errors.append(("SPEED", f"simulation_speed {control.speed} is not positive"))
        self.counters.protocol_errors += len(errors)
        return protocol.encode_simulator_response(errors)

    def _teleport_ball(self, b: protocol.BallTeleport) -> None:
        w = self.world
        s = w.ball.state() if w.ball.present else None
        cur = (0.0,) * 6 if s is None else (s.x, s.y, s.z, s.vx, s.vy, s.vz)
        values = (b.x, b.y, b.z, b.vx, b.vy, b.vz)
        if not all(v is None or math.isfinite(v) for v in values):
            return
        x, y, z, vx, vy, vz = (c if v is None else v for v, c in zip(values, cur, strict=True))
        w.place_ball(x, y, vx, vy, z=z, vz=vz, roll=bool(b.roll))

    def _teleport_robot(self, t: protocol.RobotTeleport) -> str:
        if not 0 <= t.id < SLOTS_PER_TEAM:
            return f"robot id {t.id} outside 0..15"
        values = (t.x, t.y, t.orientation, t.vx, t.vy, t.v_angular)
        if not all(v is None or math.isfinite(v) for v in values):
            return f"robot {t.color} {t.id}: a value is not finite"
        slot = slot_of(t.color, t.id)
        w = self.world
        if t.present is False:
            w.remove(slot)
            self.paths.pop(slot, None)
            self.protocol_ns.pop(slot, None)
            return ""
        absent = w.kind[slot] == ABSENT
        if absent and (t.x is None or t.y is None):
            return f"robot {t.color} {t.id} is not on the field: give x and y to add it"
        cur = w.pose(slot)
        x = cur.x if t.x is None else t.x
        y = cur.y if t.y is None else t.y
        theta = cur.theta if t.orientation is None else t.orientation
        vx = 0.0 if t.vx is None else t.vx
        vy = 0.0 if t.vy is None else t.vy
        om = 0.0 if t.v_angular is None else t.v_angular
        if t.color == self.own_color:
            if absent:
                self.add_own(t.id, x, y, theta)
            w.set_pose(slot, x, y, theta, vx, vy, om)
        else:
            # A teleported opponent leaves its script and holds the given velocity.
            self.paths.pop(slot, None)
            w.place(slot, KINEMATIC, x, y, theta, vx, vy, om)
        return ""
