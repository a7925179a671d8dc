"""What issue 15 made cheaper in the game layer gives bit for bit what it gave before: the goal
mouth's open lines and the pass leads with the opponents as the first axis, the best shot of one
source without numpy's row reductions, the supporter grid's scorers that keep what depends on the
spots only, and the supporter spots' choice with the grid's spread precomputed. The oracles are
the code as it was (4af65bf). Issue 13: the spots' choice in one loop (plain Python for non-finite
scores too), the attacker's choice that finds the open angle only when range and lead allow a
shot, and the times to the ball (oracles: a3c7b92). Compared by ``repr`` (or the arrays' bytes),
so -0.0 counts too."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.config import load_field_profile
from susano_ai.field import FieldGeometry
from susano_ai.settings import PlaySettings
from susano_ai.tick.game import GameState
from susano_ai.tick.play import evaluate, roles, skills
from susano_ai.tick.play.evaluate import goal_targets
from susano_ai.tick.play.geometry import T_GRID, kick_speed_for, rolled_mm
from susano_ai.tick.play.plays import SCORE_EVERY, SHOT_AVERAGE, SPREAD_MM, Choice, GameLayer
from susano_ai.tick.play.roles import SUPPORTER
from susano_ai.tick.play.skills import Ctx
from susano_ai.world import BallState, RobotState, WorldState

F26 = load_field_profile("div-a-2026")
F19 = load_field_profile("div-a-2019")
S = PlaySettings()

# -- the oracles: evaluate.py as it was ---------------------------------------------------------


def ref_open_mask(
    sx: np.ndarray, sy: np.ndarray, tx: float, ty: np.ndarray, opp: np.ndarray, clear: float
) -> np.ndarray:
    if opp.shape[0] == 0:
        return np.ones((sx.shape[0], ty.shape[0]), dtype=bool)
    dx = tx - sx[:, None]
    dy = ty[None, :] - sy[:, None]
    ll = dx * dx + dy * dy + 1e-9
    ox = opp[:, 0][None, None, :] - sx[:, None, None]
    oy = opp[:, 1][None, None, :] - sy[:, None, None]
    s = np.clip((ox * dx[..., None] + oy * dy[..., None]) / ll[..., None], 0.0, 1.0)
    ex = ox - s * dx[..., None]
    ey = oy - s * dy[..., None]
    d2 = ex * ex + ey * ey
    return np.asarray(np.all(d2 > clear * clear, axis=2))


def ref_widest_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = np.cumsum(mask, axis=1)
    reset = np.maximum.accumulate(np.where(mask, 0, c), axis=1)
    run = c - reset
    end = np.argmax(run, axis=1)
    length = run[np.arange(mask.shape[0]), end]
    return end - length + 1, length


def ref_run_angles(
    sx: np.ndarray, sy: np.ndarray, gx: float, ty: np.ndarray, start: np.ndarray, length: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    lo = ty[np.clip(start, 0, len(ty) - 1)]
    hi = ty[np.clip(start + length - 1, 0, len(ty) - 1)]
    a_lo = np.arctan2(lo - sy, gx - sx)
    a_hi = np.arctan2(hi - sy, gx - sx)
    step = (ty[1] - ty[0]) / np.maximum(np.hypot(gx - sx, 0.0), 1.0)
    angle = np.where(length > 0, np.abs(a_hi - a_lo) + step, 0.0)
    return angle, (lo + hi) / 2.0


def ref_shot_angles(
    sx: np.ndarray, sy: np.ndarray, opp: np.ndarray, field: FieldGeometry
) -> tuple[np.ndarray, np.ndarray]:
    gx, ty = goal_targets(field)
    clear = field.robot_radius + field.ball_radius + evaluate.OPEN_MARGIN_MM
    start, length = ref_widest_runs(ref_open_mask(sx, sy, gx, ty, opp, clear))
    return ref_run_angles(sx, sy, gx, ty, start, length)


def ref_best_shot(
    bx: float, by: float, opp: np.ndarray, field: FieldGeometry
) -> tuple[float, float, float]:
    gx, ty = goal_targets(field)
    clear = field.robot_radius + field.ball_radius + evaluate.OPEN_MARGIN_MM
    sx, sy = np.array([bx]), np.array([by])
    start, length = ref_widest_runs(ref_open_mask(sx, sy, gx, ty, opp, clear))
    angle, mid = ref_run_angles(sx, sy, gx, ty, start, length)
    n = int(length[0])
    if n == 0:
        return gx, float(mid[0]), 0.0
    run = ty[int(start[0]) : int(start[0]) + n]
    ahead = opp[opp[:, 0] > bx - 100.0] if opp.shape[0] else opp
    if ahead.shape[0] == 0:
        return gx, float(mid[0]), float(angle[0])
    a_t = np.arctan2(run - by, gx - bx)
    d_o = np.maximum(np.hypot(ahead[:, 0] - bx, ahead[:, 1] - by), clear)
    a_o = np.arctan2(ahead[:, 1] - by, ahead[:, 0] - bx)
    r_o = np.arcsin(np.minimum(clear / d_o, 1.0))
    margin = (np.abs(a_t[:, None] - a_o[None, :]) - r_o[None, :]).min(axis=1)
    return gx, float(run[int(np.argmax(margin))]), float(angle[0])


def ref_pass_margin(
    bx: float,
    by: float,
    px: np.ndarray,
    py: np.ndarray,
    opp: np.ndarray,
    ball_speed: float,
    robot_speed: float,
    reach_mm: float,
) -> np.ndarray:
    if opp.shape[0] == 0:
        return np.full(px.shape, np.inf)
    f = evaluate.LINE_SHARES
    lx = bx + (px[:, None] - bx) * f[None, :]
    ly = by + (py[:, None] - by) * f[None, :]
    t_ball = np.hypot(lx - bx, ly - by) / (ball_speed * 1e3)
    d = np.hypot(lx[..., None] - opp[:, 0], ly[..., None] - opp[:, 1]) - reach_mm
    t_opp = np.maximum(d, 0.0) / (robot_speed * 1e3) + 0.1
    lead = t_opp.min(axis=2) - t_ball
    return np.asarray(lead.min(axis=1))


def ref_shot_leads(
    bx: float,
    by: float,
    opp: np.ndarray,
    field: FieldGeometry,
    ball_speed: float,
    robot_speed: float,
) -> tuple[float, np.ndarray, np.ndarray]:
    gx, ty = goal_targets(field)
    reach = field.robot_radius + field.ball_radius
    lead = ref_pass_margin(bx, by, np.full(ty.shape, gx), ty, opp, ball_speed, robot_speed, reach)
    padded = np.concatenate((lead[:1], lead, lead[-1:]))
    robust = np.minimum(np.minimum(padded[:-2], padded[1:-1]), padded[2:])
    return gx, ty, robust


def ref_support_grid(field: FieldGeometry, own_half_only: bool) -> tuple[np.ndarray, np.ndarray]:
    hl, hw = field.half_length, field.half_width
    x_hi = -700.0 if own_half_only else hl - field.penalty_depth - 500.0
    xs = np.arange(-hl + field.penalty_depth + 800.0, x_hi + 1.0, 700.0)
    ys = np.arange(-hw + 500.0, hw - 499.0, 700.0)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return gx.ravel(), gy.ravel()


def ref_spot_scores(
    px: np.ndarray,
    py: np.ndarray,
    bx: float,
    by: float,
    opp: np.ndarray,
    field: FieldGeometry,
    robot_speed: float,
) -> np.ndarray:
    angle, _ = ref_shot_angles(px, py, opp, field)
    margin = ref_pass_margin(
        bx, by, px, py, opp, 2.5, robot_speed, field.robot_radius + field.ball_radius
    )
    safe = np.clip(margin, -0.5, 0.5)
    to_goal = np.hypot(field.half_length - px, py) / field.length
    d_ball = np.hypot(px - bx, py - by)
    fair = -np.abs(d_ball - 2500.0) / 2500.0
    return np.asarray(3.0 * angle + 1.0 * safe - 0.6 * to_goal + 0.3 * fair)


# -- the oracle of GameLayer._support_spots as it was ---------------------------------------------


@dataclass
class RefGrid:
    own_half: bool
    px: np.ndarray
    py: np.ndarray
    index: dict[tuple[float, float], int]
    scores: np.ndarray | None


@dataclass
class RefLayer:
    spots: dict[int, tuple[float, float]]
    grid: RefGrid | None
    ticks: int


def ref_support_spots(
    layer: RefLayer,
    b: BallState,
    world: WorldState,
    supporters: Sequence[RobotState],
    own_half: bool,
    s: PlaySettings,
) -> dict[int, tuple[float, float]]:
    if not supporters:
        layer.spots = {}
        return {}
    f = world.field
    grid = layer.grid
    if grid is None or grid.own_half != own_half:
        px, py = ref_support_grid(f, own_half)
        index = {(float(x), float(y)): i for i, (x, y) in enumerate(zip(px, py, strict=True))}
        grid = RefGrid(own_half, px, py, index, None)
    px, py = grid.px, grid.py
    opp = opponents(world)
    speed = s.robot_speed
    if grid.scores is None:
        grid.scores = ref_spot_scores(px, py, b.x, b.y, opp, f, speed)
    else:
        k = layer.ticks % SCORE_EVERY
        grid.scores[k::SCORE_EVERY] = ref_spot_scores(
            px[k::SCORE_EVERY], py[k::SCORE_EVERY], b.x, b.y, opp, f, speed
        )
    layer.grid = grid
    score = grid.scores - np.where(np.hypot(px - b.x, py - b.y) < 900.0, 10.0, 0.0)
    held = {r.id: layer.spots[r.id] for r in supporters if r.id in layer.spots}
    held_at = {rid: grid.index.get(spot) for rid, spot in held.items()}
    for i in held_at.values():
        if i is not None:
            score[i] += s.spot_hysteresis
    free = np.ones(px.shape, dtype=bool)
    picked: list[int] = []
    top = float(score.max()) if score.size else 0.0
    for rid in sorted(held_at):
        i = held_at[rid]
        if i is None or not free[i] or float(score[i]) < top - 3.0 * s.spot_hysteresis:
            continue
        picked.append(i)
        free &= np.hypot(px - px[i], py - py[i]) >= SPREAD_MM
    while len(picked) < len(supporters) and bool(free.any()):
        i = int(np.argmax(np.where(free, score, -np.inf)))
        picked.append(i)
        free &= np.hypot(px - px[i], py - py[i]) >= SPREAD_MM
    chosen = [(float(px[i]), float(py[i])) for i in picked]
    while len(chosen) < len(supporters):
        chosen.append((-f.half_length / 2.0, 0.0))
    pairs = []
    for r in supporters:
        for j, (x, y) in enumerate(chosen):
            d = math.hypot(r.x - x, r.y - y) - (500.0 if held.get(r.id) == (x, y) else 0.0)
            pairs.append((d, r.id, j))
    pairs.sort()
    out: dict[int, tuple[float, float]] = {}
    taken: set[int] = set()
    for _, rid, j in pairs:
        if rid in out or j in taken:
            continue
        out[rid] = chosen[j]
        taken.add(j)
    layer.spots = out
    return out


def opponents(world: WorldState) -> np.ndarray:
    if not world.opponents:
        return np.zeros((0, 2))
    return np.array([(o.x, o.y) for o in world.opponents], dtype=float)


# -- strategies ------------------------------------------------------------------------------------

# coordinates on a 50 mm lattice too (exact ties, points on the grid, zero distances), or anywhere
coord_x = st.one_of(
    st.integers(-130, 130).map(lambda k: k * 50.0),
    st.floats(-6500.0, 6500.0, allow_nan=False),
)
coord_y = st.one_of(
    st.integers(-90, 90).map(lambda k: k * 50.0),
    st.floats(-4500.0, 4500.0, allow_nan=False),
)
point = st.tuples(coord_x, coord_y)
opps = st.lists(point, min_size=0, max_size=11).map(
    lambda ps: np.array(ps, dtype=float).reshape(-1, 2)
)
fields = st.sampled_from([F26, F19])


def same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return repr(a) == repr(b)


# -- evaluate.py -----------------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(st.lists(point, min_size=1, max_size=25), opps, fields, st.floats(0.0, 300.0))
def test_open_mask_as_before(
    sources: list[tuple[float, float]], opp: np.ndarray, field: FieldGeometry, clear: float
) -> None:
    sx = np.array([p[0] for p in sources])
    sy = np.array([p[1] for p in sources])
    gx, ty = goal_targets(field)
    assert same(
        evaluate.open_mask(sx, sy, gx, ty, opp, clear), ref_open_mask(sx, sy, gx, ty, opp, clear)
    )


@settings(max_examples=300, deadline=None)
@given(point, opps, fields)
def test_best_shot_as_before(
    ball: tuple[float, float], opp: np.ndarray, field: FieldGeometry
) -> None:
    bx, by = ball
    assert same(evaluate.best_shot(bx, by, opp, field), ref_best_shot(bx, by, opp, field))


@settings(max_examples=300, deadline=None)
@given(
    point,
    st.lists(point, min_size=1, max_size=20),
    opps,
    st.floats(0.5, 8.0),
    st.floats(0.1, 6.0),
    st.floats(0.0, 200.0),
)
def test_pass_margin_and_shot_leads_as_before(
    ball: tuple[float, float],
    receivers: list[tuple[float, float]],
    opp: np.ndarray,
    ball_speed: float,
    robot_speed: float,
    reach: float,
) -> None:
    bx, by = ball
    px = np.array([p[0] for p in receivers])
    py = np.array([p[1] for p in receivers])
    new = evaluate.pass_margin(bx, by, px, py, opp, ball_speed, robot_speed, reach)
    assert same(new, ref_pass_margin(bx, by, px, py, opp, ball_speed, robot_speed, reach))
    leads = evaluate.shot_leads(bx, by, opp, F26, ball_speed, robot_speed)
    assert same(leads, ref_shot_leads(bx, by, opp, F26, ball_speed, robot_speed))


@settings(max_examples=200, deadline=None)
@given(point, opps, fields, st.booleans(), st.integers(-1, SCORE_EVERY - 1), st.floats(0.1, 6.0))
def test_spot_scorers_as_before(
    ball: tuple[float, float],
    opp: np.ndarray,
    field: FieldGeometry,
    own_half: bool,
    k: int,
    robot_speed: float,
) -> None:
    bx, by = ball
    px, py = evaluate.support_grid(field, own_half)
    rx, ry = ref_support_grid(field, own_half)
    assert same(px, rx) and same(py, ry)
    xs, ys = evaluate.support_axes(field, own_half)
    assert all(px[i] == xs[i // len(ys)] and py[i] == ys[i % len(ys)] for i in range(px.size))
    share = slice(None) if k < 0 else slice(k, None, SCORE_EVERY)
    scorer = evaluate.SpotScorer(px[share], py[share], field)
    want = ref_spot_scores(px[share], py[share], bx, by, opp, field, robot_speed)
    assert same(scorer.scores(bx, by, opp, robot_speed), want)
    assert same(scorer.scores(bx, by, opp, robot_speed), want)  # nothing kept from a call
    assert same(evaluate.spot_scores(px[share], py[share], bx, by, opp, field, robot_speed), want)


# -- GameLayer._support_spots over a few ticks ----------------------------------------------

robots = st.lists(
    st.tuples(st.integers(0, 15), point), min_size=0, max_size=9, unique_by=lambda t: t[0]
)
tick = st.tuples(point, robots, opps, st.booleans())


@settings(max_examples=150, deadline=None)
@given(st.lists(tick, min_size=1, max_size=12), fields, st.floats(0.0, 1.0))
def test_support_spots_as_before(
    ticks: list[
        tuple[tuple[float, float], list[tuple[int, tuple[float, float]]], np.ndarray, bool]
    ],
    field: FieldGeometry,
    hysteresis: float,
) -> None:
    s = PlaySettings(spot_hysteresis=hysteresis)
    layer = GameLayer(s, 1.0)
    ref = RefLayer({}, None, 0)
    for n, (ball_xy, mates, opp, own_half) in enumerate(ticks):
        ball = BallState(*ball_xy)
        own = tuple(RobotState(rid, x, y, 0.0) for rid, (x, y) in sorted(mates))
        them = tuple(RobotState(20 + i, float(x), float(y), 0.0) for i, (x, y) in enumerate(opp))
        world = WorldState(n, own, them, ball, field)
        layer._ticks = ref.ticks = n + 1
        got = layer._support_spots(Ctx(field, ball, s, 1.0), world, own, own_half)
        want = ref_support_spots(ref, ball, world, own, own_half, s)
        assert repr(got) == repr(want)
        assert repr(layer._spots) == repr(ref.spots)
        grid = layer._grid
        if ref.grid is None:
            assert grid is None
        else:
            assert grid is not None and grid.scores is not None and ref.grid.scores is not None
            assert same(grid.scores, ref.grid.scores)


def near_grid_ball(field: FieldGeometry) -> st.SearchStrategy[tuple[float, float]]:
    """A ball about 900 mm from a grid point (the edge of the ball's 900 mm disc)."""
    px, py = ref_support_grid(field, False)
    radius = st.sampled_from([899.0, 899.999999, 900.0, 900.000001, 900.5, 901.0, 905.0])
    return st.tuples(st.integers(0, px.size - 1), radius, st.floats(0.0, 2.0 * math.pi)).map(
        lambda t: (
            float(px[t[0]]) + t[1] * math.cos(t[2]),
            float(py[t[0]]) + t[1] * math.sin(t[2]),
        )
    )


@settings(max_examples=150, deadline=None)
@given(
    st.data(),
    fields,
    st.sampled_from([0.0, 0.5, 1.0]),
    robots,
    opps,
    st.floats(0.0, 1.0),
)
def test_support_spots_ties_and_the_ball_disc_as_before(
    data: st.DataObject,
    field: FieldGeometry,
    step: float,
    mates: list[tuple[int, tuple[float, float]]],
    opp: np.ndarray,
    hysteresis: float,
) -> None:
    """Grid scores with many ties (rounded to ``step``; 0: all equal) and a ball at the edge of
    its 900 mm disc around a grid point: the choice is the old one, tie for tie."""
    s = PlaySettings(spot_hysteresis=hysteresis)
    ball = BallState(*data.draw(near_grid_ball(field)))
    own = tuple(RobotState(rid, x, y, 0.0) for rid, (x, y) in sorted(mates))
    them = tuple(RobotState(20 + i, float(x), float(y), 0.0) for i, (x, y) in enumerate(opp))
    world = WorldState(0, own, them, ball, field)
    layer = GameLayer(s, 1.0)
    ref = RefLayer({}, None, 0)
    ctx = Ctx(field, ball, s, 1.0)
    for n in range(3):
        layer._ticks = ref.ticks = n + 1
        layer._support_spots(ctx, world, own, False)
        ref_support_spots(ref, ball, world, own, False, s)
        if layer._grid is None or ref.grid is None or ref.grid.scores is None:
            assert layer._grid is None and ref.grid is None
            return
        scores = ref.grid.scores
        tied = np.zeros_like(scores) if step == 0.0 else np.round(scores / step) * step
        layer._grid.scores = tied.copy()
        ref.grid.scores = tied.copy()
        layer._ticks = ref.ticks = n + 10
        got = layer._support_spots(ctx, world, own, False)
        want = ref_support_spots(ref, ball, world, own, False, s)
        assert repr(got) == repr(want)
        assert repr(layer._spots) == repr(ref.spots)


@settings(max_examples=100, deadline=None)
@given(
    fields,
    robots,
    opps,
    st.floats(0.0, 1.0),
    st.lists(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1.0]), min_size=1),
    st.integers(0, 1000),
    st.booleans(),
)
def test_support_spots_with_non_finite_scores_as_before(
    field: FieldGeometry,
    mates: list[tuple[int, tuple[float, float]]],
    opp: np.ndarray,
    hysteresis: float,
    odd: list[float],
    seed: int,
    own_half: bool,
) -> None:
    """Grid scores with NaN and infinities (the choice then follows numpy's argmax over the free
    points, picks a point that is not free when every free one is at -inf): the old choice."""
    s = PlaySettings(spot_hysteresis=hysteresis)
    ball = BallState(0.0, 0.0)
    own = tuple(RobotState(rid, x, y, 0.0) for rid, (x, y) in sorted(mates))
    them = tuple(RobotState(20 + i, float(x), float(y), 0.0) for i, (x, y) in enumerate(opp))
    world = WorldState(0, own, them, ball, field)
    layer = GameLayer(s, 1.0)
    ref = RefLayer({}, None, 0)
    ctx = Ctx(field, ball, s, 1.0)
    rng = np.random.default_rng(seed)
    with np.errstate(invalid="ignore"):  # inf - inf in the sums
        _non_finite_ticks(layer, ref, ctx, world, own, s, rng, odd, own_half)


def test_support_spots_when_every_free_point_is_at_minus_inf_as_before() -> None:
    """Nine supporters on the own half's grid whose scores are -inf but the share scored this
    tick: once that share is used up, numpy's argmax gives point 0 (free or not) again."""
    s = PlaySettings(spot_hysteresis=0.1)
    ball = BallState(0.0, 0.0)
    own = tuple(RobotState(i, 100.0 * i, 0.0, 0.0) for i in range(9))
    world = WorldState(0, own, (), ball, F26)
    layer = GameLayer(s, 1.0)
    ref = RefLayer({}, None, 0)
    with np.errstate(invalid="ignore"):
        _non_finite_ticks(layer, ref, Ctx(F26, ball, s, 1.0), world, own, s, None, [], True)


def _non_finite_ticks(
    layer: GameLayer,
    ref: RefLayer,
    ctx: Ctx,
    world: WorldState,
    own: tuple[RobotState, ...],
    s: PlaySettings,
    rng: np.random.Generator | None,
    odd: list[float],
    own_half: bool,
) -> None:
    """Three rounds: a tick, then the grid's scores made odd (``odd`` at random points; round 2:
    all -inf but one; ``rng`` None: all -inf), then a tick without held spots (round 1: held)."""
    ball = ctx.ball
    for n in range(3):
        layer._ticks = ref.ticks = n + 1
        layer._support_spots(ctx, world, own, own_half)
        ref_support_spots(ref, ball, world, own, own_half, s)
        if layer._grid is None or ref.grid is None or ref.grid.scores is None:
            assert layer._grid is None and ref.grid is None
            return
        scores = ref.grid.scores.copy()
        if rng is None:
            scores[:] = -math.inf
        else:
            at = rng.integers(0, scores.size, size=len(odd))
            scores[at] = odd
            if n == 2:  # every point at -inf but one
                scores[:] = -math.inf
                scores[at[:1]] = odd[0]
        layer._grid.scores = scores.copy()
        ref.grid.scores = scores.copy()
        if n != 1:  # no spot held: every spot is picked from the scores (a NaN top keeps all)
            layer._spots, ref.spots = {}, {}
        layer._ticks = ref.ticks = n + 10
        got = layer._support_spots(ctx, world, own, own_half)
        want = ref_support_spots(ref, ball, world, own, own_half, s)
        assert repr(got) == repr(want)
        assert repr(layer._spots) == repr(ref.spots)


# -- roles.times_to_ball and GameLayer._choose as they were (a3c7b92) -----------------------------


def ref_times_to_ball(
    robots: Sequence[RobotState], ball: BallState, s: PlaySettings, reach: float
) -> list[float]:
    rx = np.array([r.x for r in robots])
    ry = np.array([r.y for r in robots])
    th = np.array([r.theta for r in robots])
    speed = math.hypot(ball.vx, ball.vy)
    if speed < 1e-6:
        px, py = np.array([ball.x]), np.array([ball.y])
    else:
        d = rolled_mm(speed, s.ball_decel, T_GRID)
        px, py = ball.x + ball.vx / speed * d, ball.y + ball.vy / speed * d
    gap = np.maximum(np.hypot(px[None, :] - rx[:, None], py[None, :] - ry[:, None]) - reach, 0.0)
    t_robot = gap / (s.robot_speed * 1e3) + 0.2
    if speed < 1e-6:
        t = t_robot[:, 0]
    else:
        ok = t_robot <= T_GRID[None, :]
        first = np.argmax(ok, axis=1)
        t = np.where(ok.any(axis=1), T_GRID[first], t_robot[:, -1])
    bearing = np.arctan2(ball.y - ry, ball.x - rx)
    turn = np.abs(np.remainder(bearing - th + math.pi, math.tau) - math.pi)
    return [float(v) for v in t + 0.05 * turn]


velocity = st.one_of(st.just(0.0), st.floats(-6.0, 6.0), st.floats(-1e-6, 1e-6))


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.tuples(point, st.floats(-10.0, 10.0)), min_size=1, max_size=11),
    point,
    velocity,
    velocity,
    st.floats(0.1, 6.0),
    st.floats(0.0, 5.0),
    st.floats(0.0, 200.0),
)
def test_times_to_ball_as_before(
    bots: list[tuple[tuple[float, float], float]],
    ball_xy: tuple[float, float],
    vx: float,
    vy: float,
    robot_speed: float,
    decel: float,
    reach: float,
) -> None:
    s = PlaySettings(robot_speed=robot_speed, ball_decel=decel)
    rs = [RobotState(i, x, y, th) for i, ((x, y), th) in enumerate(bots)]
    ball = BallState(ball_xy[0], ball_xy[1], vx, vy)
    assert repr(roles.times_to_ball(rs, ball, s, reach)) == repr(
        ref_times_to_ball(rs, ball, s, reach)
    )


def ref_choose(
    layer: GameLayer,
    ctx: Ctx,
    world: WorldState,
    attacker: RobotState,
    robots: Sequence[RobotState],
    roles: dict[int, str],
) -> Choice:
    s = layer._s
    f = world.field
    b = ctx.ball
    opp = opponents(world)
    _, _, angle = evaluate.best_shot(b.x, b.y, opp, f)
    gx, mouth, lead = evaluate.shot_leads(
        b.x, b.y, opp, f, SHOT_AVERAGE * s.shot_speed, s.robot_speed, s.shot_keeper_accel
    )
    i = int(np.argmax(lead))
    gy = float(mouth[i])
    d_goal = math.hypot(gx - b.x, gy - b.y)
    if d_goal < s.shot_range_mm and angle >= s.shot_min_angle and lead[i] >= s.shot_lead_s:
        lo, hi = i, i
        while lo > 0 and lead[lo - 1] >= s.shot_lead_s:
            lo -= 1
        while hi < len(mouth) - 1 and lead[hi + 1] >= s.shot_lead_s:
            hi += 1
        step = float(mouth[1] - mouth[0])
        half = min(gy - float(mouth[lo]), float(mouth[hi]) - gy) + step / 2.0
        tol = skills.kick_tolerance(d_goal, half)
        return Choice("shot", (gx, gy), kick=s.shot_speed, tolerance=tol)
    spots = layer._spots
    mates = [
        r for r in robots
        if roles.get(r.id) == SUPPORTER and r.id in spots
        and math.hypot(r.x - spots[r.id][0], r.y - spots[r.id][1]) < 300.0
    ]  # fmt: skip
    if mates:
        px = np.array([spots[r.id][0] for r in mates])
        py = np.array([spots[r.id][1] for r in mates])
        reach = f.robot_radius + f.ball_radius
        arrive = s.pass_arrival_speed
        average = np.array([
            (kick_speed_for(float(math.hypot(x - b.x, y - b.y)), arrive, s.ball_decel,
                            s.max_kick_speed) + arrive) / 2.0
            for x, y in zip(px.tolist(), py.tolist(), strict=True)
        ])  # fmt: skip
        margin = evaluate.pass_margin(b.x, b.y, px, py, opp, average, s.robot_speed, reach)
        value = layer._spot_values(mates)
        if value is None:
            value = evaluate.spot_scores(px, py, b.x, b.y, opp, f, s.robot_speed)
        value = value + np.array([0.3 if r.id == layer._receiver else 0.0 for r in mates])
        ok = (margin > 0.15) & (px > b.x - 1500.0)
        if np.any(ok):
            j = int(np.argmax(np.where(ok, value, -np.inf)))
            tx, ty = float(px[j]), float(py[j])
            d = math.hypot(tx - b.x, ty - b.y)
            speed = kick_speed_for(d, s.pass_arrival_speed, s.ball_decel, s.max_kick_speed)
            tol = skills.kick_tolerance(d, 60.0)
            return Choice("pass", (tx, ty), kick=speed, tolerance=tol, receiver=mates[j].id)
    aim = (f.half_length, 0.0)
    pressed = opp.shape[0] > 0 and float(np.min(np.hypot(opp[:, 0] - b.x, opp[:, 1] - b.y))) < 800.0
    if not pressed:
        return Choice("dribble", aim, kick=s.dribble_kick_speed, tolerance=0.15)
    chip = layer._chip(ctx, world, aim)
    if chip is not None:
        return Choice("chip", aim, chip=chip, tolerance=0.1)
    if d_goal < s.shot_range_mm:
        return Choice("shot", (gx, gy), kick=s.shot_speed, tolerance=0.1)
    return Choice("advance", aim, kick=3.5, tolerance=0.1)


team = st.lists(st.tuples(point, st.floats(-4.0, 4.0)), min_size=1, max_size=11)


@settings(max_examples=150, deadline=None)
@given(
    fields,
    team,
    opps,
    point,
    st.lists(st.tuples(point, point), min_size=1, max_size=4),
    st.floats(500.0, 20000.0),
    st.floats(0.0, 0.3),
    st.floats(-0.5, 0.5),
)
def test_choose_as_before(
    field: FieldGeometry,
    mates: list[tuple[tuple[float, float], float]],
    opp: np.ndarray,
    ball_xy: tuple[float, float],
    moves: list[tuple[tuple[float, float], tuple[float, float]]],
    shot_range: float,
    min_angle: float,
    lead_s: float,
) -> None:
    """A few ticks of the layer (roles, spots, grid scores as they come), then the attacker's
    choice on the layer's state: the old choice (every branch: shot, pass, dribble, chip...)."""
    s = PlaySettings(shot_range_mm=shot_range, shot_min_angle=min_angle, shot_lead_s=lead_s)
    layer = GameLayer(s, 1.0)
    them = tuple(RobotState(20 + i, float(x), float(y), 0.0) for i, (x, y) in enumerate(opp))
    own = [RobotState(i, x, y, th) for i, ((x, y), th) in enumerate(mates)]
    game = GameState("running", keeper_id=0)
    for n, (shift, ball_at) in enumerate(moves):
        ball = BallState(*ball_at) if n < len(moves) - 1 else BallState(*ball_xy)
        if n:  # the supporters at their spots, now and then, so that passes are offered
            own = [
                RobotState(r.id, *layer._spots[r.id], r.theta)
                if r.id in layer._spots and (r.id + n) % 2
                else RobotState(r.id, r.x + shift[0] / 10.0, r.y + shift[1] / 10.0, r.theta)
                for r in own
            ]
        world = WorldState(n, tuple(own), them, ball, field)
        layer.step(world, game, [r.id for r in own])
    attacker = next((r for r in own if layer._roles.get(r.id) == "attacker"), None)
    if attacker is None:
        return
    ctx = Ctx(field, ball, s, 1.0)
    got = layer._choose(ctx, world, attacker, own, layer._roles)
    want = ref_choose(layer, ctx, world, attacker, own, layer._roles)
    assert repr(got) == repr(want)
