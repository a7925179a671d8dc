"""plan(): SP0 hold, ramp, rule cap, settling, frames, heading; Hypothesis invariants."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_field_profile
from susano_ai.planner.planner import Approach, obstacles_for, plan
from susano_ai.planner.types import Goal, Limits, PlannerState
from susano_ai.settings import PlannerSettings
from susano_ai.world import BallState, RobotState, WorldState

S = PlannerSettings()
F = load_field_profile("div-a-2026")


def world(robot: RobotState, opponents: tuple[RobotState, ...] = ()) -> WorldState:
    return WorldState(0, (robot,), opponents, None, F)


def test_sp0_held_five_cycles_then_ramp() -> None:
    robot = RobotState(0, -3000, 0, 0.0)
    state = PlannerState()
    speeds = []
    for _ in range(8):
        state, d = plan(state, robot, Goal(3000, 0), world(robot), F, Limits(), S)
        speeds.append(d.speed)
    assert speeds[:5] == [1.2] * 5
    assert speeds[5:] == pytest.approx([1.24, 1.28, 1.32])


def test_rule_cap_is_never_exceeded() -> None:
    robot = RobotState(0, -3000, 0, 0.0)
    state = PlannerState(speed=2.8, cycles=50, goal_x=3000, goal_y=0)
    state, d = plan(state, robot, Goal(3000, 0), world(robot), F, Limits(speed_cap=1.5), S)
    assert d.speed == 1.5 and d.cap_rule == 1.5
    assert math.hypot(d.command.forward, d.command.left) == pytest.approx(1.5)
    _, halt = plan(state, robot, Goal(3000, 0), world(robot), F, Limits(speed_cap=0.0), S)
    assert halt.speed == 0.0 and halt.command.forward == 0.0


def test_command_is_in_the_robot_frame() -> None:
    # moving +x in the field while facing +y: the robot moves to its right (negative left)
    robot = RobotState(0, -3000, 0, math.pi / 2)
    _, d = plan(PlannerState(), robot, Goal(3000, 0), world(robot), F, Limits(), S)
    assert d.command.forward == pytest.approx(0.0, abs=1e-9)
    assert d.command.left == pytest.approx(-1.2)
    assert d.heading == pytest.approx(0.0)


def test_heading_control() -> None:
    robot = RobotState(0, 0, 0, 0.0)
    _, d = plan(PlannerState(), robot, Goal(1000, 0, theta=0.1), world(robot), F, Limits(), S)
    assert d.command.angular == pytest.approx(S.heading_gain * 0.1)
    _, d = plan(PlannerState(), robot, Goal(1000, 0, theta=3.0), world(robot), F, Limits(), S)
    assert d.command.angular == S.max_angular
    _, d = plan(PlannerState(), robot, Goal(1000, 0), world(robot), F, Limits(), S)
    assert d.command.angular == 0.0


def test_settles_on_the_target_instead_of_creeping() -> None:
    """A robot that follows its command exactly reaches the target and settles."""
    x = -1000.0
    state = PlannerState()
    ticks = 0
    for _ in range(400):
        ticks += 1
        robot = RobotState(0, x, 0.0, 0.0, vx=state.speed)
        state, d = plan(state, robot, Goal(0.0, 0.0), world(robot), F, Limits(), S)
        if d.settled:
            break
        x += d.command.forward * 16.0
    assert d.settled and abs(x) <= S.settle_distance
    assert ticks * 0.016 < 2.5  # creeping at 0.01 m/s over the last 60 mm alone would take 6 s
    # settled: stays settled under noise, restarts when pushed away or given a new goal
    robot = RobotState(0, x + 5.0, 3.0, 0.0)
    state, d = plan(state, robot, Goal(0.0, 0.0), world(robot), F, Limits(), S)
    assert d.settled and d.command.forward == 0.0
    robot = RobotState(0, x + 200.0, 0.0, 0.0)
    _, d = plan(state, robot, Goal(0.0, 0.0), world(robot), F, Limits(), S)
    assert not d.settled


def test_bad_input_stops() -> None:
    robot = RobotState(0, math.nan, 0.0, 0.0)
    _, d = plan(PlannerState(), robot, Goal(0.0, 0.0), world(robot), F, Limits(), S)
    assert d.command.forward == 0.0 and d.command.left == 0.0 and d.note


def test_ball_is_avoided_when_the_rules_say_so() -> None:
    robot = RobotState(0, -2000, 0, 0.0)
    w = WorldState(0, (robot,), (), BallState(0.0, 30.0), F)
    _, d = plan(PlannerState(), robot, Goal(2000, 0), w, F, Limits(avoid_ball_mm=500.0), S)
    assert d.blocker_id == -10 and d.side == -1
    _, d = plan(PlannerState(), robot, Goal(2000, 0), w, F, Limits(), S)
    assert d.blocker_id == -1


def _seen_at(other: RobotState, approach: Approach) -> tuple[float, float]:
    w = WorldState(0, (RobotState(0, approach.x, approach.y, 0.0),), (other,), None, F)
    ((x, y, _r, _e, _id),) = obstacles_for(0, w, Limits(), S, approach)
    return x, y


def test_a_moving_robot_is_avoided_where_it_will_be_at_the_closest_approach() -> None:
    # Robot at the origin going +x at 2 m/s; an opponent 2 m ahead and 1 m to the right coming
    # across at 1 m/s: the two meet at (2000, 0) after exactly 1 s.
    far = Approach(0.0, 0.0, 1.0, 0.0, 2000.0, 2.0)
    crossing = RobotState(4, 2000.0, -1000.0, 0.0, vx=0.0, vy=1.0)
    assert _seen_at(crossing, far) == pytest.approx((2000.0, 0.0))
    # ... looking at most 0.5 s ahead: where it is then.
    assert _seen_at(crossing, far._replace(horizon_s=0.5)) == pytest.approx((2000.0, -500.0))
    # Already behind the robot and going away: the closest approach is now.
    assert _seen_at(RobotState(4, -500.0, 0.0, 0.0, vx=-1.0), far) == (-500.0, 0.0)
    # Moving exactly with the robot: the distance never changes, it stays where it is.
    assert _seen_at(RobotState(4, 1000.0, 300.0, 0.0, vx=2.0), far) == (1000.0, 300.0)
    for v in (math.nan, math.inf, 1e305):
        assert _seen_at(RobotState(4, 1000.0, 300.0, 0.0, vx=v, vy=v), far) == (1000.0, 300.0)
    # Tracker noise on a standing robot (under predict_min_speed) is not motion.
    assert _seen_at(RobotState(4, 2000.0, -1000.0, 0.0, vy=0.1), far) == (2000.0, -1000.0)


def test_prediction_only_with_an_approach_and_for_own_robots_too() -> None:
    me = RobotState(0, 0.0, 0.0, 0.0)
    mate = RobotState(5, 2000.0, -1000.0, 0.0, vx=0.0, vy=1.0)
    w = WorldState(0, (me, mate), (), None, F)
    approach = Approach(0.0, 0.0, 1.0, 0.0, 2000.0, S.predict_horizon_s)
    ((x, y, _r, _e, oid),) = obstacles_for(0, w, Limits(), S, approach)
    assert oid == 105 and (x, y) == pytest.approx((2000.0, -1000.0 + 1000.0 * S.predict_horizon_s))
    ((x, y, _r, _e, _id),) = obstacles_for(0, w, Limits(), S)
    assert (x, y) == (2000.0, -1000.0)


coord_x = st.floats(-6500, 6500, allow_nan=False)
coord_y = st.floats(-5000, 5000, allow_nan=False)
robots = st.builds(
    RobotState,
    id=st.integers(0, 15),
    x=coord_x,
    y=coord_y,
    theta=st.floats(-4, 4),
    vx=st.floats(-3, 3),
    vy=st.floats(-3, 3),
)
states = st.builds(
    PlannerState,
    speed=st.floats(0, 3.5),
    cycles=st.integers(0, 10),
    side=st.sampled_from([-1, 0, 1]),
    blocker_id=st.integers(-5, 115),
    goal_x=st.one_of(st.just(math.nan), coord_x),
    goal_y=coord_y,
    settled=st.booleans(),
)


@settings(max_examples=300, deadline=None)
@given(
    state=states,
    robot=robots,
    gx=coord_x,
    gy=coord_y,
    theta=st.one_of(st.none(), st.floats(-4, 4)),
    keeper=st.booleans(),
    opponents=st.lists(robots, max_size=11),
    cap=st.floats(0.0, 3.0),
    ball_avoid=st.sampled_from([0.0, 500.0]),
)
def test_random_worlds_never_nan_never_above_cap_deterministic(
    state: PlannerState,
    robot: RobotState,
    gx: float,
    gy: float,
    theta: float | None,
    keeper: bool,
    opponents: list[RobotState],
    cap: float,
    ball_avoid: float,
) -> None:
    w = WorldState(0, (robot,), tuple(opponents), BallState(gx / 2, gy / 2), F)
    goal = Goal(gx, gy, theta, keeper)
    limits = Limits(speed_cap=cap, avoid_ball_mm=ball_avoid)
    s1, d1 = plan(state, robot, goal, w, F, limits, S)
    s2, d2 = plan(state, robot, goal, w, F, limits, S)
    assert (s1, d1.command, d1.speed, d1.side, d1.blocker_id) == (
        s2,
        d2.command,
        d2.speed,
        d2.side,
        d2.blocker_id,
    )
    c = d1.command
    assert all(math.isfinite(v) for v in (c.forward, c.left, c.angular, d1.speed, s1.speed))
    assert 0.0 <= d1.speed <= cap + 1e-12
    assert math.hypot(c.forward, c.left) <= cap + 1e-9
    assert abs(c.angular) <= S.max_angular + 1e-12


def _drive(goal: Goal, opponents: tuple[RobotState, ...], s: PlannerSettings) -> float:
    """A robot that follows its commands exactly from (-600, 0), facing +x, for 3 s: the least
    distance (mm) it came to the point (0, 0)."""
    x, y = -600.0, 0.0
    state = PlannerState()
    least = math.inf
    ball = BallState(0.0, 0.0)
    for _ in range(190):
        robot = RobotState(0, x, y, 0.0, vx=state.speed)
        w = WorldState(0, (robot,), opponents, ball, F)
        state, d = plan(state, robot, goal, w, F, Limits(), s)
        x += d.command.forward * 16.0
        y += d.command.left * 16.0
        least = min(least, math.hypot(x, y))
    return least


def test_a_robot_handling_the_ball_may_come_close_to_opponents_at_the_ball() -> None:
    # the ball at (0, 0) with two opponents at it (one touching it), as in a jam seen in a
    # bench match; our robot drives into the ball with its dribbler on (the game layer's push):
    # it gets the ball to its mouth (centre to ball centre about 101.5 mm), where R_CR and the
    # target clearance would hold it off, out of reach
    opp = (RobotState(0, 104.0, -49.0, math.pi), RobotState(1, 166.0, 120.0, math.pi))
    ux, uy = 0.835, 0.551
    push = Goal(80.0 * ux, 80.0 * uy, math.atan2(uy, ux), dribbler=1.0)
    assert _drive(push, opp, S) < 100.0
    off = PlannerSettings(contest_clearance=0.0)
    assert _drive(push, opp, off) > 125.0
    # without the dribbler (only going near) the usual clearance holds
    near = Goal(80.0 * ux, 80.0 * uy, math.atan2(uy, ux))
    assert _drive(near, opp, S) > 125.0


def test_paper_mode_keeps_the_closing_speed_toward_an_opponent_under_the_crash_rule() -> None:
    # ours at 2.5 m/s toward a target straight ahead, an opponent 532 mm away 23 degrees off
    # the way, coming at it: the closing speed along the centre line stays under what lets it
    # brake to crash_speed by a touch (sqrt(v0^2 + 2 a gap)), and only with the cap
    d, a = 532.0, math.radians(23.0)
    ux, uy = math.cos(a), math.sin(a)
    ovx, ovy = -0.79, 0.35
    allowed = math.sqrt(S.crash_speed**2 + 2.0 * S.improved_decel * 1e-3 * (d - 180.0))
    for cap in (True, False):
        s = PlannerSettings(paper_crash_cap=cap)
        state = PlannerState(speed=2.5, cycles=50, goal_x=3000.0, goal_y=0.0)
        robot = RobotState(0, 0.0, 0.0, 0.0, vx=2.5)
        opp = (RobotState(0, d * ux, d * uy, math.pi, vx=ovx, vy=ovy),)
        w = WorldState(0, (robot,), opp, None, F)
        _, dec = plan(state, robot, Goal(3000.0, 0.0), w, F, Limits(), s)
        vx, vy = dec.command.forward, dec.command.left  # heading 0: the field frame
        closing = (vx - ovx) * ux + (vy - ovy) * uy
        assert (closing <= allowed + 1e-9) is cap, (cap, closing, allowed)


def test_paper_mode_yields_to_an_opponent_faster_than_the_crash_speed_on_a_course_near_it() -> None:
    # ours crossing at 2 m/s, an opponent coming across at 2 m/s to meet it in 0.5 s: a touch
    # would be a crash whatever ours does along the line, both at fault at about the same
    # speed (a drawn crash), and the crash-rule cap does not see it yet (beyond crash_range).
    # Ours keeps its speed 0.5 m/s under the opponent's, so a touch is the opponent's foul
    # alone; an opponent that passes clear, or comes slower than crash_speed, changes nothing.
    def speed(opp: RobotState) -> float:
        s = PlannerSettings(paper_crash_cap=True)
        state = PlannerState(speed=2.0, cycles=50, goal_x=0.0, goal_y=3000.0)
        robot = RobotState(0, 0.0, 0.0, math.pi / 2, vx=0.0, vy=2.0)
        w = WorldState(0, (robot,), (opp,), None, F)
        _, dec = plan(state, robot, Goal(0.0, 3000.0, math.pi / 2), w, F, Limits(), s)
        return math.hypot(dec.command.forward, dec.command.left)

    at_us = RobotState(0, 1000.0, 1000.0, math.pi, vx=-2.0)  # meets ours at (0, 1000) in 0.5 s
    assert speed(at_us) <= 2.0 - 0.5 + 1e-9
    clear = RobotState(0, 700.0, -900.0, math.pi, vx=-2.0)  # crosses 900 mm behind ours
    assert speed(clear) > 1.9
    slow = RobotState(0, 1000.0, 1000.0, math.pi, vx=-1.0)  # at 1 m/s: no crash
    assert speed(slow) > 1.9
    # traced (a drawn crash): one at 2 m/s running beside ours, 300 mm off, its course grazing
    # ours in 0.6 s at a closing speed of only 0.5 m/s (no crash as it goes): it may turn into
    # ours, so ours yields to it too
    beside = RobotState(0, -300.0, 0.0, math.pi / 2, vx=0.5, vy=math.sqrt(4.0 - 0.25))
    assert speed(beside) <= 2.0 - 0.5 + 1e-9


def test_paper_mode_holds_its_course_while_the_turn_would_cross_a_fast_opponents_way() -> None:
    # traced (a crash at 2.65 m/s, ours at fault): ours at 2.9 m/s running beside an opponent
    # at 2 m/s, 960 mm apart, given a new goal across the opponent's way. Its straight course
    # passes 880 mm clear of the opponent; the course it would turn to meets it in 0.54 s, and
    # braking in the turn was too slow (2.75 -> 2.65 m/s in 0.35 s). Ours holds its course,
    # unbraked, until the turn is clear; a goal whose way is clear it turns to at once.
    s = PlannerSettings(paper_crash_cap=True)
    opp = RobotState(0, 97.0, 456.0, 0.0, vx=1.92, vy=-0.18)
    robot = RobotState(5, -241.0, 1381.0, -0.1, vx=2.88, vy=-0.3)
    w = WorldState(0, (robot,), (opp,), None, F)
    state = PlannerState(speed=3.0, cycles=50, goal_x=3600.0, goal_y=-1900.0)

    def decide(goal: Goal) -> tuple[float, float]:
        st = replace(state, goal_x=goal.x, goal_y=goal.y)
        _, dec = plan(st, robot, goal, w, F, Limits(), s)
        return dec.speed, dec.heading

    speed, heading = decide(Goal(3600.0, -1900.0, 0.0))
    assert speed > 2.5 and heading == pytest.approx(math.atan2(-0.3, 2.88))
    speed, heading = decide(Goal(4600.0, 2900.0, 0.0))  # away from the opponent: turns
    assert speed > 2.5 and heading > 0.2
