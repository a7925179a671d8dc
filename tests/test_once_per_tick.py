"""What issue 15 made once per tick gives bit for bit what the per-robot forms gave: the obstacle
rows reused for every robot of a world, the penalty zones and the field box reused for every robot
of a field, and the escape test of ``legal_goal`` without building shrunk shapes. The oracles
are the code as it was (606c757). Compared by ``repr``, so -0.0 and NaN count too."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_field_profile
from susano_ai.field import FieldGeometry
from susano_ai.planner.penalty import (
    OPP_NEG_ID,
    OPP_POS_ID,
    OWN_NEG_ID,
    OWN_POS_ID,
    PenaltyZone,
    penalty_zones,
)
from susano_ai.planner.planner import Approach, obstacles_for
from susano_ai.planner.steps import BALL_ID, KEEP_OUT_ID, OWN_ID_OFFSET
from susano_ai.planner.types import Limits
from susano_ai.settings import PlannerSettings
from susano_ai.tick.constraints import (
    Box,
    Capsule,
    Disc,
    KeepOut,
    _inside_out,
    _inside_shrunk,
    field_box,
)
from susano_ai.world import BallState, RobotState, WorldState

S = PlannerSettings()
F26 = load_field_profile("div-a-2026")
F19 = load_field_profile("div-a-2019")

Obstacle = tuple[float, float, float, float, int]


def reference_obstacles(
    robot_id: int,
    world: WorldState,
    limits: Limits,
    settings: PlannerSettings,
    approach: Approach | None = None,
) -> list[Obstacle]:
    """``obstacles_for`` as it was: every robot read again for every robot planned."""
    r = settings.r_cr
    e = settings.e_cr
    out: list[Obstacle] = []
    if approach is not None:
        ax, ay, ux, uy, speed, horizon_s = approach
        sux = ux * speed * 1e-3
        suy = uy * speed * 1e-3
        horizon = horizon_s * 1e3
        vmin2 = settings.predict_min_speed**2
    for robots, offset in ((world.opponents, 0), (world.own, OWN_ID_OFFSET)):
        for o in robots:
            x = o.x
            y = o.y
            if (offset and o.id == robot_id) or not (math.isfinite(x) and math.isfinite(y)):
                continue
            if approach is not None:
                vx = o.vx
                vy = o.vy
                if vx * vx + vy * vy > vmin2:
                    wx = vx - sux
                    wy = vy - suy
                    w2 = wx * wx + wy * wy
                    if 1e-12 < w2 < math.inf:
                        t = ((ax - x) * wx + (ay - y) * wy) / w2
                        if t > 0.0:
                            if t > horizon:
                                t = horizon
                            x += vx * t
                            y += vy * t
            out.append((x, y, r, e, offset + o.id))
    ball = world.ball
    if (
        limits.avoid_ball_mm > 0.0
        and ball is not None
        and math.isfinite(ball.x)
        and math.isfinite(ball.y)
    ):
        br = limits.avoid_ball_mm + world.field.robot_radius
        out.append((ball.x, ball.y, br, br + (e - r), BALL_ID))
    for k, (x, y, kr) in enumerate(limits.keep_out):
        out.append((x, y, kr, kr + (e - r), KEEP_OUT_ID - k))
    return out


def reference_zones(
    field: FieldGeometry, keeper: bool, limits: Limits, settings: PlannerSettings
) -> tuple[PenaltyZone, ...]:
    inset = settings.virtual_obstacle_inset
    hl = field.length / 2.0
    h = field.penalty_width / 2.0
    depth = field.penalty_depth
    m = max(settings.penalty_margin, limits.avoid_opponent_area_mm)
    front = hl - depth
    opp = PenaltyZone(
        front - m, hl + m, -h - m, h + m, front - m, False,
        front + inset, h - inset, OPP_POS_ID, front + inset, -h + inset, OPP_NEG_ID,
    )  # fmt: skip
    if keeper:
        return (opp,)
    m = settings.penalty_margin
    own = PenaltyZone(
        -hl - m, -front + m, -h - m, h + m, -front + m, True,
        -front - inset, h - inset, OWN_POS_ID, -front - inset, -h + inset, OWN_NEG_ID,
    )  # fmt: skip
    return (own, opp)


def reference_shrunk(s: KeepOut, d: float) -> KeepOut:
    if d <= 0.0:
        return s
    if isinstance(s, Disc):
        return Disc(s.name, s.x, s.y, s.r - d)
    if isinstance(s, Capsule):
        return Capsule(s.name, s.ax, s.ay, s.bx, s.by, s.r - d)
    return Box(s.name, s.x_min + d, s.x_max - d, s.y_min + d, s.y_max - d)


special = st.sampled_from([0.0, -0.0, math.nan, math.inf, -math.inf, 1e305])
coord = st.one_of(st.floats(-7000, 7000), special)
speed = st.one_of(st.floats(-6.0, 6.0), special)
robot_ids = st.integers(0, 15)


@st.composite
def worlds(draw: st.DrawFn) -> WorldState:
    def team() -> tuple[RobotState, ...]:
        ids = draw(st.lists(robot_ids, max_size=11, unique=True))
        return tuple(
            RobotState(i, draw(coord), draw(coord), 0.0, draw(speed), draw(speed)) for i in ids
        )

    ball = draw(st.none() | st.builds(BallState, coord, coord))
    return WorldState(0, team(), team(), ball, draw(st.sampled_from([F26, F19])))


limits = st.builds(
    Limits,
    speed_cap=st.just(3.0),
    avoid_ball_mm=st.sampled_from([0.0, 500.0]),
    avoid_opponent_area_mm=st.sampled_from([0.0, -0.0, 310.0, math.nan]),
    keep_out=st.lists(st.tuples(coord, coord, st.floats(0, 900)), max_size=3).map(tuple),
)
approaches = st.none() | st.builds(
    Approach, coord, coord, st.floats(-1, 1), st.floats(-1, 1), st.floats(0, 4000), st.floats(0, 2)
)


@settings(max_examples=150, deadline=None)
@given(worlds(), limits, st.lists(st.tuples(robot_ids, approaches), min_size=1, max_size=6))
def test_obstacles_once_per_world_are_the_per_robot_ones(
    world: WorldState, lim: Limits, calls: list[tuple[int, Approach | None]]
) -> None:
    for settings_ in (S, PlannerSettings(predict_min_speed=0.0, r_cr=150.0)):
        for rid, approach in calls:  # one world, many robots: the rows are reused
            got = obstacles_for(rid, world, lim, settings_, approach)
            want = reference_obstacles(rid, world, lim, settings_, approach)
            assert repr(got) == repr(want)


@settings(max_examples=60, deadline=None)
@given(limits, st.booleans(), st.sampled_from([F26, F19]))
def test_penalty_zones_once_per_field_are_the_per_robot_ones(
    lim: Limits, keeper: bool, field: FieldGeometry
) -> None:
    for settings_ in (S, PlannerSettings(penalty_margin=0.0, virtual_obstacle_inset=50.0)):
        for k in (keeper, not keeper, keeper):
            got = penalty_zones(field, k, lim, settings_)
            assert repr(got) == repr(reference_zones(field, k, lim, settings_))


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(["disc", "capsule", "box"]),
    st.lists(coord, min_size=4, max_size=4),
    st.floats(0, 1000) | special,
    st.floats(-50, 50) | special,
    coord,
    coord,
)
def test_the_escape_test_is_the_shrunk_shapes(
    kind: str, c: list[float], r: float, d: float, x: float, y: float
) -> None:
    shape: KeepOut
    if kind == "disc":
        shape = Disc("d", c[0], c[1], r)
    elif kind == "capsule":
        shape = Capsule("c", c[0], c[1], c[2], c[3], r)
    else:
        shape = Box("b", min(c[0], c[1]), max(c[0], c[1]), min(c[2], c[3]), max(c[2], c[3]))
    assert _inside_shrunk(shape, d, x, y) == _inside_out(reference_shrunk(shape, d), x, y)


def test_the_field_box_follows_the_field_and_the_inset() -> None:
    def plain(field: FieldGeometry, inset: float | None) -> Box:
        r = field.robot_radius if inset is None else inset
        return Box(
            "field", -field.half_length + r, field.half_length - r,
            -field.half_width + r, field.half_width - r,
        )  # fmt: skip

    for field, inset in [
        (F26, None), (F26, None), (F26, 0.0), (F26, -0.0), (F19, -0.0), (F19, None),
        (F19, 45.0), (F26, math.nan), (F26, None),
    ]:  # fmt: skip
        assert repr(field_box(field, inset)) == repr(plain(field, inset))
