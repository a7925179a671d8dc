"""The official simulation protocol, decoded into the simulator's own values (pure codec).

Robot control (UDP 10301 blue / 10302 yellow): ``RobotControl`` in, ``RobotControlResponse`` out.
Simulator control (UDP 10300): ``SimulatorCommand`` in, ``SimulatorResponse`` out. The protocol's
units are m, m/s, rad and rad/s in SSL-Vision's frame; this module converts positions to mm.
No protobuf type leaves this module.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Literal

from google.protobuf.message import DecodeError

from ..proto import (
    ssl_gc_common_pb2,
    ssl_simulation_control_pb2,
    ssl_simulation_robot_control_pb2,
    ssl_simulation_robot_feedback_pb2,
)
from ..settings import TeamColor

MoveFrame = Literal["local", "global", "wheels"]


class ProtocolError(ValueError):
    """Bytes that are not a valid message; ``code`` goes into the response's SimulatorError."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code


@dataclass(frozen=True, slots=True)
class Move:
    """One robot's move command. ``frame`` says what ``values`` are: local (forward, left m/s,
    angular rad/s CCW), global (x, y m/s in the vision frame, angular), or wheels (front_right,
    back_right, back_left, front_left surface speeds, m/s). ``values`` is empty when the command
    carried no move. ``kick_speed`` (m/s, 0: no kick) leaves at ``kick_angle`` degrees above the
    ground (0: a straight kick, else a chip); ``dribbler_speed`` is in rpm (0: off)."""

    id: int
    frame: MoveFrame | None
    values: tuple[float, ...]
    kick_speed: float = 0.0
    kick_angle: float = 0.0
    dribbler_speed: float = 0.0


@dataclass(frozen=True, slots=True)
class RobotTeleport:
    color: TeamColor
    id: int
    x: float | None  # mm
    y: float | None
    orientation: float | None
    vx: float | None  # m/s
    vy: float | None
    v_angular: float | None
    present: bool | None


@dataclass(frozen=True, slots=True)
class BallTeleport:
    x: float | None  # mm
    y: float | None
    vx: float | None  # m/s
    vy: float | None
    z: float | None = None  # mm above the ground
    vz: float | None = None  # m/s
    roll: bool | None = None  # rolling already (else a moving ball slides first)


@dataclass(frozen=True, slots=True)
class SimulatorControl:
    ball: BallTeleport | None
    robots: tuple[RobotTeleport, ...]
    speed: float | None


def decode_robot_control(data: bytes) -> list[Move]:
    msg = ssl_simulation_robot_control_pb2.RobotControl()
    try:
        msg.ParseFromString(data)
    except DecodeError as exc:
        raise ProtocolError("PARSE", f"not a RobotControl message: {exc}") from None
    moves = []
    for cmd in msg.robot_commands:
        frame: MoveFrame | None = None
        values: tuple[float, ...] = ()
        if cmd.HasField("move_command"):
            which = cmd.move_command.WhichOneof("command")
            if which == "local_velocity":
                lv = cmd.move_command.local_velocity
                frame, values = "local", (lv.forward, lv.left, lv.angular)
            elif which == "global_velocity":
                gv = cmd.move_command.global_velocity
                frame, values = "global", (gv.x, gv.y, gv.angular)
            elif which == "wheel_velocity":
                wv = cmd.move_command.wheel_velocity
                frame = "wheels"
                values = (wv.front_right, wv.back_right, wv.back_left, wv.front_left)
        moves.append(
            Move(
                id=cmd.id,
                frame=frame,
                values=values,
                kick_speed=float(cmd.kick_speed),
                kick_angle=float(cmd.kick_angle),
                dribbler_speed=float(cmd.dribbler_speed),
            )
        )
    return moves


def _opt(msg: object, name: str, scale: float = 1.0) -> float | None:
    if msg.HasField(name):  # type: ignore[attr-defined]
        return float(getattr(msg, name)) * scale
    return None


def decode_simulator_command(data: bytes) -> SimulatorControl:
    msg = ssl_simulation_control_pb2.SimulatorCommand()
    try:
        msg.ParseFromString(data)
    except DecodeError as exc:
        raise ProtocolError("PARSE", f"not a SimulatorCommand message: {exc}") from None
    if not msg.HasField("control"):
        return SimulatorControl(ball=None, robots=(), speed=None)
    c = msg.control
    ball = None
    if c.HasField("teleport_ball"):
        b = c.teleport_ball
        ball = BallTeleport(
            x=_opt(b, "x", 1000.0),
            y=_opt(b, "y", 1000.0),
            vx=_opt(b, "vx"),
            vy=_opt(b, "vy"),
            z=_opt(b, "z", 1000.0),
            vz=_opt(b, "vz"),
            roll=b.roll if b.HasField("roll") else None,
        )
    robots = []
    for t in c.teleport_robot:
        team = t.id.team if t.id.HasField("team") else ssl_gc_common_pb2.UNKNOWN
        if team == ssl_gc_common_pb2.BLUE:
            color: TeamColor = "blue"
        elif team == ssl_gc_common_pb2.YELLOW:
            color = "yellow"
        else:
            raise ProtocolError("TELEPORT_TEAM", "TeleportRobot needs id.team BLUE or YELLOW")
        robots.append(
            RobotTeleport(
                color=color,
                id=t.id.id,
                x=_opt(t, "x", 1000.0),
                y=_opt(t, "y", 1000.0),
                orientation=_opt(t, "orientation"),
                vx=_opt(t, "v_x"),
                vy=_opt(t, "v_y"),
                v_angular=_opt(t, "v_angular"),
                present=t.present if t.HasField("present") else None,
            )
        )
    speed = _opt(c, "simulation_speed")
    return SimulatorControl(ball=ball, robots=tuple(robots), speed=speed)


def encode_robot_control_response(
    errors: Sequence[tuple[str, str]],
    feedback_ids: Sequence[int],
    ball_contact: Collection[int] = (),
) -> bytes:
    """The answer: the errors, and one RobotFeedback per id (``dribbler_ball_contact`` set for
    the ids in ``ball_contact``)."""
    msg = ssl_simulation_robot_feedback_pb2.RobotControlResponse()
    for code, text in errors:
        e = msg.errors.add()
        e.code = code
        e.message = text
    for rid in feedback_ids:
        f = msg.feedback.add()
        f.id = rid
        f.dribbler_ball_contact = rid in ball_contact
    return msg.SerializeToString()


def decode_ball_contacts(data: bytes) -> dict[int, bool]:
    """``dribbler_ball_contact`` per robot id of a RobotControlResponse (for clients, tests)."""
    msg = ssl_simulation_robot_feedback_pb2.RobotControlResponse()
    try:
        msg.ParseFromString(data)
    except DecodeError as exc:
        raise ProtocolError("PARSE", f"not a RobotControlResponse: {exc}") from None
    return {f.id: f.dribbler_ball_contact for f in msg.feedback}


def encode_simulator_response(errors: Sequence[tuple[str, str]]) -> bytes:
    msg = ssl_simulation_control_pb2.SimulatorResponse()
    for code, text in errors:
        e = msg.errors.add()
        e.code = code
        e.message = text
    return msg.SerializeToString()


# Encoders for clients (tests, tools): the same messages from the other side.


def encode_robot_control(moves: Sequence[Move]) -> bytes:
    msg = ssl_simulation_robot_control_pb2.RobotControl()
    for move in moves:
        cmd = msg.robot_commands.add()
        cmd.id = move.id
        v = move.values
        if move.frame == "local":
            lv = cmd.move_command.local_velocity
            lv.forward, lv.left, lv.angular = v
        elif move.frame == "global":
            gv = cmd.move_command.global_velocity
            gv.x, gv.y, gv.angular = v
        elif move.frame == "wheels":
            wv = cmd.move_command.wheel_velocity
            wv.front_right, wv.back_right, wv.back_left, wv.front_left = v
        if move.kick_speed:
            cmd.kick_speed = move.kick_speed
            cmd.kick_angle = move.kick_angle
        if move.dribbler_speed:
            cmd.dribbler_speed = move.dribbler_speed
    return msg.SerializeToString()


def encode_simulator_command(control: SimulatorControl) -> bytes:
    msg = ssl_simulation_control_pb2.SimulatorCommand()
    c = msg.control
    if control.ball is not None:
        b = control.ball
        tb = c.teleport_ball
        ball_fields = (
            ("x", b.x, 1e-3),
            ("y", b.y, 1e-3),
            ("z", b.z, 1e-3),
            ("vx", b.vx, 1.0),
            ("vy", b.vy, 1.0),
            ("vz", b.vz, 1.0),
        )
        for name, value, scale in ball_fields:
            if value is not None:
                setattr(tb, name, value * scale)
        if b.roll is not None:
            tb.roll = b.roll
    for r in control.robots:
        t = c.teleport_robot.add()
        t.id.id = r.id
        t.id.team = ssl_gc_common_pb2.BLUE if r.color == "blue" else ssl_gc_common_pb2.YELLOW
        fields = (
            ("x", r.x, 1e-3),
            ("y", r.y, 1e-3),
            ("orientation", r.orientation, 1.0),
            ("v_x", r.vx, 1.0),
            ("v_y", r.vy, 1.0),
            ("v_angular", r.v_angular, 1.0),
        )
        for name, value, scale in fields:
            if value is not None:
                setattr(t, name, value * scale)
        if r.present is not None:
            t.present = r.present
    if control.speed is not None:
        c.simulation_speed = control.speed
    return msg.SerializeToString()


def decode_response_errors(data: bytes) -> list[tuple[str, str]]:
    """Errors of a SimulatorResponse or RobotControlResponse (field 1 in both)."""
    msg = ssl_simulation_control_pb2.SimulatorResponse()
    try:
        msg.ParseFromString(data)
    except DecodeError as exc:
        raise ProtocolError("PARSE", f"not a response: {exc}") from None
    return [(e.code, e.message) for e in msg.errors]
