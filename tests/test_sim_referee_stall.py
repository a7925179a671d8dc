"""The simulator's game controller on a ball that makes no progress (RULES.md §2, §8, §9): a
ball lying still while the game runs is NO_PROGRESS_IN_GAME (STOP, then FORCE_START, not a foul)
after ``match.no_progress_s``; a ball inside a team's own defense area for longer than
``match.keeper_held_s`` is that team's KEEPER_HELD_BALL (counted; a free kick for the other team
from a legal spot); a ball pushed slowly across the field is no stall; leaving the area resets
the keeper's time; neither rule runs in STOP, placements or a free kick not yet in play."""

from __future__ import annotations

import math

from test_sim_referee import Match, after, pushed_over_blue_goal_line

from susano_ai.sim.referee import MatchEvent
from susano_ai.sim.setup import OpponentStart, RobotStart, SimSetup

# The test's Match: STOP 0.5 s, PREPARE_KICKOFF_BLUE 0.5 s, NORMAL_START at 1 s, FORCE_START
# (the kicker does not kick) at 1.5 s; from then the game runs.
AREA_X = -5000.0  # inside blue's defense area (x -6000..-4200, y -1800..1800: blue on -x)


def until_command(m: Match, command: str, seconds: float) -> int:
    """Run until the referee commands ``command`` (at most ``seconds``); the time it did."""
    m.run(seconds, until=lambda: m.referee.command == command)
    assert m.referee.command == command, m.commands()
    return m.core.t_ns


def of_type(m: Match, name: str) -> list[MatchEvent]:
    return [e for e in m.referee.events if e.type == name]


def ball_at(m: Match) -> tuple[float, float]:
    ball = m.core.ball_state()
    assert ball is not None
    return (ball.x, ball.y)


def legal_free_kick_spot(m: Match, x: float, y: float) -> bool:
    """At least 200 mm inside the field lines and 1000 mm from both defense areas (within
    0.1 mm: the simulated ball's position is single precision)."""
    g = m.core.config.geometry
    if abs(x) > g.half_length - 199.9 or abs(y) > g.half_width - 199.9:
        return False
    h = g.penalty_width / 2.0
    front = g.half_length - g.penalty_depth  # |x| of each area's front line
    for sx in (-1.0, 1.0):
        dx = max(0.0, front - sx * x)
        dy = max(0.0, abs(y) - h)
        if math.hypot(dx, dy) < 999.9:
            return False
    return True


def test_a_ball_lying_still_in_midfield_is_no_progress_then_force_start_not_a_foul() -> None:
    # Two robots of each team close round the ball (250 mm from its centre), nobody moves.
    setup = SimSetup(
        own=(RobotStart(1, 1250.0, 1000.0), RobotStart(2, 1500.0, 1250.0, -math.pi / 2)),
        opponents=(
            OpponentStart(1, 1750.0, 1000.0, math.pi),
            OpponentStart(2, 1500.0, 750.0, math.pi / 2),
        ),
    )
    m = Match(setup)
    until_command(m, "FORCE_START", 3.0)
    m.core.world.place_ball(1500.0, 1000.0)
    start = m.core.t_ns
    m.run(4.9)
    assert m.referee.command == "FORCE_START" and not of_type(m, "NO_PROGRESS_IN_GAME")
    stop = until_command(m, "STOP", 1.0)
    [stall] = of_type(m, "NO_PROGRESS_IN_GAME")
    assert stall.kind == "stoppage" and stall.team is None and not stall.counted
    assert 5.0 < (stall.t_ns - start) * 1e-9 < 5.1
    assert (round(stall.x), round(stall.y)) == (1500, 1000)
    assert m.states[-1].next_command == "FORCE_START"
    resumed = until_command(m, "FORCE_START", 1.0)
    assert 0.49 < (resumed - stop) * 1e-9 < 0.51  # after match.stop_s
    assert m.commands()[-2:] == ["STOP", "FORCE_START"]
    # Not a foul: no counter, no foul event; a legal spot, so the ball stays where it lay.
    assert m.referee.teams["blue"].fouls == 0 and m.referee.teams["yellow"].fouls == 0
    assert not [e for e in m.referee.events if e.kind == "foul"]
    x, y = ball_at(m)
    assert math.hypot(x - 1500.0, y - 1000.0) < 5.0


def test_a_ball_pushed_slowly_across_is_no_stall_until_it_stops() -> None:
    # Yellow 3 pushes the ball along y = 2000 at 0.15 m/s from 2 s to 10 s (1.2 m), then stops.
    path = after(2.0, -1000.0, 2000.0, 0.15, 0.0, 10.0)
    setup = SimSetup(opponents=(OpponentStart(3, -1000.0, 2000.0, 0.0, path),))
    m = Match(setup)
    until_command(m, "FORCE_START", 3.0)
    m.core.world.place_ball(-1000.0 + 115.0, 2000.0)
    m.run(10.0 - m.core.t_ns * 1e-9)
    x, _ = ball_at(m)
    assert x > -1000.0 + 115.0 + 900.0  # it did roll across
    assert not of_type(m, "NO_PROGRESS_IN_GAME") and m.referee.command == "FORCE_START"
    # Once it lies still, the stall runs from there.
    until_command(m, "STOP", 6.0)
    [stall] = of_type(m, "NO_PROGRESS_IN_GAME")
    assert 15.0 < stall.t_ns * 1e-9 < 15.6


def test_a_ball_lying_in_a_defense_area_is_keeper_held_ball_then_a_free_kick() -> None:
    # Blue's keeper (id 0) on its goal line; the ball lies still inside blue's defense area.
    setup = SimSetup(own=(RobotStart(0, -5800.0, 0.0),))
    m = Match(setup)
    until_command(m, "FORCE_START", 3.0)
    m.core.world.place_ball(AREA_X, 500.0)
    start = m.core.t_ns
    m.run(4.9)
    assert not of_type(m, "KEEPER_HELD_BALL") and m.referee.command == "FORCE_START"
    until_command(m, "STOP", 1.0)
    [foul] = of_type(m, "KEEPER_HELD_BALL")
    assert foul.kind == "foul" and foul.team == "blue" and foul.counted
    assert 5.0 < (foul.t_ns - start) * 1e-9 < 5.1
    assert (round(foul.x), round(foul.y)) == (AREA_X, 500)
    assert [r[:2] for r in foul.robots] == [("blue", 0)]
    assert m.referee.teams["blue"].fouls == 1 and m.referee.teams["yellow"].fouls == 0
    assert m.referee.teams["blue"].by_type["KEEPER_HELD_BALL"] == 1
    assert not of_type(m, "NO_PROGRESS_IN_GAME")  # the foul, not also the stall
    assert m.states[-1].next_command == "DIRECT_FREE_YELLOW"
    # The simulator put the ball on the nearest legal free-kick spot: 1 m before the area.
    x, y = ball_at(m)
    assert legal_free_kick_spot(m, x, y)
    assert math.hypot(x - (-4200.0 + 1000.0), y - 500.0) < 1.0
    until_command(m, "DIRECT_FREE_YELLOW", 1.0)


def test_leaving_the_defense_area_resets_the_keeper_held_time() -> None:
    # Yellow's area (+x): 4 s in, 0.5 s out, 4 s in is no foul; 5 s after it came back it is.
    m = Match(SimSetup())
    until_command(m, "FORCE_START", 3.0)
    m.core.world.place_ball(-AREA_X, 500.0)
    m.run(4.0)
    m.core.world.place_ball(3900.0, 500.0)  # 300 mm outside the area
    m.run(0.5)
    m.core.world.place_ball(-AREA_X, -500.0)
    back = m.core.t_ns
    m.run(4.0)
    assert not of_type(m, "KEEPER_HELD_BALL") and not of_type(m, "NO_PROGRESS_IN_GAME")
    until_command(m, "STOP", 1.5)
    [foul] = of_type(m, "KEEPER_HELD_BALL")
    assert foul.team == "yellow" and m.referee.teams["yellow"].fouls == 1
    assert 5.0 < (foul.t_ns - back) * 1e-9 < 5.1
    assert m.states[-1].next_command == "DIRECT_FREE_BLUE"
    x, y = ball_at(m)
    assert legal_free_kick_spot(m, x, y)


def test_neither_rule_runs_in_stop_placement_or_a_free_kick_not_in_play() -> None:
    # Both times 2 s; STOP, each placement and the free kick's own time last 3 s each.
    m = Match(
        SimSetup(),
        "match.no_progress_s=2",
        "match.keeper_held_s=2",
        "match.stop_s=3",
        "match.auto_placement=false",
        "match.placement_timeout_s=3",
        "match.free_kick_s=3",
    )
    m.run(0.05)
    m.core.world.place_ball(AREA_X, 500.0)  # in blue's area through STOP and the kick-off
    running = until_command(m, "FORCE_START", 5.0)  # the kicker did not kick
    assert running * 1e-9 > 3.9 and not of_type(m, "KEEPER_HELD_BALL")
    until_command(m, "STOP", 2.5)
    [foul] = of_type(m, "KEEPER_HELD_BALL")
    assert 2.0 < (foul.t_ns - running) * 1e-9 < 2.1  # from the FORCE_START, not before
    # STOP, then two placements that nobody makes, the ball still lying in blue's area
    # (defense areas may be entered to place), then the simulator places it for the free kick.
    until_command(m, "BALL_PLACEMENT_YELLOW", 3.5)
    until_command(m, "BALL_PLACEMENT_BLUE", 3.5)
    free_kick = until_command(m, "DIRECT_FREE_YELLOW", 3.5)
    assert len(of_type(m, "KEEPER_HELD_BALL")) == 1
    assert len(of_type(m, "PLACEMENT_FAILED")) == 2
    # The free kick counts as in play after its 3 s without a kick: only then the stall runs.
    until_command(m, "STOP", 6.0)
    [stall] = of_type(m, "NO_PROGRESS_IN_GAME")
    assert 5.0 < (stall.t_ns - free_kick) * 1e-9 < 5.1
    assert m.commands()[-3:] == ["BALL_PLACEMENT_BLUE", "DIRECT_FREE_YELLOW", "STOP"]


def test_a_robot_parked_in_the_placement_way_stretches_the_placement_once() -> None:
    # as in tests/test_sim_referee.py: yellow 3 pushes the ball over blue's goal line, a goal
    # kick placed by blue; yellow 3 stays where it stopped and yellow 4 stands for good, both
    # in the way from the ball to the spot. Each stay is called once (+10 s), so the placement
    # nobody makes fails at 3 + 2 x 10 s (it once stretched the placement by 10 s every 2 s,
    # for ever)
    parked = OpponentStart(4, -5500.0, 3500.0, math.pi)
    m = pushed_over_blue_goal_line("match.placement_timeout_s=3", also=(parked,))
    m.run(12.0, until=lambda: m.referee.command == "BALL_PLACEMENT_BLUE")
    assert m.referee.command == "BALL_PLACEMENT_BLUE"
    start = m.core.t_ns
    m.run(30.0, until=lambda: m.referee.command != "BALL_PLACEMENT_BLUE")
    took = (m.core.t_ns - start) * 1e-9
    assert 22.9 < took < 23.2, took
    calls = [e for e in m.referee.events if e.type == "BOT_INTERFERED_PLACEMENT"]
    assert sorted(e.robots[0][1] for e in calls) == [3, 4]
    assert all(e.team == "yellow" for e in calls)
    failed = [e for e in m.referee.events if e.type == "PLACEMENT_FAILED"]
    assert len(failed) == 1 and failed[0].team == "blue"


def test_a_ball_in_a_corner_is_placed_by_the_referee_not_by_a_team() -> None:
    # as in tests/test_sim_referee.py: yellow pushes the ball over blue's goal line, a goal kick
    # for blue, which places its balls itself; but the ball ends in the field's corner, where
    # RULES.md §7 lets no robot place it: the simulator puts it on the spot, then the free kick
    m = pushed_over_blue_goal_line()
    m.run(12.0, until=lambda: m.referee.command == "STOP")
    m.core.world.place_ball(-6550.0, 4750.0)  # rolled on into the corner
    m.run(5.0, until=lambda: m.referee.command == "DIRECT_FREE_BLUE")
    assert m.referee.command == "DIRECT_FREE_BLUE"
    assert "BALL_PLACEMENT_BLUE" not in m.commands()
    ball = m.core.ball_state()
    assert ball is not None and (round(ball.x), round(ball.y)) == (-5000, 4300)
