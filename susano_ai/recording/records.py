"""The tick record and raw datagrams, as project dataclasses, and their protobuf converters.

:class:`TickRecord` is what the tick loop hands to the recorder once per tick. The converters
:func:`tick_to_proto` / :func:`proto_to_tick` are pure and lossless (NaN and infinities included);
they are the only place the recording's ``_pb2`` classes meet the rest of the code.
Units as everywhere: positions mm, velocities m/s, angles rad, times integer ns.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..field import FieldGeometry
from ..planner.types import BodyVelocity, Decision
from ..proto import susano_record_pb2 as pb
from ..tick.record import LinkStatus, RawDatagram, RobotIntent, TickRecord
from ..world import BallState, RobotState, WorldState

# ---------------------------------------------------------------------------------------------
# Datagrams


def datagram_to_proto(t_recv_ns: int, data: bytes, source: str = "") -> pb.Datagram:
    return pb.Datagram(t_recv_ns=t_recv_ns, data=data, source=source)


def proto_to_datagram(msg: pb.Datagram) -> RawDatagram:
    return RawDatagram(t_recv_ns=msg.t_recv_ns, data=bytes(msg.data), source=msg.source)


# ---------------------------------------------------------------------------------------------
# Gap markers


@dataclass(frozen=True, slots=True)
class RecordingGap:
    """What the recorder lost between two markers (channel /recording/gap, docs/recording.md).

    Times are the lost items' own times (a tick's ``t_ns``, a datagram's ``t_recv_ns``);
    ``first_tick`` / ``last_tick`` are -1 when no tick record was lost. ``queue_full``,
    ``write_failed`` and ``unencodable`` split the lost items by cause."""

    t_first_ns: int
    t_last_ns: int
    ticks: int = 0
    datagrams: int = 0
    datagram_bytes: int = 0
    first_tick: int = -1
    last_tick: int = -1
    queue_full: int = 0
    write_failed: int = 0
    unencodable: int = 0
    error: str = ""

    @property
    def items(self) -> int:
        return self.ticks + self.datagrams


def gap_to_proto(gap: RecordingGap) -> pb.Gap:
    return pb.Gap(
        t_first_ns=gap.t_first_ns,
        t_last_ns=gap.t_last_ns,
        ticks=gap.ticks,
        datagrams=gap.datagrams,
        datagram_bytes=gap.datagram_bytes,
        first_tick=gap.first_tick,
        last_tick=gap.last_tick,
        queue_full=gap.queue_full,
        write_failed=gap.write_failed,
        unencodable=gap.unencodable,
        error=gap.error,
    )


def proto_to_gap(m: pb.Gap) -> RecordingGap:
    return RecordingGap(
        t_first_ns=m.t_first_ns,
        t_last_ns=m.t_last_ns,
        ticks=m.ticks,
        datagrams=m.datagrams,
        datagram_bytes=m.datagram_bytes,
        first_tick=m.first_tick,
        last_tick=m.last_tick,
        queue_full=m.queue_full,
        write_failed=m.write_failed,
        unencodable=m.unencodable,
        error=m.error,
    )


# ---------------------------------------------------------------------------------------------
# Tick record -> protobuf


def _fill_robot(out: pb.Robot, r: RobotState) -> None:
    out.id = r.id
    out.x = r.x
    out.y = r.y
    out.theta = r.theta
    out.vx = r.vx
    out.vy = r.vy
    out.omega = r.omega
    out.last_seen_ns = r.last_seen_ns


def _fill_field(out: pb.Field, f: FieldGeometry) -> None:
    out.name = f.name
    out.length = f.length
    out.width = f.width
    out.goal_width = f.goal_width
    out.goal_depth = f.goal_depth
    out.boundary_width = f.boundary_width
    out.boundary_width_goal_line = f.boundary_width_goal_line
    out.penalty_depth = f.penalty_depth
    out.penalty_width = f.penalty_width
    out.center_circle_radius = f.center_circle_radius
    out.robot_radius = f.robot_radius
    out.ball_radius = f.ball_radius


def _fill_world(out: pb.World, w: WorldState) -> None:
    out.t_ns = w.t_ns
    for r in w.own:
        _fill_robot(out.own.add(), r)
    for r in w.opponents:
        _fill_robot(out.opponents.add(), r)
    if w.ball is not None:
        b = out.ball
        b.x = w.ball.x
        b.y = w.ball.y
        b.vx = w.ball.vx
        b.vy = w.ball.vy
        b.last_seen_ns = w.ball.last_seen_ns
    _fill_field(out.field, w.field)


def _fill_decision(out: pb.Decision, d: Decision) -> None:
    out.robot_id = d.robot_id
    out.target_x = d.target_x
    out.target_y = d.target_y
    out.dist_to_target = d.dist_to_target
    out.blocker_id = d.blocker_id
    out.side = d.side
    out.ttp_x = d.ttp_x
    out.ttp_y = d.ttp_y
    out.inside_ecr = d.inside_ecr
    out.cap_distance = d.cap_distance
    out.cap_turning = d.cap_turning
    out.cap_rule = d.cap_rule
    out.sp_max = d.sp_max
    out.speed = d.speed
    out.heading = d.heading
    c = out.command
    c.forward = d.command.forward
    c.left = d.command.left
    c.angular = d.command.angular
    out.settled = d.settled
    out.note = d.note


def tick_to_proto(rec: TickRecord) -> pb.TickRecord:
    """The protobuf message for one tick record (lossless)."""
    out = pb.TickRecord(
        tick=rec.tick,
        t_ns=rec.t_ns,
        scheduled_ns=rec.scheduled_ns,
        lateness_ns=rec.lateness_ns,
        predict_ns=rec.predict_ns,
        vision_age_ns=rec.vision_age_ns,
        safety=rec.safety,
        referee_command=rec.referee_command,
        radio_frames=rec.radio_frames,
        stage_ns=rec.stage_ns,
        counts=rec.counts,
        errors=rec.errors,
        game_state=rec.game_state,
    )
    for rid in sorted(rec.constraints):
        out.constraints.add(robot_id=rid, names=rec.constraints[rid])
    for i in rec.intents:
        out.intents.add(
            robot_id=i.robot_id, role=i.role, skill=i.skill, phase=i.phase,
            target_x=i.target_x, target_y=i.target_y, kick=i.kick, chip=i.chip,
            dribbler=i.dribbler,
        )  # fmt: skip
    if rec.world is not None:
        _fill_world(out.world, rec.world)
    for d in rec.decisions:
        _fill_decision(out.decisions.add(), d)
    link = out.link
    link.backend = rec.link.backend
    link.state = rec.link.state
    link.counters.update(rec.link.counters)
    return out


# ---------------------------------------------------------------------------------------------
# protobuf -> tick record


def _robot(m: pb.Robot) -> RobotState:
    return RobotState(m.id, m.x, m.y, m.theta, m.vx, m.vy, m.omega, m.last_seen_ns)


def _field(m: pb.Field) -> FieldGeometry:
    return FieldGeometry(
        name=m.name,
        length=m.length,
        width=m.width,
        goal_width=m.goal_width,
        goal_depth=m.goal_depth,
        boundary_width=m.boundary_width,
        boundary_width_goal_line=m.boundary_width_goal_line,
        penalty_depth=m.penalty_depth,
        penalty_width=m.penalty_width,
        center_circle_radius=m.center_circle_radius,
        robot_radius=m.robot_radius,
        ball_radius=m.ball_radius,
    )


def _world(m: pb.World) -> WorldState:
    ball = None
    if m.HasField("ball"):
        b = m.ball
        ball = BallState(b.x, b.y, b.vx, b.vy, b.last_seen_ns)
    return WorldState(
        t_ns=m.t_ns,
        own=tuple(_robot(r) for r in m.own),
        opponents=tuple(_robot(r) for r in m.opponents),
        ball=ball,
        field=_field(m.field),
    )


def _decision(m: pb.Decision) -> Decision:
    c = m.command
    return Decision(
        robot_id=m.robot_id,
        target_x=m.target_x,
        target_y=m.target_y,
        dist_to_target=m.dist_to_target,
        blocker_id=m.blocker_id,
        side=m.side,
        ttp_x=m.ttp_x,
        ttp_y=m.ttp_y,
        inside_ecr=m.inside_ecr,
        cap_distance=m.cap_distance,
        cap_turning=m.cap_turning,
        cap_rule=m.cap_rule,
        sp_max=m.sp_max,
        speed=m.speed,
        heading=m.heading,
        command=BodyVelocity(c.forward, c.left, c.angular),
        settled=m.settled,
        note=m.note,
    )


def proto_to_tick(m: pb.TickRecord) -> TickRecord:
    """The project's tick record from its protobuf message (inverse of :func:`tick_to_proto`)."""
    return TickRecord(
        tick=m.tick,
        t_ns=m.t_ns,
        scheduled_ns=m.scheduled_ns,
        lateness_ns=m.lateness_ns,
        predict_ns=m.predict_ns,
        vision_age_ns=m.vision_age_ns,
        safety=m.safety,
        referee_command=m.referee_command,
        world=_world(m.world) if m.HasField("world") else None,
        decisions=tuple(_decision(d) for d in m.decisions),
        radio_frames=tuple(bytes(f) for f in m.radio_frames),
        link=LinkStatus(m.link.backend, m.link.state, dict(sorted(m.link.counters.items()))),
        stage_ns=dict(sorted(m.stage_ns.items())),
        counts=dict(sorted(m.counts.items())),
        errors=tuple(m.errors),
        game_state=m.game_state,
        constraints={c.robot_id: tuple(c.names) for c in m.constraints},
        intents=tuple(
            RobotIntent(
                i.robot_id,
                i.role,
                i.skill,
                i.phase,
                i.target_x,
                i.target_y,
                i.kick,
                i.chip,
                i.dribbler,
            )
            for i in m.intents
        ),
    )


def encode_tick(rec: TickRecord) -> bytes:
    """The serialized protobuf of one tick record (what the /tick channel carries)."""
    return tick_to_proto(rec).SerializeToString()


def decode_tick(data: bytes) -> TickRecord:
    """A tick record from the bytes of one /tick message; raises ValueError on bad bytes."""
    try:
        msg = pb.TickRecord.FromString(data)
    except Exception as exc:  # protobuf's DecodeError
        raise ValueError(f"not a susano_ai.record.TickRecord: {exc}") from None
    return proto_to_tick(msg)
