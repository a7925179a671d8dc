"""The tick core on synthetic vision: deterministic, and safe when vision, rules or a robot fail."""

from __future__ import annotations

import math

from susano_ai.config import CONFIG_DIR, load_config
from susano_ai.field import FieldGeometry
from susano_ai.planner.planner import plan
from susano_ai.planner.types import Decision, Goal, Limits, PlannerState
from susano_ai.radio.payload import decode_frame
from susano_ai.referee import encode_referee
from susano_ai.settings import PlannerSettings
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.tick.goals import ControlCommand
from susano_ai.vision.camera import FrameBuilder, Scene
from susano_ai.world import RobotState, WorldState

PERIOD = 16_000_000
T0 = 5_000_000_000
BLUE = tuple((i, -3000.0 + 400.0 * i, -1500.0, 0.0) for i in range(6))
YELLOW = tuple((i, -2000.0 + 500.0 * i, 0.0, math.pi) for i in range(6))
SCENE = Scene(blue=BLUE, yellow=YELLOW, ball=(0.0, 500.0))


def _cfg(*overrides: str):  # type: ignore[no-untyped-def]
    return load_config([CONFIG_DIR / "sim.toml"], list(overrides))


def _run(
    core: TickCore,
    ticks: int,
    *,
    vision_until: int | None = None,
    control: dict[int, list[ControlCommand]] | None = None,
    referee: dict[int, bytes] | None = None,
    seed: int = 3,
) -> list[TickOutput]:
    builder = FrameBuilder(core.tracker.field, seed=seed)
    outs = []
    for k in range(ticks):
        t = T0 + k * PERIOD
        vision = []
        if vision_until is None or k < vision_until:
            vision = [(t - 2_000_000, p, "vision") for p in builder.build(t - 5_000_000, SCENE)]
        ref = [(t - 1_000_000, referee[k], "referee")] if referee and k in referee else []
        inputs = TickInputs(vision=vision, referee=ref, control=(control or {}).get(k, []))
        outs.append(core.step(k, t, inputs))
    return outs


GOTO = {0: [ControlCommand("goto", robot=2, x=-1000.0, y=-3000.0)]}


def test_same_inputs_same_outputs() -> None:
    a = _run(TickCore(_cfg()), 60, control=GOTO)
    b = _run(TickCore(_cfg()), 60, control=GOTO)
    assert [o.commands for o in a] == [o.commands for o in b]
    assert [o.decisions for o in a] == [o.decisions for o in b]
    assert [o.frames for o in a] == [o.frames for o in b]


def test_robots_head_for_their_goals() -> None:
    outs = _run(TickCore(_cfg()), 40, control=GOTO)
    last = outs[-1]
    assert last.safety == "ok"
    assert last.counts["robots_stale"] == 0  # every robot is seen every frame
    assert not any(o.events for o in outs)  # frames from tick 0 on: no safety condition ever
    d = next(d for d in last.decisions if d.robot_id == 2)
    robot = next(r for r in last.world.own if r.id == 2)  # type: ignore[union-attr]
    # the command, turned into the field frame, points at the TTP or the target
    c = d.command
    vx = c.forward * math.cos(robot.theta) - c.left * math.sin(robot.theta)
    vy = c.forward * math.sin(robot.theta) + c.left * math.cos(robot.theta)
    aim_x, aim_y = (d.ttp_x, d.ttp_y) if math.isfinite(d.ttp_x) else (d.target_x, d.target_y)
    want = math.atan2(aim_y - robot.y, aim_x - robot.x)
    got = math.atan2(vy, vx)
    assert abs(math.remainder(got - want, math.tau)) < 0.2
    frame = decode_frame(last.frames[0])
    assert [c.id for c in frame.commands] == [c.id for c in last.commands]


def test_stale_vision_stops_everyone() -> None:
    outs = _run(TickCore(_cfg("safety.vision_stale_ms=100")), 40, vision_until=20, control=GOTO)
    assert outs[19].safety == "ok"
    assert any(not c.stop for c in outs[19].commands)
    stale = [o for o in outs[20:] if o.safety == "vision_stale"]
    assert stale, "no tick noticed the stale vision"
    first = outs.index(stale[0])
    assert (first - 19) * PERIOD / 1e6 <= 100 + 16 + 2  # within one tick of the 100 ms limit
    for o in outs[first:]:
        assert all(c.stop for c in o.commands) and len(o.commands) == 6
    entered = [(o.tick, e.condition) for o in outs for e in o.events if e.entered]
    assert entered.count((first, "vision_stale")) == 1 and len(entered) == 7  # and each robot


def test_no_vision_at_all_commands_known_robots_to_stop() -> None:
    core = TickCore(_cfg("team.robot_ids=[1, 4]"))
    out = core.step(0, T0, TickInputs())
    assert out.safety == "vision_stale" and out.world is None
    assert [(c.id, c.stop) for c in out.commands] == [(1, True), (4, True)]


def test_halt_from_referee_and_from_the_operator() -> None:
    referee = {
        # a new command comes with a counter rise and a new command timestamp (docs/vision.md)
        10: encode_referee(
            "HALT", command_counter=1, packet_timestamp_us=1, command_timestamp_us=1
        ),
        30: encode_referee(
            "FORCE_START", command_counter=2, packet_timestamp_us=2, command_timestamp_us=2
        ),
    }
    outs = _run(TickCore(_cfg()), 40, control=GOTO, referee=referee)
    assert outs[9].safety == "ok"
    assert all(o.safety == "halt" and all(c.stop for c in o.commands) for o in outs[10:30])
    assert outs[35].safety == "ok"
    core = TickCore(_cfg())
    halted = _run(core, 20, control={0: GOTO[0], 5: [ControlCommand("halt")]})
    assert all(c.stop for c in halted[-1].commands) and halted[-1].safety == "halt"


def test_stop_command_caps_speed() -> None:
    referee = {0: encode_referee("STOP", packet_timestamp_us=1)}
    outs = _run(TickCore(_cfg()), 120, control=GOTO, referee=referee)
    for o in outs[1:]:
        for d in o.decisions:
            assert d.cap_rule <= 1.4
            c = d.command
            assert math.hypot(c.forward, c.left) <= 1.4 + 1e-9


def test_a_failing_planner_stops_only_that_robot() -> None:
    def flaky(
        state: PlannerState,
        robot: RobotState,
        goal: Goal,
        world: WorldState,
        field: FieldGeometry,
        limits: Limits,
        settings: PlannerSettings,
    ) -> tuple[PlannerState, Decision]:
        if robot.id == 2:
            raise ZeroDivisionError("boom")
        return plan(state, robot, goal, world, field, limits, settings)

    control = {0: [*GOTO[0], ControlCommand("goto", robot=3, x=0.0, y=-3000.0)]}
    outs = _run(TickCore(_cfg(), planner=flaky), 30, control=control)
    last = outs[-1]
    by_id = {c.id: c for c in last.commands}
    assert by_id[2].stop
    assert not by_id[3].stop and math.hypot(by_id[3].forward, by_id[3].left) > 0.1
    assert any("planner robot 2: ZeroDivisionError" in e for e in last.errors)
    reported = [e for o in outs for e in o.new_errors]
    assert len(reported) == 1  # logged once, not every tick


def test_shutdown_sends_stops() -> None:
    core = TickCore(_cfg())
    _run(core, 10, control=GOTO)
    out = core.step(10, T0 + 10 * PERIOD, TickInputs(), shutdown=True)
    assert out.safety == "shutdown"
    assert all(c.stop for c in out.commands) and len(out.commands) == 6


def test_a_failed_step_stops_everyone_and_reports_once() -> None:
    core = TickCore(_cfg("team.robot_ids=[1, 2]"))
    first = core.failed_step(0, T0, "tick: RuntimeError: x")
    again = core.failed_step(1, T0 + PERIOD, "tick: RuntimeError: x")
    assert first.safety == "halt" and [(c.id, c.stop) for c in first.commands] == [
        (1, True),
        (2, True),
    ]
    assert decode_frame(first.frames[0]).seq + 1 == decode_frame(again.frames[0]).seq
    assert first.new_errors == ("tick: RuntimeError: x",) and again.new_errors == ()
    assert again.counts["tick_errors"] == 2
