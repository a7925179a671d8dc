"""One tick of the team AI, pure apart from its inputs and outputs.

``TickCore.step`` takes the raw datagrams that arrived since the last tick (with their receive
times), the live control commands, and the tick's time; it decodes and tracks, predicts the world to
the tick time plus the command latency, plans every own robot, and returns the robot commands, the
radio payload and everything the tick record needs. Given the same inputs from the same starting
state it returns the same outputs: replay runs this same code on a recording's inputs.

Safety lives here, not in the edges: stale vision, HALT, a live halt and shutdown all command
every robot to stop; a robot no camera has seen for ``safety.robot_stale_ms`` is stopped while
the others drive on; a planner exception for one robot stops that robot and is reported once.
Each safety condition's start and end is reported once, as a :class:`SafetyEvent` of the tick
where it happens (the daemon logs them).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

from ..config import Config
from ..datagram import Datagram
from ..field import FieldGeometry
from ..planner.improved import planned_velocity
from ..planner.planner import plan
from ..planner.types import Decision, Goal, Limits, PlannerState
from ..radio.payload import encode_frames
from ..radio.types import RobotCommand
from ..referee import RefereeState
from ..settings import PlannerSettings
from ..tracker import Tracker
from ..units import ms_to_ns
from ..world import RobotState, WorldState
from .constraints import (
    Box,
    Constraints,
    Disc,
    ball_ahead,
    capsule_discs,
    constraints_for,
    escaping_disc,
    excess_ranks,
    legal_goal,
)
from .escape import plan_escape
from .game import GameState, GameTracker
from .goals import ControlCommand, GoalBook
from .ingest import Ingest
from .play import GameLayer
from .record import (
    SAFETY_HALT,
    SAFETY_OK,
    SAFETY_SHUTDOWN,
    SAFETY_VISION_STALE,
    TOPIC_CONTROL,
    TOPIC_REFEREE,
    TOPIC_VISION,
    LinkStatus,
    RobotIntent,
    TickRecord,
)

MAX_ROBOTS_PER_FRAME = 16
_FRESH = PlannerState()  # a robot's planner state before its first step (frozen: shared)
_NO_INTENTS: tuple[RobotIntent, ...] = ()

PlanFn = Callable[
    [PlannerState, RobotState, Goal, WorldState, FieldGeometry, Limits, PlannerSettings],
    tuple[PlannerState, Decision],
]


@dataclass(frozen=True, slots=True)
class TickInputs:
    """What arrived since the previous tick: ``(receive time ns, bytes, sender)`` per datagram
    (:class:`~susano_ai.datagram.Datagram`)."""

    vision: Sequence[Datagram] = ()
    referee: Sequence[Datagram] = ()
    control: Sequence[ControlCommand] = ()


@dataclass(frozen=True, slots=True, order=True)
class SafetyEvent:
    """A safety condition that began (``entered``) or ended at this tick.

    ``condition`` is one of :data:`SAFETY_CONDITIONS`: ``vision_stale`` (no accepted frame for
    ``safety.vision_stale_ms``, or none yet), ``robot_stale`` (own robot ``robot`` not seen for
    ``safety.robot_stale_ms``), ``halt`` (a live halt, until resume), ``referee_halt``,
    ``rule_stop`` (STOP, a timeout or a silent referee: speed cap, distance from the ball),
    ``referee_silent`` (the game controller not heard for ``referee.timeout_s``), ``shutdown``.
    """

    condition: str
    robot: int = -1  # robot_stale only
    entered: bool = True


SAFETY_CONDITIONS = (
    "vision_stale",
    "robot_stale",
    "halt",
    "referee_halt",
    "rule_stop",
    "referee_silent",
    "shutdown",
)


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
    events: tuple[SafetyEvent, ...] = field(default=())  # safety transitions (log these)
    game_state: str = ""  # docs/rules.md
    constraints: Mapping[int, tuple[str, ...]] = field(default_factory=dict)  # names per robot
    intents: tuple[RobotIntent, ...] = ()  # the game layer's role, skill, intent (docs/play.md)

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
            game_state=self.game_state,
            constraints=self.constraints,
            intents=self.intents,
        )


class DatagramSink(Protocol):
    def record_datagram(
        self, topic: str, t_recv_ns: int, data: bytes, source: str = ""
    ) -> bool: ...


class TickSink(DatagramSink, Protocol):
    """Where tick records go: the recorder (:class:`susano_ai.recording.writer.TickRecorder`)."""

    def record_tick(self, rec: TickRecord) -> bool: ...


def record_inputs(sink: DatagramSink, inputs: TickInputs, t_ns: int) -> None:
    """Hand a tick's raw inputs to the recorder: datagrams with their receive times and senders
    (the Datagram's ``source``), control commands (as the JSON the control socket speaks) with the
    time of the tick that applied them."""
    for t_recv, data, sender in inputs.vision:
        sink.record_datagram(TOPIC_VISION, t_recv, data, sender)
    for t_recv, data, sender in inputs.referee:
        sink.record_datagram(TOPIC_REFEREE, t_recv, data, sender)
    for command in inputs.control:
        sink.record_datagram(TOPIC_CONTROL, t_ns, json.dumps(command.to_json()).encode(), "control")


def run_tick(
    core: TickCore,
    tick: int,
    t_ns: int,
    inputs: TickInputs,
    *,
    scheduled_ns: int,
    lateness_ns: int,
    send: Callable[[TickOutput], LinkStatus],
    sink: TickSink | None,
    shutdown: bool = False,
    counts: Mapping[str, int] | None = None,
    errors: Sequence[str] = (),
) -> tuple[TickOutput, TickRecord]:
    """One whole tick as the daemon, replay and the tick bench run it: step (a step that raises
    becomes :meth:`TickCore.failed_step`), hand the output to the link (``send`` returns the
    link's status), then record the raw inputs and the tick record (``sink`` None: no
    recording). ``counts`` and ``errors`` are what the caller adds to the record."""
    try:
        out = core.step(tick, t_ns, inputs, shutdown=shutdown)
    except Exception as exc:  # a bug, not bad input (that is rejected and counted)
        out = core.failed_step(tick, t_ns, f"tick: {type(exc).__name__}: {exc}")
    p0 = core.perf_ns()
    link = send(out)
    p1 = core.perf_ns()
    record = out.record(
        scheduled_ns, lateness_ns, link, stage_ns={"send": p1 - p0}, counts=counts, errors=errors
    )
    if sink is not None:
        record_inputs(sink, inputs, t_ns)
        sink.record_tick(record)
    return out, record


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
        self.perf_ns = perf_ns
        self._plan = planner
        self.ingest = Ingest(cfg)
        source = cfg.goals.source
        formations = cfg.goals.formations if source in ("formation", "play") else {}
        # the game layer (docs/play.md), between the live commands and the formations
        self.layer = GameLayer(cfg.play, cfg.planner.heading_gain) if source == "play" else None
        self._intents: tuple[RobotIntent, ...] = ()
        self.goals = GoalBook(
            formations, keeper_id=cfg.team.keeper_id, ball_relative=cfg.goals.ball_relative
        )
        self.game = GameTracker(
            cfg.team.color,
            cfg.team.keeper_id,
            cfg.rules,
            referee_enabled=cfg.referee.enabled,
            referee_timeout_s=cfg.referee.timeout_s,
        )
        self._states: dict[int, PlannerState] = {}
        self._known_ids: set[int] = set(cfg.team.robot_ids)
        self._reported: set[str] = set()
        self._seq = 0
        self._latency_ns = ms_to_ns(cfg.tick.command_latency_ms)
        self._stale_ns = ms_to_ns(cfg.safety.vision_stale_ms)
        self._robot_stale_ns = ms_to_ns(cfg.safety.robot_stale_ms)
        self._seen_own: set[int] = set()  # controlled robots the tracker has reported
        self._conditions: frozenset[SafetyEvent] = frozenset()  # in force at the last step
        self.counts: Counter[str] = Counter()

    @property
    def tracker(self) -> Tracker:
        return self.ingest.tracker

    @property
    def referee(self) -> RefereeState | None:
        return self.ingest.referee

    # -----------------------------------------------------------------------------------------

    def step(
        self, tick: int, t_ns: int, inputs: TickInputs, *, shutdown: bool = False
    ) -> TickOutput:
        """Ingest, predict, judge safety, plan every robot, encode: one tick."""
        perf = self.perf_ns
        stage: dict[str, int] = {}
        errors: list[str] = []
        p0 = perf()
        for command in inputs.control:
            self.goals.apply(command)
        self.ingest.feed(inputs.vision, inputs.referee)
        p1 = perf()
        stage["ingest"] = p1 - p0

        predict_ns = t_ns + self._latency_ns
        last_vision = self.ingest.last_vision_ns
        world = self.tracker.predict(predict_ns) if last_vision is not None else None
        p2 = perf()
        stage["predict"] = p2 - p1

        vision_age = -1 if last_vision is None else t_ns - last_vision
        referee_command = self.referee.command if self.referee is not None else ""
        game = self.game.update(self.referee, world, self.tracker.team.side, t_ns)
        safety = self._safety(shutdown, vision_age, game.state == "halt")
        stale: frozenset[int] = frozenset()
        if world is not None:
            self._known_ids.update(r.id for r in world.own)
            stale = self._stale_robots(world, t_ns)
        active: dict[int, tuple[str, ...]] = {}
        self._intents = _NO_INTENTS  # typed: compiled, a literal () would narrow it to tuple[()]
        if safety == SAFETY_OK and world is not None:
            decisions, commands = self._plan_robots(world, game, stale, errors, active, stage)
        else:
            decisions, commands = [], {}
            self._states.clear()  # a fresh start (SP0 ramp) once moving is allowed again
        for rid in sorted(self._known_ids):
            if rid not in commands:
                commands[rid] = RobotCommand.halt(rid)
        p3 = perf()
        stage["plan"] = p3 - p2

        ordered = tuple(commands[rid] for rid in sorted(commands)[:MAX_ROBOTS_PER_FRAME])
        frames = self._encode(ordered)
        stage["encode"] = perf() - p3

        conditions = {
            "vision_stale": vision_age < 0 or vision_age > self._stale_ns,
            "halt": self.goals.halted,
            "referee_halt": game.state == "halt",
            "rule_stop": game.state in ("stop", "timeout"),
            "referee_silent": game.referee_silent,
            "shutdown": shutdown,
        }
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
            counts={**self.counts, **self.ingest.rejections(), "robots_stale": len(stale)},
            errors=tuple(errors),
            new_errors=self._not_reported(errors),
            events=self._transitions(conditions, stale),
            game_state=game.state,
            constraints=active,
            intents=self._intents,
        )

    def _stale_robots(self, world: WorldState, t_ns: int) -> frozenset[int]:
        """The controlled robots seen before that no camera has seen for
        ``safety.robot_stale_ms`` at ``t_ns`` (including any the tracker has since forgotten)."""
        self._seen_own.update(self._controlled_ids(world))
        fresh = {r.id for r in world.own if t_ns - r.last_seen_ns <= self._robot_stale_ns}
        return frozenset(self._seen_own - fresh)

    def _transitions(
        self, conditions: Mapping[str, bool], stale: frozenset[int]
    ) -> tuple[SafetyEvent, ...]:
        """The conditions that ended since the last step, then those that began."""
        now = {SafetyEvent(name) for name, active in conditions.items() if active}
        now.update(SafetyEvent("robot_stale", rid) for rid in stale)
        left = sorted(self._conditions - now)
        began = sorted(now - self._conditions)
        self._conditions = frozenset(now)
        return tuple(replace(e, entered=False) for e in left) + tuple(began)

    def _safety(self, shutdown: bool, vision_age_ns: int, rule_halt: bool) -> str:
        if shutdown:
            return SAFETY_SHUTDOWN
        if vision_age_ns < 0 or vision_age_ns > self._stale_ns:
            return SAFETY_VISION_STALE
        if rule_halt or self.goals.halted:
            return SAFETY_HALT
        return SAFETY_OK

    def _plan_robots(
        self,
        world: WorldState,
        game: GameState,
        stale: frozenset[int],
        errors: list[str],
        active: dict[int, tuple[str, ...]],
        stage: dict[str, int],
    ) -> tuple[list[Decision], dict[int, RobotCommand]]:
        """A goal for every controlled robot, made legal by the rules layer, then the planner
        for each. A robot the rules stop, one without a goal or a legal point, a stale one (no
        decision: its goal is kept, so the formation spots of the others do not move), or one
        whose planning fails, is told to stop; the others go on. ``active`` gets the names of
        the constraints in force for each robot."""
        wanted = self._controlled_ids(world)
        b = world.ball
        ball = (b.x, b.y) if b is not None and math.isfinite(b.x) and math.isfinite(b.y) else None
        rules = self._cfg.rules
        ahead = None if ball is None or b is None else ball_ahead(b.x, b.y, b.vx, b.vy, rules)
        ids = sorted(wanted)
        # in a STOP that announces a restart, the restart's formation (within the STOP rules)
        formation = game.next_state if game.state == "stop" and game.next_state else game.state
        goals = self.goals.goals(ids, formation, ball=ball, keeper_id=game.keeper_id)
        if self.layer is not None and not self.goals.halted:
            goals = self._play_goals(world, game, stale, ids, goals, stage, errors)
        kicker = _kicker(goals, game, ball)
        ranks = excess_ranks(ids, game.keeper_id, game.max_allowed_bots, rules.excess_robots)
        decisions: list[Decision] = []
        commands: dict[int, RobotCommand] = {}
        f = world.field
        # the constraints and the planner's limits depend on the robot only through these three
        # (keeper, kicker, excess rank): built once per tick for each combination
        made: dict[tuple[bool, bool, int | None], Constraints] = {}
        improved = self._cfg.planner.mode == "improved" and self._plan is plan
        planned: dict[int, tuple[float, float]] | None = {} if improved else None
        limits_of: dict[tuple[bool, bool, int | None], Limits] = {}
        # every robot's centre: a robot leaving a keep-out shape aims clear of the others
        centres = [(r.x, r.y) for r in world.own] + [(r.x, r.y) for r in world.opponents]
        for robot in world.own:
            if robot.id not in wanted:
                continue
            key = (robot.id == game.keeper_id, robot.id == kicker, ranks.get(robot.id))
            c = made.get(key)
            if c is None:
                c = made[key] = constraints_for(
                    game,
                    robot.id,
                    kicker=robot.id == kicker,
                    excess_rank=ranks.get(robot.id),
                    ball=ball,
                    field=f,
                    rules=rules,
                    stop_speed=self._cfg.safety.stop_speed,
                    ball_to=ahead,
                )
            active[robot.id] = c.names
            goal = goals.get(robot.id)
            target = c.goal_override or ((goal.x, goal.y) if goal is not None else None)
            legal = None
            if target is not None and not c.stop and robot.id not in stale:
                legal = legal_goal(target, (robot.x, robot.y), c, f, centres)
                if legal is None:
                    active[robot.id] = (*c.names, "no_legal_point")
            if legal is None:
                self._states.pop(robot.id, None)
                commands[robot.id] = RobotCommand.halt(robot.id)
                continue
            theta = goal.theta if goal is not None and c.goal_override is None else None
            act = goal if goal is not None and c.may_touch_ball else None
            goal = Goal(  # positional (x, y, theta, keeper, kicker, kick, chip, dribbler)
                legal[0],
                legal[1],
                theta,
                c.may_enter_own_area,
                robot.id == kicker,
                act.kick if act else 0.0,
                act.chip if act else 0.0,
                act.dribbler if act else 0.0,
            )
            state = self._states.get(robot.id)
            if state is None:
                state = _FRESH
            try:
                limits = limits_of.get(key)
                if limits is None:
                    limits = limits_of[key] = self._limits(c, f)
                # already inside the rules' disc round the ball: the legal goal is the shortest
                # way out, and the ball as an obstacle would only block it (a robot between
                # the ball and the lines waited there for ever)
                limits = _outside_only(limits, robot, world, f)
                disc = escaping_disc((robot.x, robot.y), c)
                if disc is not None:  # inside a rules' disc: the straight way out first
                    new_state, decision = plan_escape(
                        state, robot, goal, world, disc, limits, self._cfg.planner
                    )
                    if planned is not None:
                        planned[robot.id] = planned_velocity(decision)
                elif planned is None:
                    new_state, decision = self._plan(
                        state, robot, goal, world, f, limits, self._cfg.planner
                    )
                else:  # improved mode: the teammates planned earlier this tick (issue 14)
                    new_state, decision = plan(
                        state, robot, goal, world, f, limits, self._cfg.planner, planned
                    )
                    planned[robot.id] = planned_velocity(decision)
            except Exception as exc:  # one robot's failure must not stop the others
                errors.append(f"planner robot {robot.id}: {type(exc).__name__}: {exc}")
                self._states.pop(robot.id, None)
                commands[robot.id] = RobotCommand.halt(robot.id)
                self.counts["planner_errors"] += 1
                continue
            self._states[robot.id] = new_state
            decisions.append(decision)
            cmd = decision.command
            commands[robot.id] = RobotCommand(  # positional, in the field order
                robot.id,
                cmd.forward,
                cmd.left,
                cmd.angular,
                goal.kick,
                goal.chip,
                goal.dribbler,
                decision.settled and not (goal.kick or goal.chip or goal.dribbler),
            )
        return decisions, commands

    def _play_goals(
        self,
        world: WorldState,
        game: GameState,
        stale: frozenset[int],
        ids: Sequence[int],
        goals: dict[int, Goal],
        stage: dict[str, int],
        errors: list[str],
    ) -> dict[int, Goal]:
        """The game layer's goals over the formations; a live goto for a robot still wins. A
        game layer that fails leaves this tick to the formations (the error is recorded)."""
        assert self.layer is not None
        p0 = self.perf_ns()
        fresh = [rid for rid in ids if rid not in stale]
        try:
            played, intents = self.layer.step(world, game, fresh)
        except Exception as exc:  # a bug: the robots still get the formation's goals
            errors.append(f"play: {type(exc).__name__}: {exc}")
            self.counts["play_errors"] += 1
            played, intents = {}, ()
        live = self.goals.live_goals()
        self._intents = tuple(i for i in intents if i.robot_id not in live)
        stage["play"] = self.perf_ns() - p0
        out = {**goals, **played}
        out.update({rid: g for rid, g in live.items() if rid in out or rid in ids})
        return out

    def _limits(self, c: Constraints, f: FieldGeometry) -> Limits:
        """The planner's view of the constraints: the speed cap, the ball's disc (the planner
        adds the robot radius), the opponent area margin, the other keep-out shapes as discs."""
        avoid_ball = 0.0
        discs: list[tuple[float, float, float]] = []
        for s in c.keep_out:
            if isinstance(s, Disc):
                if s.name == "ball_500":
                    avoid_ball = s.r - f.robot_radius
                else:
                    discs.append((s.x, s.y, s.r))
            elif not isinstance(s, Box):
                discs += capsule_discs(s)
        return Limits(
            speed_cap=min(c.speed_cap, self._cfg.planner.sp_max),
            avoid_ball_mm=avoid_ball,
            avoid_opponent_area_mm=c.opponent_area_mm,
            keep_out=tuple(discs),
            enter_opponent_area=c.may_enter_opponent_area,
        )

    def _encode(self, commands: Sequence[RobotCommand]) -> tuple[bytes, ...]:
        frames = encode_frames(self._seq, commands)
        self._seq = (self._seq + 1) & 0xFFFF
        return frames

    def _not_reported(self, errors: Sequence[str]) -> tuple[str, ...]:
        new = tuple(dict.fromkeys(e for e in errors if e not in self._reported))
        self._reported.update(new)
        return new

    def stop_commands(self) -> tuple[RobotCommand, ...]:
        """A stop for every robot this AI has commanded or been told about."""
        return tuple(
            RobotCommand.halt(rid) for rid in sorted(self._known_ids)[:MAX_ROBOTS_PER_FRAME]
        )

    def failed_step(self, tick: int, t_ns: int, error: str) -> TickOutput:
        """What a tick outputs when ``step`` itself raised: every robot stops (safety "halt"),
        the error is in the record, and the next tick tries again."""
        commands = self.stop_commands()
        self.counts["tick_errors"] += 1
        last_vision = self.ingest.last_vision_ns
        return TickOutput(
            tick=tick,
            t_ns=t_ns,
            predict_ns=t_ns,
            safety=SAFETY_HALT,
            referee_command=self.referee.command if self.referee is not None else "",
            world=None,
            decisions=(),
            commands=commands,
            frames=self._encode(commands),
            vision_age_ns=-1 if last_vision is None else t_ns - last_vision,
            stage_ns={},
            counts=dict(self.counts),
            errors=(error,),
            new_errors=self._not_reported([error]),
        )

    # -----------------------------------------------------------------------------------------

    def _controlled_ids(self, world: WorldState) -> set[int]:
        allowed = set(self._cfg.team.robot_ids)
        seen = {r.id for r in world.own}
        return (seen & allowed) if allowed else seen


def _kicker(
    goals: Mapping[int, Goal], game: GameState, ball: tuple[float, float] | None
) -> int | None:
    """The robot that takes our restart: the one whose goal says so, else (in our kick-off, free
    kick, penalty or ball placement) the robot other than the keeper whose goal is nearest the
    ball."""
    named = [rid for rid, g in goals.items() if g.kicker]
    if named:
        return min(named)
    if not game.ours or ball is None:
        return None
    best = None
    best_d = math.inf
    for rid in sorted(goals):
        if rid == game.keeper_id:
            continue
        g = goals[rid]
        d = math.hypot(g.x - ball[0], g.y - ball[1])
        if d < best_d:
            best, best_d = rid, d
    return best


# A robot inside the ball's disc has the disc shrunk to this much inside its distance (mm)
INSIDE_BALL_MM = 5.0


def _outside_only(limits: Limits, robot: RobotState, world: WorldState, f: FieldGeometry) -> Limits:
    """``limits`` with the ball's disc shrunk to just inside the robot's distance when the robot
    stands inside it: the planner's way never goes nearer the ball than the robot is (inside
    the rule's own distance the robot leaves by ``escape.py`` instead; the ball's disc dropped
    here let the planner, in the margin between the two, drive straight across the disc to a
    goal beyond it: traced, a STOP foul). (The placement's discs stay: dropping those too was
    tried and left, unproven.)"""
    ball = limits.avoid_ball_mm
    b = world.ball
    known = b is not None and math.isfinite(b.x) and math.isfinite(b.y)
    if ball > 0.0 and b is not None and known:
        d = math.hypot(robot.x - b.x, robot.y - b.y) - f.robot_radius
        if d < ball:
            ball = max(d - INSIDE_BALL_MM, 0.0)
    return limits if ball == limits.avoid_ball_mm else replace(limits, avoid_ball_mm=ball)
