"""The improved planner (``planner.mode = "improved"``, issue 14): the mode switch leaves the
paper's mode untouched, the improved mode is deterministic, passes the moving scenarios without
contact or crash, predicts teammates with their planned velocities, and caps the closing speed
by the crash rule."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.bench.harness import SimParams, simulate
from susano_ai.config import load_field_profile
from susano_ai.planner.improved import crash_cap, planned_velocity, swept_obstacles
from susano_ai.planner.planner import plan
from susano_ai.planner.types import Goal, Limits, PlannerState
from susano_ai.scenario import find_scenario
from susano_ai.settings import PlannerSettings
from susano_ai.world import RobotState, WorldState

PAPER = PlannerSettings()
IMPROVED = dataclasses.replace(PAPER, mode="improved")
FIELD = load_field_profile("div-a-2026")


def _world(own: tuple[RobotState, ...], opponents: tuple[RobotState, ...] = ()) -> WorldState:
    return WorldState(0, own, opponents, None, FIELD)


def test_the_default_is_the_papers_mode_and_planned_changes_nothing_there() -> None:
    assert PAPER.mode == "paper"
    me = RobotState(0, -2000.0, 0.0, 0.0, 1.0, 0.0)
    mate = RobotState(1, 0.0, 100.0, 0.0, 0.0, 0.0)
    world = _world((me, mate), (RobotState(3, 800.0, -50.0, 0.0),))
    goal = Goal(2000.0, 0.0)
    a = plan(PlannerState(), me, goal, world, FIELD, Limits(), PAPER)
    b = plan(PlannerState(), me, goal, world, FIELD, Limits(), PAPER, {1: (2.0, -1.0)})
    assert a == b


@pytest.mark.parametrize(
    "name", ["moving-cross-10", "moving-cross-15", "moving-cross-20", "moving-head-on"]
)
def test_improved_passes_moving_robots_without_contact_or_crash(name: str) -> None:
    res = simulate(find_scenario(name), IMPROVED, SimParams(seed=1), keep_trace=False)
    assert res.reached and res.contacts == 0 and res.crashes == 0
    assert res.min_gap_mm >= 50.0, res.min_gap_mm


@pytest.mark.parametrize(
    "name", ["crowd-eleven", "dense-wall-of-five", "paper-fig12a", "paper-fig12b"]
)
def test_improved_passes_standing_robots_with_air(name: str) -> None:
    res = simulate(find_scenario(name), IMPROVED, SimParams(seed=1), keep_trace=False)
    assert res.reached and res.contacts == 0 and res.side_switches == 0
    assert res.min_gap_mm >= 50.0, res.min_gap_mm


def test_improved_is_deterministic() -> None:
    scn = find_scenario("own-robots-swap")
    a = simulate(scn, IMPROVED, SimParams(seed=3))
    b = simulate(scn, IMPROVED, SimParams(seed=3))
    assert a.trace_x == b.trace_x and a.trace_y == b.trace_y and a.time_s == b.time_s


def test_a_teammate_is_predicted_with_its_planned_velocity() -> None:
    me = RobotState(0, -2000.0, 0.0, 0.0)
    mate = RobotState(1, 0.0, -1000.0, 0.0, 0.0, 0.0)  # standing, as tracked
    world = _world((me, mate))
    still, _, _ = swept_obstacles(me, world, Limits(), IMPROVED, 2000.0, 0.0, 1.0, None)
    moving, _, _ = swept_obstacles(me, world, Limits(), IMPROVED, 2000.0, 0.0, 1.0, {1: (0.0, 1.5)})
    assert len(still) == 1
    assert len(moving) > 1 and all(ob[4] == 101 for ob in moving)
    assert max(ob[1] for ob in moving) > -1000.0 + 500.0  # swept up toward our path
    # the radius grows with the prediction time
    assert moving[-1][2] > moving[0][2]


def test_planned_velocity_of_a_decision() -> None:
    me = RobotState(0, -2000.0, 0.0, 0.0)
    state, dec = plan(
        PlannerState(), me, Goal(2000.0, 0.0), _world((me,)), FIELD, Limits(), IMPROVED
    )
    vx, vy = planned_velocity(dec)
    assert vx == pytest.approx(dec.speed) and abs(vy) < 1e-9 and state.speed == dec.speed


def test_crash_cap_limits_the_closing_speed_at_contact() -> None:
    # a standing robot dead ahead at contact distance: at most crash_speed toward it
    bodies = [(180.0, 0.0, 0.0, 0.0, 1.2)]
    assert crash_cap(0.0, 0.0, 1.0, 0.0, bodies, IMPROVED) == pytest.approx(IMPROVED.crash_speed)
    # one coming at us at 2 m/s: we may not close in at all
    assert crash_cap(0.0, 0.0, 1.0, 0.0, [(180.0, 0.0, -2.0, 0.0, 1.2)], IMPROVED) == 0.0
    # one running away at 1 m/s lets us follow faster
    assert crash_cap(0.0, 0.0, 1.0, 0.0, [(180.0, 0.0, 1.0, 0.0, 1.2)], IMPROVED) == pytest.approx(
        IMPROVED.crash_speed + 1.0
    )
    # beside the path (ray passes clear) or behind: no cap
    assert crash_cap(0.0, 0.0, 1.0, 0.0, [(300.0, 400.0, 0.0, 0.0, 1.2)], IMPROVED) == math.inf
    assert crash_cap(0.0, 0.0, 1.0, 0.0, [(-200.0, 0.0, 0.0, 0.0, 1.2)], IMPROVED) == math.inf


@settings(max_examples=60, deadline=None)
@given(
    ox=st.floats(-3000, 3000),
    oy=st.floats(-3000, 3000),
    ovx=st.floats(-3, 3),
    ovy=st.floats(-3, 3),
    cap=st.floats(0.0, 3.0),
    speed=st.floats(0.0, 3.0),
)
def test_improved_never_exceeds_the_rule_cap_and_stays_finite(
    ox: float, oy: float, ovx: float, ovy: float, cap: float, speed: float
) -> None:
    me = RobotState(0, -1000.0, 0.0, 0.3, speed, 0.0)
    world = _world((me,), (RobotState(4, ox, oy, 0.0, ovx, ovy),))
    state = PlannerState(speed=speed, cycles=10, goal_x=2000.0, goal_y=500.0)
    new, dec = plan(state, me, Goal(2000.0, 500.0, 0.0), world, FIELD, Limits(cap), IMPROVED)
    assert 0.0 <= dec.speed <= cap + 1e-12
    assert all(math.isfinite(v) for v in (dec.command.forward, dec.command.left, new.speed))
