"""The improved mode at the ball and in matches (issue 14, play): a ball-handling goal is
approached at the paper's speeds, robots at the ball are contested as in the paper's mode, a
rolling ball's disc is swept along its track, and in matches the crash cap brakes for an
opponent closing in fast from beyond ``crash_range``."""

from __future__ import annotations

import dataclasses
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_field_profile
from susano_ai.planner.improved import crash_cap, swept_obstacles
from susano_ai.planner.planner import plan
from susano_ai.planner.speed import approach_cap, eq6_cap
from susano_ai.planner.steps import BALL_ID
from susano_ai.planner.types import Goal, Limits, PlannerState
from susano_ai.settings import PlannerSettings
from susano_ai.world import BallState, RobotState, WorldState

IMPROVED = dataclasses.replace(PlannerSettings(), mode="improved")
FIELD = load_field_profile("div-a-2026")


def _world(
    own: tuple[RobotState, ...],
    opponents: tuple[RobotState, ...] = (),
    ball: BallState | None = None,
) -> WorldState:
    return WorldState(0, own, opponents, ball, FIELD)


def _paper_cap(dist: float) -> float:
    return max(eq6_cap(dist, IMPROVED.stop_distance, IMPROVED.sp_min), approach_cap(dist, IMPROVED))


@settings(max_examples=60, deadline=None)
@given(
    start=st.floats(150.0, 1500.0),
    speed=st.floats(0.0, 3.0),
    dribbler=st.sampled_from([0.0, 1.0]),
    kick=st.sampled_from([0.0, 3.0]),
)
def test_a_ball_handling_goal_is_approached_at_the_papers_speeds(
    start: float, speed: float, dribbler: float, kick: float
) -> None:
    """A push (the target 80 mm past the ball, dribbler or kicker armed) is capped by the
    paper's Eq. 6 / final-approach cap: a dribbler catches a ball that arrives slowly."""
    me = RobotState(0, -start, 0.0, 0.0, speed, 0.0)
    ball = BallState(0.0, 0.0)
    goal = Goal(80.0, 0.0, 0.0, dribbler=dribbler, kick=kick)
    state = PlannerState(speed, 10)
    _, dec = plan(state, me, goal, _world((me,), ball=ball), FIELD, Limits(), IMPROVED)
    if dribbler or kick:  # the cap the speed ramps down to (at most improved_brake)
        assert dec.sp_max <= _paper_cap(dec.dist_to_target) + 1e-9
        assert dec.speed <= max(dec.sp_max, speed - IMPROVED.improved_brake * 0.016) + 1e-9
        assert dec.note != "path"
    else:  # the improved mode's own braking curve: faster once the robot is under way
        lead = dec.dist_to_target - 5.0 - speed * 16.0
        if start > 600.0 and speed > 1.0 and lead > 100.0:
            assert dec.sp_max > _paper_cap(dec.dist_to_target)


def test_a_robot_at_the_ball_is_contested_with_the_dribbler_on() -> None:
    """With the dribbler on, an opponent 150 mm from the ball does not push the target (the
    ball) off, and is passed at ``contest_clearance``; without it the target moves out."""
    me = RobotState(0, -1500.0, 0.0, 0.0)
    opp = RobotState(3, 0.0, 150.0, 0.0)
    ball = BallState(0.0, 0.0)
    world = _world((me,), (opp,), ball)
    on = Goal(0.0, 0.0, 0.0, dribbler=1.0)
    off = Goal(0.0, 0.0, 0.0)
    _, a = plan(PlannerState(), me, on, world, FIELD, Limits(), IMPROVED)
    _, b = plan(PlannerState(), me, off, world, FIELD, Limits(), IMPROVED)
    assert (a.target_x, a.target_y) == (0.0, 0.0)
    assert math.hypot(b.target_x - opp.x, b.target_y - opp.y) >= IMPROVED.target_clearance - 1e-6


def test_a_rolling_ball_is_avoided_along_its_track() -> None:
    """The rules' disc round a rolling ball is swept along its velocity (as a moving robot);
    a ball at rest is one circle."""
    me = RobotState(0, 2000.0, 0.0, 0.0)
    limits = Limits(avoid_ball_mm=600.0)
    rolling = _world((me,), ball=BallState(-1000.0, 0.0, 2.0, 0.0))
    resting = _world((me,), ball=BallState(-1000.0, 0.0))
    obs, _, _ = swept_obstacles(me, rolling, limits, IMPROVED, -3000.0, 1500.0, 1.0, None)
    still, _, _ = swept_obstacles(me, resting, limits, IMPROVED, -3000.0, 1500.0, 1.0, None)
    track = [o for o in obs if o[4] == BALL_ID]
    assert len([o for o in still if o[4] == BALL_ID]) == 1
    assert len(track) > 1 and max(o[0] for o in track) > -1000.0 + 500.0
    assert all(o[2] >= 690.0 or math.hypot(o[0] - me.x, o[1] - me.y) <= 690.0 for o in track)


def test_in_matches_the_crash_cap_brakes_for_an_opponent_beyond_crash_range() -> None:
    """``paper_crash_cap`` (on in matches): an opponent 1.5 m ahead coming at 2.5 m/s is braked
    for now (closing at 5 m/s the robot could not brake once within ``crash_range``); a
    teammate there, or the opponent without the switch, is not."""
    match = dataclasses.replace(IMPROVED, paper_crash_cap=True)
    opponent = [(1500.0, 0.0, -2.5, 0.0, IMPROVED.crash_speed)]
    teammate = [(1500.0, 0.0, -2.5, 0.0, 0.0)]
    assert crash_cap(0.0, 0.0, 1.0, 0.0, opponent, IMPROVED) == math.inf
    assert crash_cap(0.0, 0.0, 1.0, 0.0, teammate, match, True) == math.inf
    far = crash_cap(0.0, 0.0, 1.0, 0.0, opponent, match, True)
    assert far < 1.0
    # at the allowed speed the closing speed at contact stays under crash_speed
    gap = 1500.0 - 180.0
    allowed = math.sqrt(IMPROVED.crash_speed**2 + 2e-3 * IMPROVED.improved_decel * gap)
    assert far + 2.5 <= allowed + 1e-9


def test_a_robot_not_handling_the_ball_keeps_off_a_slow_ball_near_it() -> None:
    """No dribbler, kick or chip (and not the keeper): a ball lying or rolling slowly within a
    metre is passed round; with the dribbler on, as the keeper, or a fast ball, it is not."""
    me = RobotState(0, -1000.0, 0.0, 0.0)
    goal = Goal(1000.0, 0.0)
    lying = _world((me,), ball=BallState(-400.0, 0.0))
    _, a = plan(PlannerState(), me, goal, lying, FIELD, Limits(), IMPROVED)
    assert a.blocker_id == BALL_ID and a.side != 0 and abs(math.sin(a.heading)) > 0.1
    handling = dataclasses.replace(goal, dribbler=1.0)
    keeper = dataclasses.replace(goal, keeper=True)
    fast = _world((me,), ball=BallState(-400.0, 0.0, 0.0, 3.0))
    far = _world((me,), ball=BallState(400.0, 0.0))
    for g, w in ((handling, lying), (keeper, lying), (goal, fast), (goal, far)):
        _, b = plan(PlannerState(), me, g, w, FIELD, Limits(), IMPROVED)
        assert b.blocker_id != BALL_ID


def test_a_robot_at_the_ball_leaves_it_along_the_guard() -> None:
    """A robot at the ball (e.g. after releasing it) with a goal past it is never sent more than
    the guard's 1 mm closer to it than it is."""
    me = RobotState(0, -100.0, 0.0, 0.0)
    world = _world((me,), ball=BallState(0.0, 0.0))
    for tx, ty in ((-1000.0, 0.0), (0.0, 800.0), (600.0, 300.0)):
        _, dec = plan(PlannerState(), me, Goal(tx, ty), world, FIELD, Limits(), IMPROVED)
        hx, hy = math.cos(dec.heading), math.sin(dec.heading)
        closest = min(math.hypot(me.x + hx * d, me.y + hy * d) for d in range(0, 101, 5))
        assert closest >= 100.0 - 1.5
