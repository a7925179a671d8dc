"""Plays: for every game state (docs/rules.md) the skill each role plays, and the layer that
runs them tick by tick (:class:`GameLayer`).

``GameLayer.step`` takes the world, the game state and the ids of the robots to command (the
fresh ones) and returns a :class:`~susano_ai.planner.types.Goal` per robot and a
:class:`~susano_ai.tick.record.RobotIntent` per robot for the record. It keeps from one tick to
the next only what makes it stable: the roles (hysteresis), each robot's skill phase, the
supporter spots and the attacker's choice. Pure and deterministic (ties go to the lower id).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ...field import FieldGeometry
from ...planner.types import Goal
from ...settings import PlaySettings
from ...world import BallState, RobotState, WorldState
from ..game import GameState
from ..record import RobotIntent
from . import skills
from .evaluate import (
    SpotScorer,
    best_shot,
    pass_margin,
    shot_leads,
    spot_scores,
    support_axes,
    support_grid,
)
from .geometry import chip_speed, kick_speed_for, segment_distances, unit
from .roles import ATTACKER, DEFENDER, KEEPER, SUPPORTER, assign_roles
from .skills import Act, Ctx

RESTARTS_OURS = ("kickoff_ours", "free_kick_ours", "penalty_ours")
PREPARES_OURS = ("kickoff_ours_prepare", "penalty_ours_prepare")
ANNOUNCED_OURS = RESTARTS_OURS + PREPARES_OURS  # what a STOP may announce that we take
KICKOFF_STATES = (
    "kickoff_ours_prepare",
    "kickoff_ours",
    "kickoff_theirs_prepare",
    "kickoff_theirs",
)
# the states where the rules keep our robots 500 mm from the ball (the ball not in play yet)
KEEP_AWAY_STATES = ("stop", "timeout", "free_kick_theirs")
SPREAD_MM = 1200.0  # supporter spots at least this far apart
WAIT_MM = 900.0  # the attacker's distance from the ball while it may not play it
NEAR_BALL_MM = 700.0  # nearer the ball than this (the rules' 590 plus margins), step out first
SCORE_EVERY = 8  # ticks between two scorings of the supporter grid
SHOT_AVERAGE = 0.9  # a shot's average speed on its way, as a share of its kick speed
# No pass to a mate nearer than this (mm): from a restart the kicker, going on to its spot, met
# the ball of a 300 mm pass again before the mate did (a double touch)
MIN_PASS_MM = 1000.0
COVER_MM = 1300.0  # the ball in our defense area: the attacker waits this far out from it


@dataclass(frozen=True, slots=True)
class Choice:
    """What the attacker does with the ball: kind "shot", "pass", "chip" or "advance", the aim,
    the kick and chip speeds, the heading tolerance and the receiver (-1: none)."""

    kind: str
    aim: tuple[float, float]
    kick: float = 0.0
    chip: float = 0.0
    tolerance: float = 0.05
    receiver: int = -1


@dataclass(slots=True)
class _Grid:
    """The supporter spots' grid (own half only or not), its points' indices and scores; the
    grid's axes (point ``i`` at ``xs[i // len(ys)], ys[i % len(ys)]``), the points closer
    than ``SPREAD_MM`` to each (``close[i]``, itself among them) and the scorers of its shares
    (key -1: all of it)."""

    own_half: bool
    px: np.ndarray
    py: np.ndarray
    index: dict[tuple[float, float], int]
    scores: np.ndarray | None
    xs: list[float]
    ys: list[float]
    close: list[list[int]]
    scorers: dict[int, SpotScorer]


class GameLayer:
    """Roles, skills and plays for one team (one per tick core)."""

    def __init__(self, settings: PlaySettings, heading_gain: float) -> None:
        self._s = settings
        self._gain = heading_gain
        self._roles: dict[int, str] = {}
        self._phase: dict[int, tuple[str, int]] = {}  # phase and ticks in it
        self._spots: dict[int, tuple[float, float]] = {}
        self._receiver = -1
        self._state = ""
        self._kicker = -1  # the robot that took our last restart (no second touch)
        self._kicker_since_ns = 0
        self._ticks = 0
        self._grid: _Grid | None = None

    def step(
        self, world: WorldState, game: GameState, ids: Sequence[int]
    ) -> tuple[dict[int, Goal], tuple[RobotIntent, ...]]:
        state = game.state
        ball = world.ball
        robots = [r for r in world.own if r.id in set(ids)]
        robots.sort(key=lambda r: r.id)
        if state == "halt" or ball is None or not robots:
            self._state = state
            return {}, ()
        self._note_restart(state, world, ball)
        self._ticks += 1
        ctx = Ctx(world.field, ball, self._s, self._gain)
        no_attacker = frozenset({self._kicker}) if self._kicker >= 0 else frozenset()
        roles = assign_roles(
            robots, game.keeper_id, ball, self._roles, world.field, self._s,
            no_attacker=no_attacker,
        )  # fmt: skip
        self._roles = roles
        acts = self._play(state, game, ctx, world, robots, roles)
        if state in KEEP_AWAY_STATES:
            by_id = {r.id: r for r in robots}
            acts = {
                rid: _away_from_ball(act, ball, by_id[rid], world.field)
                for rid, act in acts.items()
            }
        goals: dict[int, Goal] = {}
        intents: list[RobotIntent] = []
        for r in robots:
            act = acts.get(r.id)
            if act is None:
                continue
            last = self._phase.get(r.id)
            ticks = last[1] + 1 if last is not None and last[0] == act.phase else 0
            self._phase[r.id] = (act.phase, ticks)
            goals[r.id] = act.goal
            g = act.goal
            tx, ty = act.target
            role = roles.get(r.id, "")
            intent = RobotIntent(
                r.id, role, act.skill, act.phase, tx, ty, g.kick, g.chip, g.dribbler
            )
            intents.append(intent)
        for rid in [k for k in self._phase if k not in acts]:
            del self._phase[rid]
        self._state = state
        return goals, tuple(intents)

    # -----------------------------------------------------------------------------------------

    def _note_restart(self, state: str, world: WorldState, ball: BallState) -> None:
        """After our restart's kick the kicker may not touch the ball again until another robot
        has: it is kept off the attacker role until one comes near the ball (or 5 s pass)."""
        if self._state in RESTARTS_OURS and state == "running":
            self._kicker = next((rid for rid, role in self._roles.items() if role == ATTACKER), -1)
            self._kicker_since_ns = world.t_ns
        if self._kicker < 0:
            return
        if state != "running" or world.t_ns - self._kicker_since_ns > 5_000_000_000:
            self._kicker = -1
            return
        near = world.field.robot_radius + world.field.ball_radius + 40.0
        for r in (*world.own, *world.opponents):
            if r in world.own and r.id == self._kicker:
                continue
            if math.hypot(r.x - ball.x, r.y - ball.y) < near:
                self._kicker = -1
                return

    def _phase_of(self, rid: int) -> tuple[str, int]:
        return self._phase.get(rid, ("", 0))

    def _play(
        self,
        state: str,
        game: GameState,
        ctx: Ctx,
        world: WorldState,
        robots: Sequence[RobotState],
        roles: dict[int, str],
    ) -> dict[int, Act]:
        """The play of the game state: every robot's act."""
        acts = self._positions(state, ctx, world, robots, roles)
        attacker = next((r for r in robots if roles.get(r.id) == ATTACKER), None)
        if attacker is None:
            return acts
        rid = attacker.id
        phase = self._phase_of(rid)[0]
        b = ctx.ball
        f = world.field
        area = f.own_penalty_area()
        if state == "running" and area.contains(b.x, b.y):
            # the keeper clears it (straight away from the goal): wait on that way, clear of
            # the keeper, to receive the clearance
            ux, uy = unit(b.x + f.half_length, b.y)
            act = skills.receive(ctx, attacker, (b.x + ux * COVER_MM, b.y + uy * COVER_MM))
            acts[rid] = Act(act.goal, "cover", act.phase, act.target)
        elif state == "running" or (state in RESTARTS_OURS and state != "penalty_ours"):
            kicker = state in RESTARTS_OURS
            choice = self._choose(ctx, world, attacker, robots, roles, restart=kicker)
            acts[rid] = skills.get_ball(
                ctx, attacker, choice.aim, phase, kick=choice.kick, chip=choice.chip,
                tolerance=choice.tolerance, kicker=kicker, name=choice.kind,
            )  # fmt: skip
            self._receiver = choice.receiver
            if choice.receiver in acts:
                mate = world.own_robot(choice.receiver)
                spot = self._spots.get(choice.receiver)
                if mate is not None and spot is not None:
                    acts[choice.receiver] = skills.receive(ctx, mate, spot)
        elif state == "penalty_ours":
            gx, gy, _ = best_shot(b.x, b.y, _opponents(world), f)
            tol = skills.kick_tolerance(math.hypot(gx - b.x, gy - b.y), 150.0)
            acts[rid] = skills.get_ball(
                ctx, attacker, (gx, gy), phase, kick=self._s.shot_speed, tolerance=tol,
                kicker=True,
            )  # fmt: skip
        elif state in ("stop", "timeout") and game.next_state in ANNOUNCED_OURS:
            # our restart is announced: wait behind the ball, outside the STOP distance (a
            # point inside it would be moved by the rules, and jitter from side to side)
            acts[rid] = self._ready_behind(
                ctx, attacker, (f.half_length, 0.0), kicker=False, distance=WAIT_MM
            )
        elif state in PREPARES_OURS:
            acts[rid] = self._ready_behind(ctx, attacker, (f.half_length, 0.0), kicker=True)
        elif state == "placement_ours" and game.designated is not None and game.can_place_ball:
            ph, ticks = self._phase_of(rid)
            acts[rid] = skills.place(ctx, attacker, game.designated, ph, ticks)
        return acts

    def _ready_behind(
        self,
        ctx: Ctx,
        robot: RobotState,
        aim: tuple[float, float],
        *,
        kicker: bool,
        distance: float | None = None,
    ) -> Act:
        """Stand behind the ball facing ``aim``, clear of it (before a restart's start), at
        ``distance`` (default ``play.behind_mm`` + 100 mm)."""
        b = ctx.ball
        dx, dy = unit(aim[0] - b.x, aim[1] - b.y)
        d = self._s.behind_mm + 100.0 if distance is None else distance
        x, y = b.x - dx * d, b.y - dy * d
        act = skills.go_to(x, y, math.atan2(dy, dx), kicker=kicker)
        return Act(act.goal, "ready", "behind_ball", (b.x, b.y))

    # -----------------------------------------------------------------------------------------

    def _positions(
        self,
        state: str,
        ctx: Ctx,
        world: WorldState,
        robots: Sequence[RobotState],
        roles: dict[int, str],
    ) -> dict[int, Act]:
        """Keeper, defenders, supporters (and the attacker waiting near the ball), for every
        state; the states with the ball in play replace the attacker's act."""
        acts: dict[int, Act] = {}
        b = ctx.ball
        f = world.field
        defenders = [r for r in robots if roles.get(r.id) == DEFENDER]
        supporters = [r for r in robots if roles.get(r.id) == SUPPORTER]
        for r in robots:
            if roles.get(r.id) == KEEPER:
                others = [(o.x, o.y) for o in (*world.own, *world.opponents) if o is not r]
                acts[r.id] = skills.keeper(
                    ctx, r, self._phase_of(r.id)[0], may_clear=state == "running", others=others
                )
        for i, r in enumerate(defenders):
            acts[r.id] = skills.defend(ctx, r, (b.x, b.y), i, len(defenders))
        if state == "free_kick_theirs" or state == "placement_theirs":
            marked = self._marks(ctx, world, supporters)
            acts.update(marked)
            supporters = [r for r in supporters if r.id not in marked]
        spots = self._support_spots(ctx, world, supporters, state in KICKOFF_STATES)
        for r in supporters:
            x, y = spots[r.id]
            theta = math.atan2(b.y - y, b.x - x)
            acts[r.id] = Act(Goal(x, y, theta), "support", "position", (x, y))
        for r in robots:
            if roles.get(r.id) == ATTACKER:
                acts[r.id] = self._wait_near_ball(ctx, r, f)
        return acts

    def _wait_near_ball(self, ctx: Ctx, robot: RobotState, f: FieldGeometry) -> Act:
        """Before a restart that is not ours to take (or a STOP): stand on the line from the
        ball to our goal, 900 mm from the ball: clear of their kicker's way, covering the goal."""
        b = ctx.ball
        ux, uy = unit(-f.half_length - b.x, -b.y)
        x, y = b.x + ux * WAIT_MM, b.y + uy * WAIT_MM
        act = skills.go_to(x, y, math.atan2(b.y - y, b.x - x))
        return Act(act.goal, "ready", "wait", (b.x, b.y))

    def _marks(
        self, ctx: Ctx, world: WorldState, supporters: Sequence[RobotState]
    ) -> dict[int, Act]:
        """Their restart: mark the opponents nearest our goal, not the one at the ball."""
        b = ctx.ball
        gx = -world.field.half_length
        opps = [o for o in world.opponents if math.hypot(o.x - b.x, o.y - b.y) > 700.0]
        opps.sort(key=lambda o: (math.hypot(o.x - gx, o.y), o.id))
        free = list(supporters)
        out: dict[int, Act] = {}
        for o in opps[: max(len(free) - 1, 0)]:
            r = min(free, key=lambda m: (math.hypot(m.x - o.x, m.y - o.y), m.id))
            free.remove(r)
            out[r.id] = skills.mark(ctx, r, o)
        return out

    def _support_spots(
        self, ctx: Ctx, world: WorldState, supporters: Sequence[RobotState], own_half: bool
    ) -> dict[int, tuple[float, float]]:
        """Spots for the supporters from the scored grid, spread apart, each robot keeping its
        spot while it scores within ``play.spot_hysteresis`` of the best."""
        if not supporters:
            self._spots = {}
            return {}
        f = world.field
        b = ctx.ball
        grid = self._grid
        if grid is None or grid.own_half != own_half:
            px, py = support_grid(f, own_half)
            xs, ys = support_axes(f, own_half)
            index = {(float(x), float(y)): i for i, (x, y) in enumerate(zip(px, py, strict=True))}
            apart = np.hypot(px[None, :] - px[:, None], py[None, :] - py[:, None]) >= SPREAD_MM
            close = [np.flatnonzero(~row).tolist() for row in apart]
            grid = _Grid(own_half, px, py, index, None, xs.tolist(), ys.tolist(), close, {})
        px, py = grid.px, grid.py
        # the grid is scored a share at a time, every point once in SCORE_EVERY ticks (the
        # scores change slowly; the cost is spread evenly), the spots chosen every tick
        opp = _opponents(world)
        speed = self._s.robot_speed
        k = -1 if grid.scores is None else self._ticks % SCORE_EVERY
        scorer = grid.scorers.get(k)
        if scorer is None or (scorer.field is not f and scorer.field != f):
            share = slice(None) if k < 0 else slice(k, None, SCORE_EVERY)
            scorer = grid.scorers[k] = SpotScorer(px[share], py[share], f)
        if grid.scores is None:
            grid.scores = scorer.scores(b.x, b.y, opp, speed)
        else:
            grid.scores[k::SCORE_EVERY] = scorer.scores(b.x, b.y, opp, speed)
        self._grid = grid
        # less 10 within 900 mm of the ball: only the points within 900 mm in x and in y can
        # be; their hypot is taken when the square of the distance is not clear of 900 mm's.
        # The scores are changed as a list (the same float operations, element by element).
        values = grid.scores.tolist()
        ny = len(grid.ys)
        cols = [j for j, y in enumerate(grid.ys) if abs(y - b.y) < 901.0]
        for ix, x in enumerate(grid.xs):
            if abs(x - b.x) < 901.0:
                for j in cols:
                    at = ix * ny + j
                    dx = float(px[at]) - b.x
                    dy = float(py[at]) - b.y
                    d2 = dx * dx + dy * dy
                    if d2 < 809_000.0 or (d2 < 811_000.0 and float(np.hypot(dx, dy)) < 900.0):
                        values[at] -= 10.0
        held = {r.id: self._spots[r.id] for r in supporters if r.id in self._spots}
        held_at = {rid: grid.index.get(spot) for rid, spot in held.items()}
        for i in held_at.values():
            if i is not None:
                values[i] += self._s.spot_hysteresis
        score = np.array(values)
        # the spots held last tick stay while they still score near the best (and apart),
        # then the best free ones, each ruling out the grid points within SPREAD_MM
        picked: list[int] = []
        top = float(score.max()) if score.size else 0.0
        hysteresis = 3.0 * self._s.spot_hysteresis
        need = len(supporters)
        free = [True] * len(values)
        n_free = len(values)
        for rid in sorted(held_at):
            i = held_at[rid]
            if i is None or not free[i] or values[i] < top - hysteresis:
                continue
            picked.append(i)
            for j in grid.close[i]:
                if free[j]:
                    free[j] = False
                    n_free -= 1
        # each next spot is numpy's argmax of the scores with the points not free at -inf: with
        # finite scores (a finite sum) the first free point in the order of falling score (ties:
        # the lower index), else as numpy's argmax finds it (the first NaN, else the first of
        # the greatest; all at -inf: point 0, free or not)
        order = (
            iter(np.argsort(-score, kind="stable").tolist())
            if score.size and math.isfinite(float(score.sum()))
            else None
        )
        while len(picked) < need and n_free > 0:
            if order is not None:  # the points passed over are not free, and never will be
                i = next(order)
                while not free[i]:
                    i = next(order)
            else:
                i, best = 0, -math.inf
                for j, v in enumerate(values):
                    w = v if free[j] else -math.inf
                    if w != w:
                        i = j
                        break
                    if w > best:
                        i, best = j, w
            picked.append(i)
            for j in grid.close[i]:
                if free[j]:
                    free[j] = False
                    n_free -= 1
        chosen = [(float(px[i]), float(py[i])) for i in picked]
        while len(chosen) < len(supporters):
            chosen.append((-f.half_length / 2.0, 0.0))
        # robots to spots: nearest pairs first, a robot's own spot counts 500 mm nearer
        pairs = []
        for r in supporters:
            rid, rx, ry, own = r.id, r.x, r.y, held.get(r.id)
            pairs += [
                (math.hypot(rx - x, ry - y) - (500.0 if own == (x, y) else 0.0), rid, j)
                for j, (x, y) in enumerate(chosen)
            ]
        pairs.sort()
        out: dict[int, tuple[float, float]] = {}
        taken: set[int] = set()
        for _, rid, j in pairs:
            if rid in out or j in taken:
                continue
            out[rid] = chosen[j]
            taken.add(j)
        self._spots = out
        return out

    # -----------------------------------------------------------------------------------------

    def _choose(
        self,
        ctx: Ctx,
        world: WorldState,
        attacker: RobotState,
        robots: Sequence[RobotState],
        roles: dict[int, str],
        *,
        restart: bool = False,
    ) -> Choice:
        """Shot, pass, chip or advance, from the scored evaluation (docs/play.md). At our
        ``restart`` the opponents stand (the rules keep them away): a pass counts them from
        rest, and there is no dribbling (the kicker may touch the ball only once)."""
        s = self._s
        f = world.field
        b = ctx.ball
        opp = _opponents(world)
        gx, mouth, lead = shot_leads(
            b.x, b.y, opp, f, SHOT_AVERAGE * s.shot_speed, s.robot_speed, s.shot_keeper_accel
        )
        i = int(np.argmax(lead))
        gy = float(mouth[i])
        d_goal = math.hypot(gx - b.x, gy - b.y)
        # the open angle (best_shot, pure) only when the range and the lead allow a shot
        if (
            d_goal < s.shot_range_mm
            and lead[i] >= s.shot_lead_s
            and best_shot(b.x, b.y, opp, f)[2] >= s.shot_min_angle
        ):
            # the aim may be off by as much as keeps it among the targets with the lead
            lo, hi = i, i
            while lo > 0 and lead[lo - 1] >= s.shot_lead_s:
                lo -= 1
            while hi < len(mouth) - 1 and lead[hi + 1] >= s.shot_lead_s:
                hi += 1
            step = float(mouth[1] - mouth[0])
            half = min(gy - float(mouth[lo]), float(mouth[hi]) - gy) + step / 2.0
            tol = skills.kick_tolerance(d_goal, half)
            return Choice("shot", (gx, gy), kick=s.shot_speed, tolerance=tol)
        mates = [
            r for r in robots
            if roles.get(r.id) == SUPPORTER and r.id in self._spots
            and math.hypot(r.x - self._spots[r.id][0], r.y - self._spots[r.id][1]) < 300.0
        ]  # fmt: skip
        if mates:
            px = np.array([self._spots[r.id][0] for r in mates])
            py = np.array([self._spots[r.id][1] for r in mates])
            reach = f.robot_radius + f.ball_radius
            # the ball's average speed on each pass's way: its kick and arrival speeds' mean
            arrive = s.pass_arrival_speed
            average = np.array([
                (kick_speed_for(float(math.hypot(x - b.x, y - b.y)), arrive, s.ball_decel,
                                s.max_kick_speed) + arrive) / 2.0
                for x, y in zip(px.tolist(), py.tolist(), strict=True)
            ])  # fmt: skip
            accel = s.shot_keeper_accel if restart else 0.0
            margin = pass_margin(b.x, b.y, px, py, opp, average, s.robot_speed, reach, accel)
            value = self._spot_values(mates)
            if value is None:
                value = spot_scores(px, py, b.x, b.y, opp, f, s.robot_speed)
            value = value + np.array([0.3 if r.id == self._receiver else 0.0 for r in mates])
            far = np.hypot(px - b.x, py - b.y) >= MIN_PASS_MM
            ok = (margin > 0.15) & (px > b.x - 1500.0) & far
            if np.any(ok):
                j = int(np.argmax(np.where(ok, value, -np.inf)))
                tx, ty = float(px[j]), float(py[j])
                d = math.hypot(tx - b.x, ty - b.y)
                speed = kick_speed_for(d, s.pass_arrival_speed, s.ball_decel, s.max_kick_speed)
                tol = skills.kick_tolerance(d, 60.0)
                return Choice("pass", (tx, ty), kick=speed, tolerance=tol, receiver=mates[j].id)
        aim = (f.half_length, 0.0)
        pressed = (
            opp.shape[0] > 0 and float(np.min(np.hypot(opp[:, 0] - b.x, opp[:, 1] - b.y))) < 800.0
        )
        if not pressed and not restart:
            # nobody near: push it on with soft kicks until a shot or a pass opens
            return Choice("dribble", aim, kick=s.dribble_kick_speed, tolerance=0.15)
        chip = self._chip(ctx, world, aim)
        if chip is not None:
            return Choice("chip", aim, chip=chip, tolerance=0.1)
        if d_goal < s.shot_range_mm:  # pressed in range: the best chance there is
            return Choice("shot", (gx, gy), kick=s.shot_speed, tolerance=0.1)
        return Choice("advance", aim, kick=3.5, tolerance=0.1)

    def _spot_values(self, mates: Sequence[RobotState]) -> np.ndarray | None:
        """The grid's scores of the mates' spots (None when a spot is not on the grid)."""
        grid = self._grid
        if grid is None or grid.scores is None:
            return None
        at = [grid.index.get(self._spots[r.id]) for r in mates]
        if any(i is None for i in at):
            return None
        return np.array([grid.scores[i] for i in at if i is not None])

    def _chip(self, ctx: Ctx, world: WorldState, aim: tuple[float, float]) -> float | None:
        """A chip speed that clears the first opponent on the straight line to ``aim``."""
        b = ctx.ball
        f = world.field
        opp = _opponents(world)
        if opp.shape[0] == 0:
            return None
        dist, along = segment_distances(b.x, b.y, aim[0], aim[1], opp[:, 0], opp[:, 1])
        blocking = dist < f.robot_radius + f.ball_radius + 20.0
        if not np.any(blocking):
            return None
        length = math.hypot(aim[0] - b.x, aim[1] - b.y)
        first = float(np.min(np.where(blocking, along, np.inf))) * length
        if first < 250.0:
            return None
        angle = math.radians(self._s.chip_angle_deg)
        return chip_speed(
            first, length, angle, self._s.chip_clear_mm, self._s.max_kick_speed, f.robot_radius
        )


def _away_from_ball(act: Act, ball: BallState, robot: RobotState, f: FieldGeometry) -> Act:
    """Where the rules keep the robots 500 mm from the ball: a robot within ``NEAR_BALL_MM`` of
    the ball whose way to its goal passes nearer it first steps straight out from the ball on
    its own side (going round the ball it would skirt the rules' disc, a hair inside it); a
    goal nearer the ball
    than ``WAIT_MM`` is moved straight out from the ball to ``WAIT_MM`` (it does not jitter
    from side to side of the disc). A point that falls off the field (the ball by a line or in
    a corner) is taken toward the field's centre instead."""
    g = act.goal
    d = math.hypot(g.x - ball.x, g.y - ball.y)
    rd = math.hypot(robot.x - ball.x, robot.y - ball.y)
    if 1.0 < rd < NEAR_BALL_MM:
        passes, _ = segment_distances(
            robot.x, robot.y, g.x, g.y, np.array([ball.x]), np.array([ball.y])
        )
        if float(passes[0]) < rd - 1.0:  # the way to the goal comes nearer the ball
            ux, uy = unit(robot.x - ball.x, robot.y - ball.y)
            return _moved(act, _on_field(ball, ux, uy, f))
    if d >= WAIT_MM:
        return act
    ux, uy = unit(g.x - ball.x, g.y - ball.y) if d > 1.0 else (-1.0, 0.0)
    return _moved(act, _on_field(ball, ux, uy, f))


def _on_field(ball: BallState, ux: float, uy: float, f: FieldGeometry) -> tuple[float, float]:
    """The point ``WAIT_MM`` from the ball along (ux, uy), or toward the field's centre when
    that point is off the field."""
    x, y = ball.x + ux * WAIT_MM, ball.y + uy * WAIT_MM
    if abs(x) > f.half_length - f.robot_radius or abs(y) > f.half_width - f.robot_radius:
        cx, cy = unit(-ball.x, -ball.y)
        x, y = ball.x + cx * WAIT_MM, ball.y + cy * WAIT_MM
    return x, y


def _moved(act: Act, to: tuple[float, float]) -> Act:
    return Act(replace(act.goal, x=to[0], y=to[1]), act.skill, act.phase, act.target)


def _opponents(world: WorldState) -> np.ndarray:
    if not world.opponents:
        return np.zeros((0, 2))
    return np.array([(o.x, o.y) for o in world.opponents], dtype=float)
