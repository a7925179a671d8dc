"""A simulated match in one process (bench match), the baseline opponent, and a kick end to end:
a live goto with a kick through the tick, its radio output into the simulator (the XBee payload,
and the official simulation protocol that radio.backend=sim sends), and the ball moves."""

from __future__ import annotations

import argparse
import json
import math

import pytest

from susano_ai.bench import match as bench_match
from susano_ai.config import load_config
from susano_ai.datagram import Datagram
from susano_ai.radio.simlink import robot_control
from susano_ai.sim.baseline import Baseline, situation
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.setup import RobotStart, SimSetup
from susano_ai.tick.core import TickCore, TickInputs
from susano_ai.tick.goals import ControlCommand
from susano_ai.tick.record import RobotIntent


@pytest.mark.parametrize("link", ["xbee", "sim"])
def test_a_live_goto_with_a_kick_kicks_the_simulated_ball(link: str) -> None:
    overrides = ["sim.latency_ms=0", "referee.enabled=false", 'goals.source="idle"']
    if link == "sim":
        overrides.append('radio.backend="sim"')
    cfg = load_config(["sim"], overrides)
    setup = SimSetup(own=(RobotStart(1, -1500.0, 0.0, 0.0),), ball=(-1000.0, 0.0))
    core = SimulatorCore(cfg, setup)
    tick = TickCore(cfg)
    goto = ControlCommand("goto", robot=1, x=0.0, y=0.0, theta=0.0, kick=3.0)
    vision: list[Datagram] = []
    period = round(cfg.tick.period_ms * 1e6)
    next_tick, n, top = 0, 0, 0.0
    while core.t_ns < 4_000_000_000 and core.world.ball.kicks == 0:
        core.step()
        vision += [Datagram(core.t_ns, p, "127.0.0.1:10006") for p in core.due_packets()]
        if core.t_ns < next_tick:
            continue
        next_tick += period
        out = tick.step(
            n, core.t_ns, TickInputs(vision=tuple(vision), control=(goto,) if n == 0 else ())
        )
        vision.clear()
        n += 1
        if link == "xbee":
            for frame in out.frames:
                core.receive_radio(frame)
        else:
            core.handle_robot_control("blue", robot_control(out.commands, cfg.radio))
    assert core.world.ball.kicks == 1
    assert core.last_touch() == ("blue", 1)
    core.run_for(0.05)
    ball = core.ball()
    assert ball is not None
    top = math.hypot(ball[2], ball[3])
    assert top > 2.5  # 3 m/s along the heading plus a share of the robot's own velocity
    assert abs(math.atan2(ball[3], ball[2])) < 0.3  # toward +x, where the robot faced


def test_baseline_keeps_away_in_stop_and_plays_when_allowed() -> None:
    assert situation("STOP", "yellow", False).mode == "keep_away"
    assert situation("DIRECT_FREE_BLUE", "yellow", False).mode == "keep_away"
    assert situation("DIRECT_FREE_BLUE", "yellow", True).mode == "play"
    assert situation("DIRECT_FREE_YELLOW", "yellow", False).mode == "play"
    assert situation("NORMAL_START", "yellow", False, "blue").mode == "keep_away"
    assert situation("FORCE_START", "yellow", False).mode == "play"
    assert situation("HALT", "yellow", True).mode == "halt"
    # It chases the ball: a field robot heads for the ball, the keeper stays on its line.
    cfg = load_config(["sim"], ["sim.robots_per_team=2"])
    core = SimulatorCore(cfg)
    base = Baseline("yellow", "positive", cfg.geometry, keeper_id=0)
    for _ in range(200):
        base.drive(core, "FORCE_START", True)
        core.run_for(0.016)
    keeper, runner = core.pose("yellow", 0), core.pose("yellow", 1)
    assert keeper is not None and runner is not None
    assert keeper.x > cfg.geometry.half_length - 300.0
    ball = core.ball()
    assert ball is not None
    assert math.hypot(runner.x - ball[0], runner.y - ball[1]) < 1000.0 or core.world.ball.kicks


def test_bench_match_plays_half_a_minute_and_reports_every_number(
    capsys: pytest.CaptureFixture[str],
) -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--config", action="append", default=[])
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    bench_match.add_arguments(parser)
    args = parser.parse_args(
        ["--minutes", "0.5", "--seeds", "1", "--robots", "3", "--json", "-", "--goals", "formation"]
    )
    assert bench_match.run(args) == 0
    report = json.loads(capsys.readouterr().out)
    (run,) = report["runs"]
    for key in (
        "goals_for", "goals_against", "fouls_for", "fouls_against", "at_fault_crashes",
        "defense_area_fouls", "stop_fouls", "shots", "shots_on_target", "kicks", "passes",
        "passes_completed", "placements", "placements_ok", "placements_within_15s",
        "placement_time_s_mean",
        "possession", "tick_us_p99",
    ):  # fmt: skip
        assert key in run and key in report["total"], key
    assert run["finished"] is True
    assert run["sim_time_s"] >= 30.0  # the clock runs only while the ball is in play
    assert run["tick_us_p99"] > 0.0
    assert report["total"]["wins"] + report["total"]["draws"] + report["total"]["losses"] == 1


def test_a_pass_is_a_kick_the_game_layer_meant_as_one() -> None:
    # blue has a game layer: its keeper's clearance and a dribbling push are kicks but no
    # passes, its attacker's pass is one; yellow (the baseline) has none: a kick that is not a
    # shot counts as a pass. Kicks toward the goal near the posts are shots for both.
    stats = bench_match.KickStats(6000.0, 900.0, {"blue": 6000.0, "yellow": -6000.0})
    stats.note("blue", [intent(0, "keeper"), intent(3, "dribble"), intent(4, "pass")])
    stats._kick(("blue", 0), -5000.0, 0.0, 4.0, 3.0)  # clearance
    stats._kick(("blue", 3), 0.0, 0.0, 0.0, 1.5)  # push across: not toward the goal
    stats._kick(("blue", 4), 0.0, 0.0, 1.0, 2.0)  # the pass
    stats._kick(("blue", 3), 3000.0, 0.0, 2.0, 0.0)  # toward the goal: a shot, whoever
    stats._kick(("yellow", 1), 0.0, 0.0, 0.0, -3.0)  # the baseline's kick, not a shot
    assert stats.kicks == {"blue": 4, "yellow": 1}
    assert stats.passes == {"blue": 1, "yellow": 1}
    assert stats.shots == {"blue": 1}


def intent(rid: int, skill: str) -> RobotIntent:
    return RobotIntent(rid, "attacker", skill, "push", 0.0, 0.0)
