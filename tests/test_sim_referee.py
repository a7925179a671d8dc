"""The simulator's game controller (susano_ai.sim.referee), pure and stepped: a goal changes the
score and a kick-off follows, a ball out gives the right free kick to the right team (placed by
the simulator or by the team), a 2 m/s crash is a foul with a free kick in the ground truth;
every packet passes the daemon's referee decoder. One test listens to ``simulator --referee`` on
loopback multicast."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from susano_ai.config import load_config
from susano_ai.referee import RefereeDecoder, RefereeState
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.referee import MatchReferee, Restart
from susano_ai.sim.setup import OpponentStart, RobotStart, SimSetup
from susano_ai.sim.simulator import TruthWriter
from susano_ai.vision.multicast import open_multicast_receiver

# STOP 0.5 s, PREPARE_KICKOFF_BLUE 0.5 s, NORMAL_START at 1 s, FORCE_START at 1.5 s.
FAST = [
    "match.stop_s=0.5",
    "match.prepare_s=0.5",
    "match.force_start_s=0.5",
    'sim.opponents_start="start"',
    "sim.latency_ms=0",
]
GO_S = 2.0  # the scripted robots start moving after FORCE_START


def after(t0: float, x0: float, y0: float, vx: float, vy: float, t1: float) -> Callable:
    """A path standing at (x0, y0) until t0, then moving at (vx, vy) m/s until t1."""

    def path(t: float) -> tuple[float, float]:
        dt = min(max(0.0, t - t0), t1 - t0)
        return (x0 + vx * 1000.0 * dt, y0 + vy * 1000.0 * dt)

    return path


class Match:
    """A core and a referee, stepped together; every packet decoded as the daemon would."""

    def __init__(self, setup: SimSetup, *overrides: str) -> None:
        cfg = load_config(["sim"], [*FAST, *overrides])
        self.core = SimulatorCore(cfg, setup)
        self.referee = MatchReferee.for_core(self.core, cfg.match, opponent_keeper=9)
        self.decoder = RefereeDecoder()
        self.states: list[RefereeState] = []
        self.packets = 0

    def run(self, seconds: float, until: Callable[[], bool] | None = None) -> None:
        end = self.core.t_ns + round(seconds * 1e9)
        while self.core.t_ns < end:
            self.core.step()
            for packet in self.referee.step(self.core.t_ns, self.core):
                self.packets += 1
                state = self.decoder.decode(packet, self.core.t_ns)
                assert state is not None, dict(self.decoder.rejections)
                self.states.append(state)
            if until is not None and until():
                return

    def commands(self) -> list[str]:
        """The commands in the order they were given (one entry per new command)."""
        out: list[str] = []
        last = -1
        for s in self.states:
            if s.command_counter != last:
                out.append(s.command)
                last = s.command_counter
        return out

    def first(self, command: str) -> RefereeState:
        return next(s for s in self.states if s.command == command)


def test_a_pushed_ball_in_the_goal_scores_then_a_kickoff_for_the_other_team() -> None:
    # A yellow robot pushes the ball from the centre spot into blue's goal (negative x).
    path = after(GO_S, 700.0, 0.0, -2.0, 0.0, GO_S + 3.5)
    setup = SimSetup(own=(), opponents=(OpponentStart(1, 700.0, 0.0, math.pi, path),))
    m = Match(setup)
    m.run(
        15.0,
        until=lambda: (
            m.referee.command.startswith("PREPARE_KICKOFF_BLUE") and m.referee.score("yellow") == 1
        ),
    )
    assert m.referee.score("yellow") == 1
    commands = m.commands()
    assert commands[:4] == ["STOP", "PREPARE_KICKOFF_BLUE", "NORMAL_START", "FORCE_START"]
    assert commands[4:] == ["STOP", "PREPARE_KICKOFF_BLUE"], commands
    goal_stop = next(s for s in m.states if s.command == "STOP" and s.yellow_score == 1)
    assert goal_stop.next_command == "PREPARE_KICKOFF_BLUE"
    assert m.states[-1].yellow_score == 1 and m.states[-1].blue_score == 0
    goal = next(e for e in m.referee.events if e.kind == "goal")
    assert goal.team == "yellow" and goal.robots[0][:2] == ("yellow", 1)
    assert m.core.ball_state() is not None
    assert abs(m.core.ball_state().x) < 1.0  # back on the centre spot for the kick-off
    # Counters rise by one per command, command timestamps are fixed, packet times rise.
    counters = [s.command_counter for s in m.states]
    assert all(b - a in (0, 1) for a, b in itertools.pairwise(counters))
    assert all(
        b.packet_timestamp_us > a.packet_timestamp_us
        for a, b in zip(m.states, m.states[1:], strict=False)
    )
    # Packets every 100 ms in between (the real game controller's pace).
    assert m.packets >= 0.9 * (m.core.t_ns / 1e8)


def test_a_ball_out_over_the_touch_line_is_a_free_kick_for_the_other_team() -> None:
    path = after(GO_S, 0.0, -400.0, 0.0, 2.0, GO_S + 2.0)  # pushes it over y = +4500
    setup = SimSetup(own=(), opponents=(OpponentStart(2, 0.0, -400.0, math.pi / 2, path),))
    m = Match(setup)
    m.run(12.0, until=lambda: m.referee.command == "DIRECT_FREE_BLUE")
    assert m.commands()[4:] == ["STOP", "DIRECT_FREE_BLUE"], m.commands()
    out = next(e for e in m.referee.events if e.kind == "out")
    assert out.type == "BALL_LEFT_FIELD_TOUCH_LINE" and out.team == "blue"
    ball = m.core.ball_state()
    assert ball is not None
    assert abs(ball.y - 4300.0) < 1.0 and abs(ball.x) < 300.0  # 200 mm inside the touch line
    stop = [s for s in m.states if s.command == "STOP"][-1]
    assert stop.next_command == "DIRECT_FREE_BLUE"


def test_a_ball_pushed_off_the_spot_the_simulator_put_it_on_is_put_back_for_the_kick() -> None:
    # as above; in the STOP a robot shoves the ball from the spot to the wall: when the free
    # kick starts, the ball is on the spot again (it was left by the wall, where nobody could
    # take the kick, and the defenders' too-close fouls restarted the kicker's timer for ever)
    path = after(GO_S, 0.0, -400.0, 0.0, 2.0, GO_S + 2.0)
    setup = SimSetup(own=(), opponents=(OpponentStart(2, 0.0, -400.0, math.pi / 2, path),))
    m = Match(setup)
    m.run(12.0, until=lambda: m.commands()[4:] == ["STOP"])
    ball = m.core.ball_state()
    assert ball is not None and abs(ball.y - 4300.0) < 1.0  # put on the spot at the STOP
    m.core.world.place_ball(ball.x, 4750.0)  # shoved to the wall
    m.run(5.0, until=lambda: m.referee.command == "DIRECT_FREE_BLUE")
    ball = m.core.ball_state()
    assert m.referee.command == "DIRECT_FREE_BLUE" and ball is not None
    assert abs(ball.y - 4300.0) < 1.0 and abs(ball.x) < 300.0


def pushed_over_blue_goal_line(*overrides: str, also: tuple[OpponentStart, ...] = ()) -> Match:
    """Yellow 3 (and the robots ``also``) ready to push the ball over blue's goal line beside
    the goal after the kick-off (blue places its balls itself); the match 3 s in."""
    path = after(3.5, -4000.0, 2600.0, -2.0, 0.0, 4.7)
    setup = SimSetup(
        own=(RobotStart(0, -3000.0, -3500.0),),
        opponents=(OpponentStart(3, -4000.0, 2600.0, math.pi, path), *also),
        ball=(-4200.0, 2600.0),
    )
    m = Match(setup, "match.auto_placement=false", *overrides)
    m.run(3.0)
    m.core.world.place_ball(-4200.0, 2600.0)  # the kick-off put it on the centre spot
    return m


def test_a_ball_out_over_our_goal_line_by_them_is_our_goal_kick_placed_by_us() -> None:
    # Pushed over blue's goal line beside the goal: yellow touched it last, so a goal kick for
    # blue 1 m from its goal line, 200 mm from the touch line; blue places it (no auto placement).
    m = pushed_over_blue_goal_line()
    m.run(12.0, until=lambda: m.referee.command == "BALL_PLACEMENT_BLUE")
    placement = m.states[-1]
    assert placement.command == "BALL_PLACEMENT_BLUE"
    assert placement.designated_position == (-5000.0, 4300.0)
    # "Placed": the ball at rest within the tolerance, nobody near it, after the 2 s minimum.
    m.core.world.place_ball(-4950.0, 4250.0)
    m.run(5.0, until=lambda: m.referee.command == "DIRECT_FREE_BLUE")
    assert m.referee.command == "DIRECT_FREE_BLUE"
    team = m.referee.teams["blue"]
    assert (team.placements, team.placements_ok) == (1, 1)
    assert 2.0 <= team.placement_times_s[0] < 3.0


def test_a_crash_at_2_m_s_is_a_foul_with_a_free_kick_in_the_ground_truth(tmp_path: Path) -> None:
    # Yellow 4 drives at 2 m/s into blue 1, which stands still: yellow is at fault.
    path = after(GO_S, 1000.0, 2000.0, -2.0, 0.0, GO_S + 1.0)
    setup = SimSetup(
        own=(RobotStart(1, 0.0, 2000.0),),
        opponents=(OpponentStart(4, 1000.0, 2000.0, math.pi, path),),
    )
    m = Match(setup)
    truth = TruthWriter(tmp_path / "truth.jsonl", 0.0)
    m.run(8.0, until=lambda: m.referee.command == "DIRECT_FREE_BLUE")
    truth.write_events(m.referee.drain_events())
    truth.close(m.referee.summary())
    assert m.commands()[4:] == ["STOP", "DIRECT_FREE_BLUE"], m.commands()
    lines = [json.loads(line) for line in (tmp_path / "truth.jsonl").read_text().splitlines()]
    fouls = [line["event"] for line in lines if "event" in line and line["event"]["kind"] == "foul"]
    assert [f["type"] for f in fouls] == ["BOT_CRASH_UNIQUE"]
    crash = fouls[0]
    assert crash["team"] == "yellow" and crash["counted"] is True
    assert crash["speed"] > 1.5
    assert {(r["color"], r["id"]) for r in crash["robots"]} == {("yellow", 4), ("blue", 1)}
    assert all(abs(r["y"] - 2000.0) < 50.0 for r in crash["robots"])
    assert m.referee.teams["yellow"].fouls == 1
    assert lines[-1]["summary"]["yellow"]["fouls"] == {"BOT_CRASH_UNIQUE": 1}


def test_a_penalty_ball_turned_back_is_no_goal_and_a_goal_kick_for_the_defenders() -> None:
    # RULES.md §6: a penalty whose ball the keeper turns by 90 degrees or more is over, no goal
    # (PENALTY_KICK_FAILED, then a goal kick for the defenders). Before, the penalty ran on for
    # its 10 s, and the defenders' field robots, kept 1 m behind a ball that now rolled at them,
    # were herded into the attackers' defense area (a traced ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA).
    def penalty(turn: bool) -> Match:
        m = Match(SimSetup(own=(), opponents=()))
        m.run(2.5)  # the kick-off's FORCE_START: the game runs
        spot = m.referee._penalty_spot("yellow")  # yellow attacks blue's goal (-x)
        m.referee._stop_for(Restart("penalty", "yellow", spot), m.core.t_ns, m.core, [])
        m.run(5.0, until=lambda: m.referee.command == "NORMAL_START")
        assert m.referee.command == "NORMAL_START"
        m.core.world.place_ball(spot[0] - 100.0, spot[1], -3.0, 0.0, roll=True)  # the kick
        m.run(0.5)
        if turn:  # the keeper sends it back the way it came
            b = m.core.ball_state()
            assert b is not None
            m.core.world.place_ball(b.x, b.y, 2.0, 0.5, roll=True)
        m.run(0.3)
        return m

    turned = penalty(turn=True)
    failed = [e for e in turned.referee.events if e.type == "PENALTY_KICK_FAILED"]
    assert len(failed) == 1 and failed[0].team == "yellow"
    assert turned.referee.command == "STOP"
    assert turned.states[-1].next_command == "DIRECT_FREE_BLUE"
    straight = penalty(turn=False)  # the ball still rolls at the goal: the penalty goes on
    assert not [e for e in straight.referee.events if e.type == "PENALTY_KICK_FAILED"]
    assert straight.referee.phase == "penalty"


def test_every_third_foul_is_a_yellow_card_that_lowers_max_allowed_bots() -> None:
    # Three yellow robots race over the centre line at 2 m/s in STOP (after the 2 s grace).
    opponents = tuple(
        OpponentStart(
            i,
            3000.0,
            -1000.0 + 1000.0 * i,
            math.pi,
            after(0.0, 3000.0, -1000.0 + 1000.0 * i, -2.0, 0.0, 2.4),
        )
        for i in range(3)
    )
    m = Match(SimSetup(own=(), opponents=opponents), "match.stop_s=5")
    m.run(2.3)
    team = m.referee.teams["yellow"]
    assert team.by_type["BOT_TOO_FAST_IN_STOP"] == 3
    assert team.yellow_cards == 1
    assert team.values(11).max_allowed_bots == 10


def test_simulator_referee_packets_on_loopback_multicast(tmp_path: Path) -> None:
    receiver = open_multicast_receiver("224.5.23.1", 0, "127.0.0.1")
    vision = open_multicast_receiver("224.5.23.2", 0, "127.0.0.1")  # a private vision port
    port = receiver.getsockname()[1]
    cmd = [
        sys.executable, "-m", "susano_ai", "simulator", "--referee", "--opponent", "baseline",
        "--duration", "2", "--speed", "1",
        "--set", f"referee.port={port}",
        "--set", f"sim.vision_port={vision.getsockname()[1]}",
        "--set", "sim.control_port=0", "--set", "sim.blue_port=0", "--set", "sim.yellow_port=0",
        "--set", f'sim.xbee_port_file="{tmp_path / "xbee"}"',
        "--set", "match.stop_s=0.5", "--set", "match.prepare_s=0.5",
    ]  # fmt: skip
    child = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    decoder = RefereeDecoder()
    states: list[RefereeState] = []
    try:
        receiver.settimeout(10.0)
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            try:
                data = receiver.recv(65536)
            except (TimeoutError, BlockingIOError):
                break
            state = decoder.decode(data, time.monotonic_ns())
            if state is not None:
                states.append(state)
            if any(s.command == "NORMAL_START" for s in states):
                break
        out, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        receiver.close()
        vision.close()
    assert child.returncode == 0, err.decode()
    assert [s.command for s in states][:1] == ["STOP"]
    commands = []
    for s in states:
        if not commands or commands[-1] != s.command:
            commands.append(s.command)
    assert commands[:3] == ["STOP", "PREPARE_KICKOFF_BLUE", "NORMAL_START"], commands
    assert states[-1].stage == "NORMAL_FIRST_HALF"
    assert sum(decoder.rejections.values()) == 0
    assert b"referee: 224.5.23.1:" in out and b"match: " in out


def test_the_referee_and_the_baseline_are_pure() -> None:
    from test_architecture import PACKAGE, PACKAGE_DIR, build_graph, core_problems

    pure = ("susano_ai.sim.referee", "susano_ai.sim.baseline")
    assert not core_problems(build_graph(PACKAGE_DIR, PACKAGE), pure, ())
