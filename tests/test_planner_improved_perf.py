"""The improved mode's compute (issue 14): the avoidance rules on the units near the DPL
(``improved._chain_candidates``) give what they give on every obstacle, and no curve in time is
sampled under a speed cap that would make it endless."""

from __future__ import annotations

import dataclasses
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_field_profile
from susano_ai.planner.avoidance import avoid, virtual_obstacles
from susano_ai.planner.improved import _chain_candidates, _swept
from susano_ai.planner.penalty import penalty_zones, zones_to_keep
from susano_ai.planner.planner import plan
from susano_ai.planner.track import TimedPath, TrackedPath, TrackState
from susano_ai.planner.types import Goal, Limits, PlannerState
from susano_ai.settings import PlannerSettings
from susano_ai.world import BallState, RobotState, WorldState

IMPROVED = dataclasses.replace(PlannerSettings(), mode="improved")
FIELD = load_field_profile("div-a-2026")

_coord_x = st.floats(-5500.0, 5500.0)
_coord_y = st.floats(-4000.0, 4000.0)
_speed = st.one_of(st.just(0.0), st.floats(-3.0, 3.0))
_robot = st.tuples(_coord_x, _coord_y, _speed, _speed)


@settings(max_examples=300, deadline=None)
@given(
    me=st.tuples(_coord_x, _coord_y, _speed, _speed),
    target=st.tuples(_coord_x, _coord_y),
    opponents=st.lists(_robot, max_size=11),
    mates=st.lists(_robot, max_size=10),
    planned=st.lists(st.booleans(), min_size=10, max_size=10),
    ball=st.one_of(st.none(), st.tuples(_coord_x, _coord_y, st.floats(0.0, 600.0))),
    discs=st.lists(st.tuples(_coord_x, _coord_y, st.floats(50.0, 700.0)), max_size=4),
    crowd=st.booleans(),
)
def test_the_rules_on_the_candidate_units_answer_as_on_every_obstacle(
    me: tuple[float, float, float, float],
    target: tuple[float, float],
    opponents: list[tuple[float, float, float, float]],
    mates: list[tuple[float, float, float, float]],
    planned: list[bool],
    ball: tuple[float, float, float] | None,
    discs: list[tuple[float, float, float]],
    crowd: bool,
) -> None:
    if crowd:  # everything near the robot's way: long neighbour chains
        opponents = [(me[0] + x * 0.2, me[1] + y * 0.2, vx, vy) for x, y, vx, vy in opponents]
        mates = [(me[0] + x * 0.2, me[1] + y * 0.2, vx, vy) for x, y, vx, vy in mates]
    robot = RobotState(0, me[0], me[1], 0.0, me[2], me[3])
    own = (robot, *(RobotState(i + 1, *m[:2], 0.0, *m[2:]) for i, m in enumerate(mates)))
    opp = tuple(RobotState(i, *o[:2], 0.0, *o[2:]) for i, o in enumerate(opponents))
    ball_state = None if ball is None else BallState(ball[0], ball[1])
    world = WorldState(0, own, opp, ball_state, FIELD)
    limits = Limits(avoid_ball_mm=ball[2] if ball else 0.0, keep_out=tuple(discs))
    plans = {i + 1: (m[3], -m[2]) for i, m in enumerate(mates) if planned[i]}
    tx, ty = target
    obstacles, _full, _bodies, _scene, units = _swept(
        robot, world, limits, IMPROVED, tx, ty, max(math.hypot(me[2], me[3]), 1.0), plans
    )
    zones = zones_to_keep(penalty_zones(FIELD, False, limits, IMPROVED), *me[:2], tx, ty, FIELD)
    virtuals = virtual_obstacles(zones, IMPROVED.r_cr, IMPROVED.e_cr)
    width = max(IMPROVED.pass_width, 2.0 * IMPROVED.improved_clearance)
    chain = _chain_candidates(me[0], me[1], tx, ty, obstacles, units, width)
    assert all(ob in obstacles for ob in chain)
    for held_id, held_side, hysteresis in ((-1, 0, 0.35), (101, -1, math.pi), (2, 1, 0.35)):
        a = avoid(
            me[0], me[1], tx, ty, obstacles, zones=zones, virtuals=virtuals, field=FIELD,
            held_id=held_id, held_side=held_side, pass_width=width, hysteresis=hysteresis,
        )  # fmt: skip
        b = avoid(
            me[0], me[1], tx, ty, chain, zones=zones, virtuals=virtuals, field=FIELD,
            held_id=held_id, held_side=held_side, pass_width=width, hysteresis=hysteresis,
        )  # fmt: skip
        assert repr(a) == repr(b)


def test_no_curve_in_time_under_a_tiny_speed_cap() -> None:
    """A curve in time holds one sample per tick: under a speed cap of 1e-6 m/s (Hypothesis
    found it) it would hold billions; the rounded path is driven instead."""
    me = RobotState(0, -2000.0, 100.0, 0.0)
    wall = tuple(RobotState(k, 0.0, y, 0.0) for k, y in enumerate((-900.0, -450.0, 0.0, 450.0)))
    world = WorldState(0, (me,), wall, None, FIELD)
    goal = Goal(2000.0, 0.0)
    fast, _ = plan(PlannerState(), me, goal, world, FIELD, Limits(3.0), IMPROVED)
    slow, dec = plan(PlannerState(), me, goal, world, FIELD, Limits(1e-6), IMPROVED)
    assert isinstance(fast, TrackState) and isinstance(fast.path, TimedPath)
    assert isinstance(slow, TrackState) and isinstance(slow.path, TrackedPath)
    assert dec.speed <= 1e-6
