"""One tick of the team AI, pure apart from its inputs and outputs.

``TickCore.step`` takes the raw datagrams that arrived since the last tick (with their receive
times), the live control commands, and the tick's time; it decodes and tracks, predicts the world to
the tick time plus the command latency, plans every own robot, and returns the robot commands, the
radio payload and everything the tick record needs. Given the same inputs from the same starting
state it returns the same outputs: replay runs this same code on a recording's inputs.

Safety lives here, not in the edges: stale vision, HALT, a live halt and shutdown all command
every robot to stop; a planner exception for one robot stops that robot and is reported once.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from ..config import Config
from ..field import FieldGeometry
from ..planner.planner import plan
from ..planner.types import Decision, Goal, Limits, PlannerState
from ..radio.payload import encode_frames
from ..radio.types import RobotCommand
from ..referee import RefereeDecoder, RefereeState
from ..settings import PlannerSettings
from ..tracker import Tracker, side_from_referee
from ..vision.codec import DecoderLimits, VisionDecoder
from ..vision.frames import CameraFrame, GeometryFrame
from ..world import RobotState, WorldState
from .goals import ControlCommand, GoalBook, clamp_to_field
from .record import (
    SAFETY_HALT,
    SAFETY_OK,
    SAFETY_SHUTDOWN,
    SAFETY_VISION_STALE,
    TOPIC_CONTROL,
    TOPIC_REFEREE,
    TOPIC_VISION,
    LinkStatus,
    TickRecord,
)
from .rules import rule_state

MAX_ROBOTS_PER_FRAME = 16

PlanFn = Callable[
    [PlannerState, RobotState, Goal, WorldState, FieldGeometry, Limits, PlannerSettings],
    tuple[PlannerState, Decision],
]


@dataclass(frozen=True, slots=True)
class TickInputs:
    """What arrived since the previous tick: (receive time ns, bytes) per datagram."""

    vision: Sequence[tuple[int, bytes]] = ()
    referee: Sequence[tuple[int, bytes]] = ()
    control: Sequence[ControlCommand] = ()


@dataclass(frozen=True, slots=True)
class TickOutput:
    tick: int
    t_ns: int
    predict_ns: int
    safety: str
    referee_command: str
    world: WorldState | None
    decisions: tuple[Decision, ...]
    commands: tuple[RobotCommand, ...]
    frames: tuple[bytes, ...]  # the radio payloads carrying ``commands`` (docs/radio.md)
    vision_age_ns: int
    stage_ns: Mapping[str, int]
    counts: Mapping[str, int]
    errors: tuple[str, ...] = field(default=())
    new_errors: tuple[str, ...] = field(default=())  # errors not reported before (log these)

    def record(
        self,
        scheduled_ns: int,
        lateness_ns: int,
        link: LinkStatus,
        *,
        stage_ns: Mapping[str, int] | None = None,
        counts: Mapping[str, int] | None = None,
        errors: Sequence[str] = (),
    ) -> TickRecord:
        """The tick record of this output; the edges add what only they know (the link, their
        own stage times, counters and errors)."""
        return TickRecord(
            tick=self.tick,
            t_ns=self.t_ns,
            scheduled_ns=scheduled_ns,
            lateness_ns=lateness_ns,
            predict_ns=self.predict_ns,
            vision_age_ns=self.vision_age_ns,
            safety=self.safety,
            referee_command=self.referee_command,
            world=self.world,
            decisions=self.decisions,
            radio_frames=self.frames,
            link=link,
            stage_ns={**self.stage_ns, **(stage_ns or {})},
            counts={**self.counts, **(counts or {})},
            errors=self.errors + tuple(errors),
        )


class DatagramSink(Protocol):
    def record_datagram(
        self, topic: str, t_recv_ns: int, data: bytes, source: str = ""
    ) -> bool: ...


def record_inputs(sink: DatagramSink, inputs: TickInputs, t_ns: int) -> None:
    """Hand a tick's raw inputs to the recorder: datagrams with their receive times, control
    commands (as the JSON the control socket speaks) with the time of the tick that applied them."""
    for t_recv, data in inputs.vision:
        sink.record_datagram(TOPIC_VISION, t_recv, data, "vision")
    for t_recv, data in inputs.referee:
        sink.record_datagram(TOPIC_REFEREE, t_recv, data, "referee")
    for command in inputs.control:
        sink.record_datagram(TOPIC_CONTROL, t_ns, json.dumps(command.to_json()).encode(), "control")


class TickCore:
    """The middle of the system: datagrams in, robot commands out, one call per tick."""

    def __init__(
        self,
        cfg: Config,
        *,
        perf_ns: Callable[[], int] = lambda: 0,
        planner: PlanFn = plan,
    ) -> None:
        self._cfg = cfg
        self._perf = perf_ns
        self._plan = planner
        limits = DecoderLimits(
            outside_margin_mm=cfg.vision.outside_margin_mm,
            time_reset_frames=cfg.vision.time_reset_frames,
        )
        self.decoder = VisionDecoder(cfg.geometry, limits)
        self.referee_decoder = RefereeDecoder(cfg.referee.time_reset_packets)
        self.tracker = Tracker(cfg.team, cfg.tracker, cfg.geometry)
        formations = cfg.goals.formations if cfg.goals.source == "formation" else {}
        self.goals = GoalBook(formations, keeper_id=cfg.team.keeper_id)
        self.referee: RefereeState | None = None
        self._states: dict[int, PlannerState] = {}
        self._last_vision_ns: int | None = None
        self._known_ids: set[int] = set(cfg.team.robot_ids)
        self._reported: set[str] = set()
        self._seq = 0
        self._latency_ns = round(cfg.tick.command_latency_ms * 1e6)
        self._stale_ns = round(cfg.safety.vision_stale_ms * 1e6)
        self.counts: Counter[str] = Counter()

    # -----------------------------------------------------------------------------------------

    def step(
        self, tick: int, t_ns: int, inputs: TickInputs, *, shutdown: bool = False
    ) -> TickOutput:
        perf = self._perf
        stage: dict[str, int] = {}
        errors: list[str] = []
        p0 = perf()
        for command in inputs.control:
            self.goals.apply(command)
        self._ingest(inputs)
        p1 = perf()
        stage["ingest"] = p1 - p0

        predict_ns = t_ns + self._latency_ns
        world = self.tracker.predict(predict_ns) if self._last_vision_ns is not None else None
        p2 = perf()
        stage["predict"] = p2 - p1

        vision_age = -1 if self._last_vision_ns is None else t_ns - self._last_vision_ns
        referee_command = self.referee.command if self.referee is not None else ""
        rules = rule_state(
            referee_command or None, self._cfg.planner.sp_max, self._cfg.safety.stop_speed
        )
        if shutdown:
            safety = SAFETY_SHUTDOWN
        elif self._last_vision_ns is None or vision_age > self._stale_ns:
            safety = SAFETY_VISION_STALE
        elif rules.halt or self.goals.halted:
            safety = SAFETY_HALT
        else:
            safety = SAFETY_OK

        decisions: list[Decision] = []
        commands: dict[int, RobotCommand] = {}
        if world is not None:
            for robot in world.own:
                self._known_ids.add(robot.id)
        wanted = self._controlled_ids(world)
        if safety == SAFETY_OK and world is not None:
            goals = self.goals.goals(sorted(wanted), referee_command or None)
            for robot in world.own:
                if robot.id not in wanted:
                    continue
                goal = goals.get(robot.id)
                if goal is None:
                    self._states.pop(robot.id, None)
                    commands[robot.id] = RobotCommand.halt(robot.id)
                    continue
                f = world.field
                goal = clamp_to_field(goal, f.half_length, f.half_width, f.robot_radius)
                state = self._states.get(robot.id, PlannerState())
                try:
                    new_state, decision = self._plan(
                        state, robot, goal, world, world.field, rules.limits, self._cfg.planner
                    )
                except Exception as exc:  # one robot's failure must not stop the others
                    errors.append(f"planner robot {robot.id}: {type(exc).__name__}: {exc}")
                    self._states.pop(robot.id, None)
                    commands[robot.id] = RobotCommand.halt(robot.id)
                    self.counts["planner_errors"] += 1
                    continue
                self._states[robot.id] = new_state
                decisions.append(decision)
                c = decision.command
                commands[robot.id] = RobotCommand(
                    robot.id, c.forward, c.left, c.angular, stop=decision.settled
                )
        else:
            self._states.clear()  # a fresh start (SP0 ramp) once moving is allowed again
        for rid in sorted(self._known_ids):
            if rid not in commands:
                commands[rid] = RobotCommand.halt(rid)
        p3 = perf()
        stage["plan"] = p3 - p2

        ordered = tuple(commands[rid] for rid in sorted(commands)[:MAX_ROBOTS_PER_FRAME])
        frames = encode_frames(self._seq, ordered)
        self._seq = (self._seq + 1) & 0xFFFF
        stage["encode"] = perf() - p3

        counts = dict(self.counts)
        for reason, n in self.decoder.rejections.items():
            counts[f"vision_rejected.{reason}"] = n
        for reason, n in self.referee_decoder.rejections.items():
            counts[f"referee_rejected.{reason}"] = n
        new_errors = tuple(e for e in errors if e not in self._reported)
        self._reported.update(new_errors)
        return TickOutput(
            tick=tick,
            t_ns=t_ns,
            predict_ns=predict_ns,
            safety=safety,
            referee_command=referee_command,
            world=world,
            decisions=tuple(decisions),
            commands=ordered,
            frames=frames,
            vision_age_ns=vision_age,
            stage_ns=stage,
            counts=counts,
            errors=tuple(errors),
            new_errors=new_errors,
        )

    def stop_commands(self) -> tuple[RobotCommand, ...]:
        """A stop for every robot this AI has commanded or been told about."""
        return tuple(
            RobotCommand.halt(rid) for rid in sorted(self._known_ids)[:MAX_ROBOTS_PER_FRAME]
        )

    def failed_step(self, tick: int, t_ns: int, error: str) -> TickOutput:
        """What a tick outputs when ``step`` itself raised: every robot stops (safety "halt"),
        the error is in the record, and the next tick tries again."""
        commands = self.stop_commands()
        frames = encode_frames(self._seq, commands)
        self._seq = (self._seq + 1) & 0xFFFF
        self.counts["tick_errors"] += 1
        new = () if error in self._reported else (error,)
        self._reported.add(error)
        return TickOutput(
            tick=tick,
            t_ns=t_ns,
            predict_ns=t_ns,
            safety=SAFETY_HALT,
            referee_command=self.referee.command if self.referee is not None else "",
            world=None,
            decisions=(),
            commands=commands,
            frames=frames,
            vision_age_ns=-1 if self._last_vision_ns is None else t_ns - self._last_vision_ns,
            stage_ns={},
            counts=dict(self.counts),
            errors=(error,),
            new_errors=new,
        )

    # -----------------------------------------------------------------------------------------

    def _ingest(self, inputs: TickInputs) -> None:
        for t_recv, data in inputs.referee:
            state = self.referee_decoder.decode(data, t_recv)
            if state is None:
                continue
            self.referee = state
            side = state.blue_team_on_positive_half
            if self._cfg.team.side_from_referee and side is not None:
                self.tracker.set_side(side_from_referee(self._cfg.team.color, side))
        for t_recv, data in inputs.vision:
            for item in self.decoder.decode(data, t_recv):
                if isinstance(item, CameraFrame):
                    self.tracker.update(item)
                    self._last_vision_ns = t_recv
                elif isinstance(item, GeometryFrame) and not self._cfg.field.pin:
                    self.tracker.update_geometry(item)

    def _controlled_ids(self, world: WorldState | None) -> set[int]:
        allowed = set(self._cfg.team.robot_ids)
        seen = {r.id for r in world.own} if world is not None else set()
        return (seen & allowed) if allowed else seen
