"""The improved planner (``planner.mode = "improved"``, issue 14): the mode switch leaves the
paper's mode untouched, the improved mode is deterministic, passes the moving scenarios without
contact or crash, predicts teammates with their planned velocities, caps the closing speed by
the crash rule, drives a standing scene on a planned path (track.py) within 15 % of the bound,
and passes teammates by the traffic rule without switching sides."""

from __future__ import annotations

import dataclasses
import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.bench.harness import SimParams, simulate
from susano_ai.config import load_config, load_field_profile
from susano_ai.datagram import Datagram
from susano_ai.planner.improved import crash_cap, planned_velocity, swept_obstacles
from susano_ai.planner.planner import plan
from susano_ai.planner.route import route_length, route_points
from susano_ai.planner.track import (
    TimedPath,
    TrackedPath,
    TrackState,
    bezier,
    bezier_path,
    curvatures,
    friction_profile,
    nearest,
    rounded_path,
    timed_samples,
)
from susano_ai.planner.types import Goal, Limits, PlannerState
from susano_ai.scenario import find_scenario
from susano_ai.settings import PlannerSettings
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.setup import RobotStart, SimSetup
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.units import ms_to_ns, s_to_ns
from susano_ai.world import RobotState, WorldState

PAPER = PlannerSettings()
IMPROVED = dataclasses.replace(PAPER, mode="improved")
FIELD = load_field_profile("div-a-2026")


def _segment_distance(
    p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]
) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    u = max(min(((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy), 1.0), 0.0)
    return math.hypot(a[0] + u * dx - p[0], a[1] + u * dy - p[1])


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


def test_a_standing_scene_is_driven_on_a_planned_path_within_the_bound() -> None:
    res = simulate(find_scenario("crowd-eleven"), IMPROVED, SimParams(seed=1), keep_trace=False)
    assert res.reached and res.contacts == 0 and res.min_gap_mm >= 100.0, res.min_gap_mm
    assert "path" in res.notes
    assert res.ratio <= 1.15, res.ratio


def test_the_path_holds_while_the_scene_stands_and_is_dropped_when_a_robot_moves() -> None:
    me = RobotState(0, -2000.0, 0.0, 0.0)
    goal = Goal(2000.0, 0.0)
    standing = _world((me,), (RobotState(3, 0.0, 50.0, 0.0),))
    state, dec = plan(PlannerState(), me, goal, standing, FIELD, Limits(), IMPROVED)
    assert dec.note == "path" and isinstance(state, TrackState) and state.path is not None
    again, _ = plan(state, me, goal, standing, FIELD, Limits(), IMPROVED)
    assert isinstance(again, TrackState) and again.path is state.path  # not planned again
    moving = _world((me,), (RobotState(3, 0.0, 50.0, 0.0, 0.0, 1.0),))
    after, dec3 = plan(state, me, goal, moving, FIELD, Limits(), IMPROVED)
    assert dec3.note != "path" and not isinstance(after, TrackState)
    # a goal that jitters by a few mm keeps the path; one that moves further plans again
    nudged, _ = plan(state, me, Goal(2005.0, 3.0), standing, FIELD, Limits(), IMPROVED)
    assert isinstance(nudged, TrackState) and nudged.path is state.path
    moved, _ = plan(state, me, Goal(2000.0, 300.0), standing, FIELD, Limits(), IMPROVED)
    assert isinstance(moved, TrackState) and moved.path is not state.path
    # the paper's mode never plans a path
    paper_state, paper_dec = plan(PlannerState(), me, goal, standing, FIELD, Limits(), PAPER)
    assert paper_dec.note != "path" and not isinstance(paper_state, TrackState)


@settings(max_examples=40, deadline=None)
@given(
    oy=st.floats(-250.0, 250.0),
    tx=st.floats(1000.0, 3000.0),
    ty=st.floats(-1500.0, 1500.0),
)
def test_a_rounded_path_keeps_out_of_the_circles_and_brakes_to_rest(
    oy: float, tx: float, ty: float
) -> None:
    circles = [(0.0, oy, 290.0)]
    points = [(-2000.0, 0.0), (0.0, oy + 350.0), (tx, ty)]
    xs, ys, s, v = rounded_path(points, circles, 2.4, 2.7, 3.0)
    # the corner is rounded inside its room: never closer than the circle, or than the
    # straight legs themselves come
    legs = min(_segment_distance((0.0, oy), a, b) for a, b in itertools.pairwise(points))
    for x, y in zip(xs, ys, strict=True):
        assert math.hypot(x, y - oy) >= min(290.0, legs) - 1.0  # path_is_clear: 1 mm
    assert v[-1] == 0.0 and all(0.0 <= u <= 3.0 for u in v)
    for k in range(len(v) - 1):  # never faster than braking at 2.7 m/s^2 allows
        assert v[k] ** 2 <= v[k + 1] ** 2 + 2e-3 * 2.7 * (s[k + 1] - s[k]) + 1e-9
    assert s == sorted(s) and s[-1] >= math.dist(points[0], points[-1]) - 1e-6


def _nearest_everywhere(
    path: TrackedPath, x: float, y: float, start: int
) -> tuple[int, float, float]:
    """``nearest`` as it was: every segment of the window, no block skipped."""
    xs, ys, s = path.xs, path.ys, path.s
    best, best_d2 = (start, s[start], math.inf), math.inf
    for k in range(start, min(start + 30, len(xs) - 1)):
        ax, ay, bx, by = xs[k], ys[k], xs[k + 1] - xs[k], ys[k + 1] - ys[k]
        l2 = bx * bx + by * by
        u = 0.0 if l2 < 1e-9 else max(min(((x - ax) * bx + (y - ay) * by) / l2, 1.0), 0.0)
        d2 = (ax + u * bx - x) ** 2 + (ay + u * by - y) ** 2
        if d2 < best_d2:
            length = math.sqrt(l2)
            cross = (bx * (y - ay) - by * (x - ax)) / length if length > 1e-9 else 0.0
            best, best_d2 = (k, s[k] + u * length, cross), d2
    return best


@settings(max_examples=60, deadline=None)
@given(
    oy=st.floats(-250.0, 250.0),
    ty=st.floats(-1500.0, 1500.0),
    px=st.floats(-2200.0, 2200.0),
    py=st.floats(-1500.0, 1500.0),
    start=st.integers(0, 60),
)
def test_nearest_skips_blocks_without_changing_its_answer(
    oy: float, ty: float, px: float, py: float, start: int
) -> None:
    points = [(-2000.0, 0.0), (0.0, oy + 350.0), (1500.0, ty), (2000.0, 0.0)]
    xs, ys, s, v = rounded_path(points, [(0.0, oy, 290.0)], 2.4, 2.7, 3.0)
    path = TrackedPath(tuple(xs), tuple(ys), tuple(s), tuple(v), 2000.0, 0.0, ())
    start = min(start, len(xs) - 2)
    assert nearest(path, px, py, start) == _nearest_everywhere(path, px, py, start)


def test_a_target_inside_a_circle_is_reached_round_it_on_a_path() -> None:
    res = simulate(
        find_scenario("target-inside-collision-circle"),
        IMPROVED,
        SimParams(seed=0),
        keep_trace=False,
    )
    assert res.reached and res.contacts == 0 and "path" in res.notes
    assert res.min_gap_mm >= 44.0 - 10.0 - 1.0  # the target's own distance, less 10 mm
    assert res.ratio <= 1.15, res.ratio


@pytest.mark.parametrize("name", ["dense-wall-of-five", "target-inside-collision-circle"])
def test_a_bend_round_a_standing_scene_is_driven_in_time_within_the_bar(name: str) -> None:
    scn = find_scenario(name)
    for seed in (0, 7):
        res = simulate(scn, IMPROVED, SimParams(seed=seed), keep_trace=False)
        assert res.reached and res.contacts == 0 and res.crashes == 0
        assert res.ratio <= 1.15, (seed, res.ratio)
        imposed = min(
            math.dist(o.pos, p) - 180.0 - 10.0 for o in scn.obstacles for p in (scn.robot.target,)
        )
        assert res.min_gap_mm >= min(100.0, imposed), res.min_gap_mm
    start, target = scn.robot.start, scn.robot.target
    me = RobotState(0, start[0], start[1], 0.0)
    world = _world((me,), tuple(RobotState(k, *o.pos, 0.0) for k, o in enumerate(scn.obstacles)))
    state, dec = plan(PlannerState(), me, Goal(*target), world, FIELD, Limits(), IMPROVED)
    assert dec.note == "path" and isinstance(state, TrackState)
    assert isinstance(state.path, TimedPath)


def test_no_curve_in_time_past_a_teammate_that_may_start_moving() -> None:
    me = RobotState(0, -2000.0, 100.0, 0.0)
    wall = tuple(RobotState(k, 0.0, y, 0.0) for k, y in enumerate((-900.0, -450.0, 0.0, 450.0)))
    goal = Goal(2000.0, 0.0)
    alone, _ = plan(PlannerState(), me, goal, _world((me,), wall), FIELD, Limits(), IMPROVED)
    assert isinstance(alone, TrackState) and isinstance(alone.path, TimedPath)
    mate = RobotState(1, 0.0, 900.0, 0.0)  # the wall's top end is a teammate
    with_mate, dec = plan(
        PlannerState(), me, goal, _world((me, mate), wall), FIELD, Limits(), IMPROVED
    )
    assert dec.note == "path" and isinstance(with_mate, TrackState)
    assert isinstance(with_mate.path, TrackedPath)


@settings(max_examples=40, deadline=None)
@given(
    vx=st.one_of(st.floats(-0.4, 0.4), st.just(math.nan)),
    cap=st.floats(0.0, 3.0),
    ticks=st.integers(0, 300),
    dx=st.floats(-150.0, 150.0),
)
def test_a_curve_in_time_keeps_the_rule_cap_and_stays_finite(
    vx: float, cap: float, ticks: int, dx: float
) -> None:
    me = RobotState(0, -2000.0, 100.0, 0.0, vx, 0.0)
    wall = tuple(RobotState(k, 0.0, y, 0.0) for k, y in enumerate((-900.0, -450.0, 0.0, 450.0)))
    goal = Goal(2000.0, 0.0)
    state, dec = plan(PlannerState(), me, goal, _world((me,), wall), FIELD, Limits(cap), IMPROVED)
    assert 0.0 <= dec.speed <= cap + 1e-12 and math.isfinite(dec.command.forward)
    # later, anywhere near where it started (on the curve or off it, early or late)
    later = RobotState(0, -2000.0 + dx, 100.0, 0.0, vx, 0.0)
    world = WorldState(s_to_ns(0.016 * ticks), (later,), wall, None, FIELD)
    new, dec2 = plan(state, later, goal, world, FIELD, Limits(cap), IMPROVED)
    assert 0.0 <= dec2.speed <= cap + 1e-12
    assert all(math.isfinite(v) for v in (dec2.command.forward, dec2.command.left, new.speed))


@settings(max_examples=40, deadline=None)
@given(
    cx=st.floats(-1500.0, 1500.0),
    cy=st.floats(-1500.0, 1500.0),
    dx=st.floats(-1500.0, 1500.0),
    dy=st.floats(-1500.0, 1500.0),
    v0=st.floats(0.0, 0.5),
)
def test_the_friction_profile_keeps_the_acceleration_within_the_circle(
    cx: float, cy: float, dx: float, dy: float, v0: float
) -> None:
    ctrl = ((-2000.0, 0.0), (cx, cy), (dx, dy), (2000.0, 0.0))
    xs, ys = bezier(ctrl, 240)
    curv = curvatures(xs, ys)
    s, v, total = friction_profile(xs, ys, curv, 2.9, 3.0, v0)
    assert v[0] <= v0 + 1e-12 and v[-1] == 0.0 and all(0.0 <= u <= 3.0 for u in v)
    assert math.isfinite(total) and total > 0.0
    for k in range(len(v) - 1):
        ds = (s[k + 1] - s[k]) * 1e-3
        assert abs(v[k + 1] ** 2 - v[k] ** 2) <= 2.0 * 2.9 * ds + 1e-9  # along the path
    for u, c in zip(v, curv, strict=True):
        assert u * u * c * 1e3 <= 2.9 + 1e-9  # across it
    # in time: from the start to the end, no step longer than the top speed allows
    px, py = timed_samples(xs, ys, s, v, 0.016)
    assert (px[0], py[0]) == (xs[0], ys[0]) and (px[-1], py[-1]) == (xs[-1], ys[-1])
    assert all(
        math.dist(a, b) <= 3.0 * 16.0 + 1e-6
        for a, b in itertools.pairwise(zip(px, py, strict=True))
    )
    assert (len(px) - 1) * 0.016 >= total - 0.016 - 1e-9


@settings(max_examples=25, deadline=None)
@given(oy=st.floats(-400.0, 400.0), gap=st.floats(350.0, 700.0), ty=st.floats(-800.0, 800.0))
def test_a_searched_curve_keeps_out_of_every_circle(oy: float, gap: float, ty: float) -> None:
    circles = [(0.0, oy + k * gap, 290.0) for k in (-1, 0, 1)]
    bounds = (-6000.0, 6000.0, -4500.0, 4500.0)
    corners = [(0.0, oy + gap + 400.0)]
    out = bezier_path((-2000.0, 0.0), (2000.0, ty), corners, circles, bounds, (), 2.9, 3.0, (0, 0))
    if out is None:
        return  # nothing clear found: the rounded path drives
    total, xs, ys, ctrl, v0 = out
    assert math.isfinite(total) and v0 == 0.0
    assert (xs[0], ys[0]) == ctrl[0] == (-2000.0, 0.0) and (xs[-1], ys[-1]) == (2000.0, ty)
    for x, y in zip(xs, ys, strict=True):
        for ox, oy2, r in circles:
            assert math.hypot(x - ox, y - oy2) >= r - 1e-6


def test_the_look_ahead_measures_the_whole_way_round() -> None:
    wall = [(0.0, y, 290.0, 315.0, k) for k, y in enumerate((-450.0, 0.0, 450.0, 900.0))]
    straight = route_length(-2000.0, 0.0, 2000.0, 0.0, [], [], [], FIELD, 580.0)
    assert straight == pytest.approx(4000.0)
    around = route_length(-2000.0, 0.0, 2000.0, 0.0, wall, [], [], FIELD, 580.0)
    assert around > 4000.0
    corners = route_points(-2000.0, 0.0, 2000.0, 0.0, wall, [], [], FIELD, 580.0)
    assert corners[-1] == (2000.0, 0.0) and len(corners) >= 2
    length = math.dist((-2000.0, 0.0), corners[0]) + sum(
        math.dist(a, b) for a, b in itertools.pairwise(corners)
    )
    assert length == pytest.approx(around)


def test_teammates_keep_to_one_side_and_never_switch() -> None:
    for name in ("own-circle-eight", "own-reform-eleven", "symmetric-tie"):
        res = simulate(find_scenario(name), IMPROVED, SimParams(seed=2), keep_trace=False)
        assert res.reached and res.contacts == 0, name
        assert res.team_side_switches == 0, name
        assert res.min_gap_mm >= 50.0, (name, res.min_gap_mm)


def _tick_run(mode: str, seconds: float) -> list[TickOutput]:
    """The simulator and the real tick core back to back (as tests/test_play_skills.py), two own
    robots going to their formation spots, in ``mode``."""
    cfg = load_config(["sim"], [f'planner.mode="{mode}"'])
    setup = SimSetup(own=(RobotStart(1, -1000.0, 0.0, 0.0), RobotStart(2, 1000.0, 0.0, math.pi)))
    sim = SimulatorCore(cfg, setup)
    tick = TickCore(cfg)
    period = ms_to_ns(cfg.tick.period_ms)
    outs = []
    for k in range(round(s_to_ns(seconds) / period)):
        t = k * period
        sim.run_until(t)
        vision = [Datagram(t, p, "") for p in sim.due_packets(t)]
        out = tick.step(k, t, TickInputs(vision=vision, referee=[]))
        outs.append(out)
        for frame in out.frames:
            sim.receive_radio(frame)
    return outs


def test_the_tick_plans_every_robot_in_the_improved_mode_and_repeats_itself() -> None:
    a = _tick_run("improved", 2.0)
    b = _tick_run("improved", 2.0)
    assert [o.commands for o in a] == [o.commands for o in b]  # deterministic
    planned = [d for o in a for d in o.decisions]
    assert {d.robot_id for d in planned} == {1, 2}
    assert all(o.counts.get("planner_errors", 0) == 0 for o in a)
    assert any(d.speed > 0.5 for d in planned)
