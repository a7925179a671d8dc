"""Avoidance geometry (Eqs. 9-16), neighbour chains, field lines and the penalty-area rules."""

from __future__ import annotations

import math
import random

import pytest

from susano_ai.config import load_field_profile
from susano_ai.planner.avoidance import Avoidance, Obstacle, avoid, virtual_obstacles
from susano_ai.planner.dpl import dpl_frame
from susano_ai.planner.penalty import (
    OWN_NEG_ID,
    OWN_POS_ID,
    move_target_out,
    penalty_rule,
    penalty_zones,
)
from susano_ai.planner.planner import plan
from susano_ai.planner.types import Goal, Limits, PlannerState
from susano_ai.settings import PlannerSettings
from susano_ai.world import RobotState, WorldState

S = PlannerSettings()
F26 = load_field_profile("div-a-2026")
F19 = load_field_profile("div-a-2019")


def ob(x: float, y: float, i: int = 0) -> Obstacle:
    return (x, y, S.r_cr, S.e_cr, i)


def run_avoid(
    rx: float,
    ry: float,
    tx: float,
    ty: float,
    obstacles: list[Obstacle],
    field=F26,
    keeper: bool = False,
    held: tuple[int, int] = (-1, 0),
) -> Avoidance:
    zones = penalty_zones(field, keeper, Limits(), S)
    virt = virtual_obstacles(zones, S.r_cr, S.e_cr)
    return avoid(
        rx, ry, tx, ty, obstacles, zones=zones, virtuals=virt, field=field,
        held_id=held[0], held_side=held[1], pass_width=S.pass_width, hysteresis=S.side_hysteresis,
    )  # fmt: skip


def test_dpl_frame_round_trip() -> None:
    f = dpl_frame(100.0, 200.0, 1100.0, 1200.0)
    assert f.length == pytest.approx(math.hypot(1000, 1000))
    x, y = f.to_dpl(1100.0, 1200.0)
    assert (x, y) == pytest.approx((f.length, 0.0))
    assert f.to_field(*f.to_dpl(-300.0, 50.0)) == pytest.approx((-300.0, 50.0))
    # a point to the left of the robot->target direction has positive DPL y
    assert f.to_dpl(0.0, 400.0)[1] > 0


@pytest.mark.parametrize("dy", [100.0, 5.0])
def test_obstacle_above_dpl_is_passed_below_and_vice_versa(dy: float) -> None:
    up = run_avoid(0, 0, 3000, 0, [ob(1500, dy)])
    down = run_avoid(0, 0, 3000, 0, [ob(1500, -dy)])
    assert up.side == -1 and up.ttp_y < 0  # away from the centre
    assert down.side == 1 and down.ttp_y > 0
    assert up.blocker_id == 0 and not up.inside_ecr
    for a, sgn in ((up, 1), (down, -1)):
        # the TTP is the tangent point on the E_CR circle (Eq. 15 with E_CR)
        cx, cy = 1500.0, sgn * dy
        assert math.hypot(a.ttp_x - cx, a.ttp_y - cy) == pytest.approx(S.e_cr)
        dot = a.ttp_x * (a.ttp_x - cx) + a.ttp_y * (a.ttp_y - cy)
        assert dot == pytest.approx(0.0, abs=1e-6)
        # Eq. 11-14: the deviation is theta1 - |theta2| on the cheaper side
        d = math.hypot(1500, dy)
        assert abs(a.angle) == pytest.approx(math.asin(S.e_cr / d) - math.atan2(dy, 1500))


def test_obstacle_off_the_dpl_is_not_avoided() -> None:
    assert run_avoid(0, 0, 3000, 0, [ob(1500, 260)]).blocker_id == -1
    assert run_avoid(0, 0, 3000, 0, [ob(1500, 240)]).blocker_id == 0
    assert run_avoid(0, 0, 3000, 0, [ob(-300, 0)]).blocker_id == -1  # behind the robot


def test_obstacles_beyond_the_target_are_ignored() -> None:
    # circle over the target but centre past it: not checked (the robot may reach its target)
    assert run_avoid(0, 0, 3000, 0, [ob(3150, 0)]).blocker_id == -1
    assert run_avoid(0, 0, 3000, 0, [ob(3400, 100)]).blocker_id == -1


def test_inside_ecr_rule_eq16() -> None:
    a = run_avoid(0, 0, 3000, 0, [ob(200, 50)])
    assert a.inside_ecr and a.side == -1
    assert (a.ttp_x, a.ttp_y) == pytest.approx((200.0, 50.0 - S.e_cr))  # (X_R, Y_R - E_CR)
    b = run_avoid(0, 0, 3000, 0, [ob(200, -50)])
    assert b.inside_ecr and b.side == 1
    assert (b.ttp_x, b.ttp_y) == pytest.approx((200.0, -50.0 + S.e_cr))


def test_neighbour_chain_closes_a_side() -> None:
    # blocker just below the DPL: alone, the robot passes above it (left)
    alone = run_avoid(0, 0, 3000, 0, [ob(1500, -50, 0), ob(1500, 600, 1), ob(1500, 1250, 2)])
    assert alone.side == 1 and alone.members == (0,)
    # the same with neighbours under 500 mm apart above it: the chain closes the left side
    wall = run_avoid(0, 0, 3000, 0, [ob(1500, -50, 0), ob(1500, 400, 1), ob(1500, 850, 2)])
    assert wall.side == -1
    assert sorted(wall.members) == [0, 1, 2]


def test_group_is_passed_round_its_widest_member() -> None:
    a = run_avoid(0, 0, 3000, 0, [ob(1500, 50, 0), ob(1500, -400, 1), ob(1500, -850, 2)])
    assert a.side == 1  # round the top: the wall reaches far down
    b = run_avoid(0, 0, 3000, 0, [ob(1500, -50, 0), ob(1500, 400, 1), ob(1500, -450, 2)])
    # both sides have neighbours: it goes round the cheaper end, clear of every member
    for x, y in ((1500, -50), (1500, 400), (1500, -450)):
        assert math.hypot(b.ttp_x - x, b.ttp_y - y) >= S.e_cr - 1e-6


def test_touch_line_closes_the_side_toward_it() -> None:
    # obstacle just below the DPL that runs along the touch line: the cheap side is above it
    open_ = run_avoid(-2000, 4300, 1500, 4350, [ob(0, 4150)])
    assert open_.side == 1
    closed = run_avoid(-2000, 4300, 1500, 4350, [ob(0, 4250)])  # E_CR crosses y = 4500
    assert closed.side == -1
    assert "field line" in closed.note


def test_both_sides_closed_waits() -> None:
    # a chain from touch line to touch line across a Division B field
    fb = load_field_profile("div-b-2026")
    wall = [ob(0, y, i) for i, y in enumerate(range(-2850, 2851, 475))]
    a = run_avoid(-2000, 0, 2000, 0, wall, field=fb)
    assert a.waiting and a.side == 0 and "both sides closed" in a.note


def test_hysteresis_keeps_the_held_side() -> None:
    a = run_avoid(0, 0, 3000, 0, [ob(1500, 20, 5)])
    assert a.side == -1
    held = run_avoid(0, 0, 3000, 0, [ob(1500, 20, 5)], held=(5, 1))
    assert held.side == 1  # the other side is only slightly cheaper: keep it
    far = run_avoid(0, 0, 3000, 0, [ob(600, 200, 5)], held=(5, 1))
    assert far.side == -1  # much cheaper below: switch


def test_penalty_rules_both_side_lines_and_one_side_line() -> None:
    zones = penalty_zones(F19, False, Limits(), S)
    own = zones[0]
    assert (own.pos_x, own.pos_y) == (-4900.0, 1100.0)  # 100 mm inside the front corners
    assert (own.neg_x, own.neg_y) == (-4900.0, -1100.0)
    # Fig. 13: both side lines crossed -> the virtual obstacle nearer the robot (-P)
    rule = penalty_rule(-5800, -1500, -5800, 1500, own)
    assert rule is not None and rule[1] == -1
    assert penalty_rule(-5800, 1500, -5800, -1500, own) == (pytest.approx(200 / 3000), 1)
    # front line and the +side line -> +P
    rule = penalty_rule(-4000, -300, -5700, 1600, own)
    assert rule is not None and rule[1] == 1
    # clear of the area: no rule
    assert penalty_rule(-4000, -1500, -4000, 1500, own) is None
    a = run_avoid(-5800, -1500, -5800, 1500, [], field=F19)
    assert a.blocker_id == OWN_NEG_ID and a.side == -1
    b = run_avoid(-4000, -300, -5700, 1600, [], field=F19)
    assert b.blocker_id == OWN_POS_ID
    # the keeper may cross its own area
    assert run_avoid(-5800, -1500, -5800, 1500, [], field=F19, keeper=True).blocker_id == -1


def test_opponent_area_is_avoided_too() -> None:
    a = run_avoid(5800, -1500, 5800, 1500, [], field=F19, keeper=True)
    assert a.blocker_id in (-4, -5)


def test_target_inside_an_area_moves_to_its_edge() -> None:
    zones = penalty_zones(F19, False, Limits(), S)
    assert move_target_out(-5500, 0, zones) == (-4699.0, 0.0)  # front line + margin + 1 mm
    assert move_target_out(-5800, 1150, zones) == (-5800.0, 1301.0)  # nearer the side line
    assert move_target_out(5500, 0, zones) == (4699.0, 0.0)  # opponent area
    keeper_zones = penalty_zones(F19, True, Limits(), S)
    assert move_target_out(-5500, 0, keeper_zones) == (-5500, 0)


def _world(robot: RobotState, opponents: tuple[RobotState, ...], field=F26) -> WorldState:
    return WorldState(0, (robot,), opponents, None, field)


def test_plan_moves_target_out_of_area_unless_keeper() -> None:
    robot = RobotState(0, -3000, 0, 0.0)
    _, d = plan(PlannerState(), robot, Goal(-5500, 0), _world(robot, (), F19), F19, Limits(), S)
    assert (d.target_x, d.target_y) == (-4699.0, 0.0)
    _, k = plan(
        PlannerState(), robot, Goal(-5500, 0, keeper=True), _world(robot, (), F19), F19,
        Limits(), S,
    )  # fmt: skip
    assert (k.target_x, k.target_y) == (-5500.0, 0.0)


def test_own_robots_are_obstacles() -> None:
    me = RobotState(1, 0, 0, 0.0)
    mate = RobotState(2, 1500, 30, 0.0)
    world = WorldState(0, (me, mate), (), None, F26)
    _, d = plan(PlannerState(), me, Goal(3000, 0), world, F26, Limits(), S)
    assert d.blocker_id == 102 and d.side == -1


def test_no_side_flip_with_an_obstacle_dead_on_the_dpl_and_noise() -> None:
    rng = random.Random(7)
    state = PlannerState()
    sides = []
    for _ in range(600):
        robot = RobotState(0, rng.gauss(0, 2), rng.gauss(0, 2), rng.gauss(0, 0.01))
        obst = RobotState(3, 1500 + rng.gauss(0, 2), rng.gauss(0, 2), 0.0)
        state, d = plan(state, robot, Goal(3000, 0), _world(robot, (obst,)), F26, Limits(), S)
        sides.append(d.side)
    assert set(sides) in ({1}, {-1})
