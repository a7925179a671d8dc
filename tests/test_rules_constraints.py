"""The rules as constraints (pure): the game state from referee packets, the constraints of each
state, and goals moved to the nearest legal point."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_config
from susano_ai.referee import decode_referee, encode_referee
from susano_ai.settings import RulesSettings
from susano_ai.tick.constraints import (
    Capsule,
    Constraints,
    Disc,
    ball_ahead,
    constraints_for,
    escaping_disc,
    excess_ranks,
    legal_goal,
    robot_box,
    violated,
)
from susano_ai.tick.game import STATES, GameState, GameTracker
from susano_ai.world import BallState, WorldState

CFG = load_config(["sim"])
FIELD = CFG.geometry
RULES = RulesSettings()
RR = FIELD.robot_radius


def _world(ball: tuple[float, float] | None, t_ns: int = 0) -> WorldState:
    b = BallState(*ball) if ball is not None else None
    return WorldState(t_ns, (), (), b, FIELD)


def _referee(command: str, counter: int, t_ns: int, **kw: object) -> object:
    state, reason = decode_referee(
        encode_referee(command, command_counter=counter, packet_timestamp_us=t_ns // 1000, **kw),  # type: ignore[arg-type]
        t_ns,
    )
    assert state is not None, reason
    return state


def _c(
    state: str, robot: int = 3, *, kicker: bool = False, ball=(0.0, 0.0), **kw: object
) -> Constraints:  # type: ignore[no-untyped-def]
    in_play = bool(kw.pop("in_play", False))
    ahead = kw.pop("ball_to", None)
    game = GameState(state, keeper_id=0, ball_in_play=in_play, **kw)  # type: ignore[arg-type]
    return constraints_for(
        game,
        robot,
        kicker=kicker,
        excess_rank=None,
        ball=ball,
        field=FIELD,
        rules=RULES,
        stop_speed=1.4,
        ball_to=ahead,  # type: ignore[arg-type]
    )


# -- the game state ---------------------------------------------------------------------------


def test_kickoff_then_normal_start_then_ball_in_play_after_it_moved_50_mm_plus_the_margin() -> None:
    # the rule's 50 mm plus rules.margin_mm (50): a noisy ball is never in play early
    assert RULES.ball_moved_mm + RULES.margin_mm == 100.0
    g = GameTracker("blue", 0, RULES, referee_enabled=True, referee_timeout_s=1.0)
    s = g.update(_referee("PREPARE_KICKOFF_YELLOW", 1, 0), _world((0, 0)), "negative", 0)  # type: ignore[arg-type]
    assert s.state == "kickoff_theirs_prepare"
    s = g.update(_referee("NORMAL_START", 2, 10**8), _world((0, 0)), "negative", 10**8)  # type: ignore[arg-type]
    assert s.state == "kickoff_theirs" and not s.ball_in_play
    s = g.update(_referee("NORMAL_START", 2, 2 * 10**8), _world((60, 0)), "negative", 2 * 10**8)  # type: ignore[arg-type]
    assert s.state == "kickoff_theirs"
    s = g.update(_referee("NORMAL_START", 2, 3 * 10**8), _world((101, 0)), "negative", 3 * 10**8)  # type: ignore[arg-type]
    assert s.state == "running" and s.ball_in_play


def test_free_kick_in_play_after_the_division_timer() -> None:
    for division, seconds in (("A", 5.0), ("B", 10.0)):
        g = GameTracker(
            "blue", 0, RulesSettings(division=division), referee_enabled=True, referee_timeout_s=99
        )  # type: ignore[arg-type]
        ref = _referee("DIRECT_FREE_YELLOW", 1, 0)
        assert g.update(ref, _world((1000, 0)), "negative", 0).state == "free_kick_theirs"  # type: ignore[arg-type]
        t = round((seconds - 0.1) * 1e9)
        assert g.update(ref, _world((1000, 0)), "negative", t).state == "free_kick_theirs"  # type: ignore[arg-type]
        t = round((seconds + 0.1) * 1e9)
        assert g.update(ref, _world((1000, 0)), "negative", t).state == "running"  # type: ignore[arg-type]


def test_a_free_kick_follows_the_controllers_timer_when_it_sends_one() -> None:
    # the controller's time left (current_action_time_remaining) rules over our own 5 s: a
    # defender too close restarts it, and the ball is not in play at 5 s then
    g = GameTracker("blue", 0, RulesSettings(), referee_enabled=True, referee_timeout_s=99)
    at = _world((1000, 0))
    s = 1_000_000_000
    ref = _referee("DIRECT_FREE_YELLOW", 1, 0, current_action_time_remaining_us=5_000_000)
    assert g.update(ref, at, "negative", 0).state == "free_kick_theirs"  # type: ignore[arg-type]
    # at 3 s the timer restarted: 5 s left again, in a packet received then
    ref = _referee("DIRECT_FREE_YELLOW", 1, 3 * s, current_action_time_remaining_us=5_000_000)
    assert g.update(ref, at, "negative", 3 * s).state == "free_kick_theirs"  # type: ignore[arg-type]
    assert g.update(ref, at, "negative", round(5.5 * s)).state == "free_kick_theirs"  # type: ignore[arg-type]
    assert g.update(ref, at, "negative", round(8.1 * s)).state == "running"  # type: ignore[arg-type]


def test_the_referees_goalkeeper_and_our_colour() -> None:
    g = GameTracker("yellow", 0, RULES, referee_enabled=True, referee_timeout_s=1.0)
    ref = _referee("PREPARE_PENALTY_YELLOW", 1, 0, yellow_goalkeeper=4, blue_goalkeeper=2)
    s = g.update(ref, _world((0, 0)), "negative", 0)  # type: ignore[arg-type]
    assert s.state == "penalty_ours_prepare" and s.keeper_id == 4


def test_a_silent_referee_is_stop() -> None:
    g = GameTracker("blue", 0, RULES, referee_enabled=True, referee_timeout_s=1.0)
    ref = _referee("FORCE_START", 1, 0)
    assert g.update(ref, _world((0, 0)), "negative", 5 * 10**8).state == "running"  # type: ignore[arg-type]
    s = g.update(ref, _world((0, 0)), "negative", 15 * 10**8)  # type: ignore[arg-type]
    assert s.state == "stop" and s.referee_silent
    assert g.update(None, None, "negative", 0).state == "stop"
    off = GameTracker("blue", 0, RULES, referee_enabled=False, referee_timeout_s=1.0)
    assert off.update(None, None, "negative", 0).state == "running"


def test_designated_position_in_the_project_frame() -> None:
    g = GameTracker("blue", 0, RULES, referee_enabled=True, referee_timeout_s=1.0)
    ref = _referee("BALL_PLACEMENT_YELLOW", 1, 0, designated_position=(1000.0, -500.0))
    assert g.update(ref, None, "positive", 0).designated == (-1000.0, 500.0)  # type: ignore[arg-type]
    assert g.update(ref, None, "negative", 0).designated == (1000.0, -500.0)  # type: ignore[arg-type]


# -- constraints per state ----------------------------------------------------------------------


def test_stop_keeps_500_mm_plus_radius_and_margin_from_the_ball() -> None:
    c = _c("stop", ball=(1000.0, 0.0))
    assert c.speed_cap == 1.4 and "ball_500" in c.names
    x, y = legal_goal((1100.0, 0.0), (-3000.0, 0.0), c, FIELD)  # type: ignore[misc]
    assert math.hypot(x - 1000.0, y) >= 500.0 + RR + RULES.margin_mm


def test_a_rolling_balls_way_is_kept_clear_in_stop_and_at_their_free_kick_only() -> None:
    # 1.2 s ahead, straight on: a ball at 2 m/s along +x covers 2400 mm
    assert RULES.ball_path_s == 1.2
    assert ball_ahead(1000.0, 0.0, 2.0, 0.0, RULES) == (3400.0, 0.0)
    assert ball_ahead(1000.0, 0.0, 0.2, 0.1, RULES) is None  # slower than 0.25 m/s: at rest
    assert ball_ahead(1000.0, 0.0, math.nan, 0.0, RULES) is None
    off = dataclasses.replace(RULES, ball_path_s=0.0)
    assert ball_ahead(1000.0, 0.0, 2.0, 0.0, off) is None
    r = 500.0 + RR + RULES.margin_mm
    for state in ("stop", "free_kick_theirs"):
        c = _c(state, ball=(1000.0, 0.0), ball_to=(3400.0, 0.0))
        assert "ball_path_500" in c.names
        assert Capsule("ball_path_500", 1000.0, 0.0, 3400.0, 0.0, r) in c.keep_out
        # a goal on the way is moved off it sideways, the nearest way
        x, y = legal_goal((2500.0, 100.0), (2500.0, 2000.0), c, FIELD)  # type: ignore[misc]
        assert x == pytest.approx(2500.0) and y == pytest.approx(r + 1.0)
        # a robot standing on it leaves it as it leaves the disc, from the way's nearest point
        disc = escaping_disc((2500.0, -100.0), c)
        assert disc == Disc("ball_path_500", 2500.0, 0.0, r)
        assert escaping_disc((2500.0, -r + 10.0), c) is None  # within the margin: no escape
    for state in ("running", "free_kick_ours", "kickoff_theirs_prepare"):
        assert "ball_path_500" not in _c(state, ball_to=(3400.0, 0.0)).names


def test_a_robot_inside_the_stop_disc_leaves_it_straight_out_and_well_past_its_edge() -> None:
    # the robot 400 mm from the ball: out by the shortest way (radially), to a goal 300 mm past
    # the disc's edge, so the planner's distance cap does not make it crawl out
    c = _c("stop", ball=(1000.0, 0.0))
    r = 500.0 + RR + RULES.margin_mm
    x, y = legal_goal((-3000.0, 0.0), (1000.0, 400.0), c, FIELD)  # type: ignore[misc]
    assert math.isclose(x, 1000.0, abs_tol=1e-6) and r + 290.0 < y < r + 310.0


def test_a_robot_leaving_the_disc_aims_clear_of_robots_standing_round_it() -> None:
    # opponents ringed round the ball at 800 mm (as the baseline keeps in STOP): the point 300 mm
    # past the edge straight out lies in among them, where the planner finds no way and waits
    # inside the disc; the goal goes round to a gap in the ring, or, in a closed ring, to the
    # tried point with the most room
    c = _c("stop", ball=(1000.0, 0.0))
    r = 500.0 + RR + RULES.margin_mm
    robot = (1000.0, 400.0)

    def ring(angles: list[float]) -> list[tuple[float, float]]:
        return [(1000.0 + 800.0 * math.cos(a), 800.0 * math.sin(a)) for a in angles]

    alone = legal_goal((-3000.0, 0.0), robot, c, FIELD)
    assert alone is not None and alone[1] > r + 290.0  # without them: 300 mm on, as before
    gap = ring([1.2, 1.57, 1.94])  # a gap to either side of straight up
    turned = legal_goal((-3000.0, 0.0), robot, c, FIELD, [robot, *gap])
    assert turned is not None
    assert math.hypot(turned[0] - 1000.0, turned[1]) > r + 250.0  # still well out
    assert min(math.hypot(turned[0] - x, turned[1] - y) for x, y in gap) >= 300.0
    closed = ring([k * math.tau / 12 for k in range(12)])
    near = legal_goal((-3000.0, 0.0), robot, c, FIELD, [robot, *closed])
    assert near is not None and violated(*near, c, robot_box(c, FIELD)) == []
    # the tried point with the most room: more than on the disc's edge straight out
    edge = (1000.0, r)
    assert min(math.hypot(near[0] - x, near[1] - y) for x, y in closed) > min(
        math.hypot(edge[0] - x, edge[1] - y) for x, y in closed
    )
    # the robot itself (a point equal to it) is not another robot
    assert legal_goal((-3000.0, 0.0), robot, c, FIELD, [robot]) == alone


def test_robots_may_use_the_boundary_but_the_penalty_keeper_stays_on_its_line() -> None:
    # a ball in a corner: the point behind it lies over the lines; robots may drive there
    # (no rule keeps them inside), up to the walls
    corner = (-FIELD.half_length + 200.0, FIELD.half_width - 200.0)
    c = _c("running", ball=corner)
    out = legal_goal((-FIELD.half_length - 100.0, FIELD.half_width + 100.0), (0.0, 0.0), c, FIELD)
    assert out == (-FIELD.half_length - 100.0, FIELD.half_width + 100.0)
    far = legal_goal((-FIELD.half_length - 5000.0, 3000.0), (0.0, 0.0), c, FIELD)
    assert far is not None and far[0] > -FIELD.half_length - FIELD.boundary_width_goal_line
    # but not into a goal or behind it: in front of the goal line there, as before (ours: the
    # keeper, who may enter our defense area; theirs: our placer, who may enter theirs)
    keeper_c = _c("running", robot=0, ball=corner)
    placer_c = _c("placement_ours", kicker=True, ball=corner, designated=(0.0, 0.0))
    assert "placer" in placer_c.names
    for x, cc in ((-FIELD.half_length - 100.0, keeper_c), (FIELD.half_length + 300.0, placer_c)):
        out = legal_goal((x, 200.0), (0.0, 0.0), cc, FIELD)
        assert out is not None and abs(abs(out[0]) - (FIELD.half_length - RR)) <= 1.0, out
        assert "goal_frames" in cc.names
    keeper = _c("penalty_theirs", robot=0, ball=(-FIELD.half_length + 8000.0, 0.0))
    assert not keeper.on_surface


def test_their_kickoff_own_half_outside_circle_ours_lets_the_kicker_in() -> None:
    c = _c("kickoff_theirs_prepare")
    x, y = legal_goal((300.0, 200.0), (-2000.0, 0.0), c, FIELD)  # type: ignore[misc]
    assert x <= -RR and math.hypot(x, y) >= 500.0 + RR
    k = _c("kickoff_ours_prepare", kicker=True)
    x, y = legal_goal((-250.0, 0.0), (-2000.0, 0.0), k, FIELD)  # type: ignore[misc]
    assert math.hypot(x, y) < 500.0  # inside the circle, but not touching the ball
    assert math.hypot(x, y) >= RR + FIELD.ball_radius


def test_their_penalty_keeper_on_the_line_others_behind_the_ball() -> None:
    ball = (2000.0, 0.0)
    keeper = _c("penalty_theirs_prepare", robot=0, ball=ball)
    x, y = legal_goal((-4000.0, 300.0), (-4000.0, 300.0), keeper, FIELD)  # type: ignore[misc]
    assert abs(x + FIELD.half_length) <= RR and abs(y) <= FIELD.goal_width / 2.0
    other = _c("penalty_theirs_prepare", robot=3, ball=ball)
    x, _ = legal_goal((0.0, 0.0), (0.0, 0.0), other, FIELD)  # type: ignore[misc]
    assert x >= ball[0] + 1000.0 + RR


def test_their_placement_keeps_robots_off_the_segment_and_inside_ones_leave() -> None:
    c = _c("placement_theirs", ball=(0.0, 0.0), designated=(3000.0, 0.0))
    x, y = legal_goal((1500.0, 100.0), (1500.0, 100.0), c, FIELD)  # type: ignore[misc]
    assert abs(y) >= 500.0 + RR and abs(x - 1500.0) < 1.0  # the shortest way out: sideways


def test_own_defense_area_only_for_the_keeper() -> None:
    inside = (-FIELD.half_length + 300.0, 0.0)
    assert legal_goal(inside, (0.0, 0.0), _c("running", robot=0), FIELD) == inside
    x, y = legal_goal(inside, (0.0, 0.0), _c("running", robot=3), FIELD)  # type: ignore[misc]
    a = FIELD.own_penalty_area()
    assert not a.contains(x, y, RR)


def test_in_play_the_centre_keeps_radius_and_margin_from_their_defense_area() -> None:
    # a ball by their area: the attacker goes for it, but its centre stays 140 mm out (touching
    # the ball while partly inside is ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA); our placer may in
    a = FIELD.opponent_penalty_area()
    c = _c("running", ball=(a.x_min - 100.0, 0.0))
    assert "opponent_defense_area" in c.names
    x, _ = legal_goal((a.x_min - 10.0, 0.0), (0.0, 0.0), c, FIELD)  # type: ignore[misc]
    assert x <= a.x_min - RR - RULES.margin_mm
    placer = _c("placement_ours", kicker=True, ball=(a.x_min + 300.0, 0.0), designated=(0.0, 0.0))
    assert "opponent_defense_area" not in placer.names


def test_excess_robots_highest_ids_first_never_the_keeper() -> None:
    assert excess_ranks([0, 1, 2, 3, 4], 0, 3, "highest_ids") == {4: 0, 3: 1}
    assert excess_ranks([0, 1, 2, 3, 4], 0, 3, "lowest_ids") == {1: 0, 2: 1}
    assert excess_ranks([0, 1, 2], 0, None, "highest_ids") == {}
    game = GameState("running", max_allowed_bots=3)
    c = constraints_for(
        game, 4, kicker=False, excess_rank=0, ball=None, field=FIELD, rules=RULES, stop_speed=1.4
    )
    x, y = legal_goal((0.0, 0.0), (0.0, 0.0), c, FIELD)  # type: ignore[misc]
    assert abs(y) > FIELD.half_width + RR and abs(x) <= 1000.0


def test_halt_stops() -> None:
    assert _c("halt").stop


# -- the invariant --------------------------------------------------------------------------------

coord = st.floats(-7000.0, 7000.0, allow_nan=False)
point = st.tuples(coord, coord)


@settings(max_examples=300, deadline=None)
@given(
    state=st.sampled_from(STATES),
    goal=point,
    robot=point,
    ball=st.one_of(st.none(), st.tuples(st.floats(-5500, 5500), st.floats(-4000, 4000))),
    designated=st.tuples(st.floats(-5500, 5500), st.floats(-4000, 4000)),
    robot_id=st.integers(0, 5),
    kicker=st.booleans(),
    in_play=st.booleans(),
)
def test_a_moved_goal_satisfies_every_active_constraint(
    state: str,
    goal: tuple[float, float],
    robot: tuple[float, float],
    ball: tuple[float, float] | None,
    designated: tuple[float, float],
    robot_id: int,
    kicker: bool,
    in_play: bool,
) -> None:
    game = GameState(state, ball_in_play=in_play, keeper_id=0, designated=designated)
    c = constraints_for(
        game,
        robot_id,
        kicker=kicker,
        excess_rank=None,
        ball=ball,
        field=FIELD,
        rules=RULES,
        stop_speed=1.4,
    )
    out = legal_goal(goal, robot, c, FIELD)
    assert out == legal_goal(goal, robot, c, FIELD)  # deterministic
    if c.stop:
        return
    if out is None:
        return  # no legal point: the tick stops the robot
    assert violated(*out, c, robot_box(c, FIELD)) == [], (state, out)


def test_kicker_and_dribbler_only_where_the_ball_may_be_handled() -> None:
    assert _c("running").may_touch_ball
    assert not _c("stop").may_touch_ball and "no_ball_handling" in _c("stop").names
    assert not _c("kickoff_ours_prepare", kicker=True).may_touch_ball
    assert _c("kickoff_ours", kicker=True).may_touch_ball
    assert not _c("kickoff_ours", kicker=False).may_touch_ball
    assert not _c("free_kick_theirs").may_touch_ball
    assert _c("free_kick_theirs", in_play=True).may_touch_ball


def test_the_referees_max_allowed_bots_reaches_the_game_state() -> None:
    from susano_ai.referee import TeamValues

    data = encode_referee(
        "FORCE_START",
        command_counter=1,
        blue=TeamValues("blue", max_allowed_bots=4, can_place_ball=False),
        yellow=TeamValues("yellow"),
    )
    state, reason = decode_referee(data, 0)
    assert state is not None, reason
    g = GameTracker("blue", 0, RULES, referee_enabled=True, referee_timeout_s=1.0)
    s = g.update(state, None, "negative", 0)
    assert s.max_allowed_bots == 4 and not s.can_place_ball


def test_a_ball_in_play_inside_our_defense_area_is_the_keepers() -> None:
    # a defender pushed into our area with the ball at its dribbler touched it from entirely
    # inside (DEFENDER_IN_DEFENSE_AREA, a penalty): while the ball is in play inside our area,
    # every robot but the keeper keeps 150 mm of air to it and is disarmed
    inside = (-FIELD.half_length + 300.0, 200.0)
    field_robot = _c("running", ball=inside, in_play=True)
    assert "keeper_ball" in field_robot.names and not field_robot.may_touch_ball
    r = 150.0 + RR + RULES.margin_mm
    out = legal_goal(inside, (-3000.0, 0.0), field_robot, FIELD)
    assert out is not None and math.hypot(out[0] - inside[0], out[1] - inside[1]) >= r - 1e-6
    keeper = _c("running", robot=0, ball=inside, in_play=True)
    assert "keeper_ball" not in keeper.names and keeper.may_touch_ball
    outside = (-FIELD.half_length + FIELD.penalty_depth + 50.0, 200.0)
    assert "keeper_ball" not in _c("running", ball=outside, in_play=True).names
