"""The game layer has a play for every game state (docs/play.md), names the kicker at our
restarts, and stays cheap with 11 robots a side."""

from __future__ import annotations

import math
import time

from susano_ai.config import load_config
from susano_ai.tick.game import STATES, GameState
from susano_ai.tick.play import GameLayer
from susano_ai.world import BallState, RobotState, WorldState


def world(t_ns: int = 0) -> WorldState:
    cfg = load_config(["sim"])
    own = tuple(RobotState(i, -4500.0 + 400.0 * i, -2000.0 + 350.0 * i, 0.0) for i in range(11))
    opp = tuple(RobotState(i, 4500.0 - 400.0 * i, 2000.0 - 350.0 * i, math.pi) for i in range(11))
    return WorldState(t_ns, own, opp, BallState(600.0, -300.0), cfg.geometry)


def test_every_game_state_has_a_play_and_our_restarts_name_a_kicker() -> None:
    cfg = load_config(["sim"])
    w = world()
    ids = [r.id for r in w.own]
    for state in STATES:
        layer = GameLayer(cfg.play, cfg.planner.heading_gain)
        game = GameState(state, keeper_id=0, designated=(0.0, 0.0))
        goals, intents = layer.step(w, game, ids)
        if state == "halt":
            assert goals == {} and intents == ()
            continue
        assert sorted(goals) == ids, state
        assert all(math.isfinite(g.x) and math.isfinite(g.y) for g in goals.values())
        assert {i.robot_id for i in intents} == set(ids)
        assert goals[0].keeper and [i.role for i in intents if i.robot_id == 0] == ["keeper"]
        kickers = [rid for rid, g in goals.items() if g.kicker]
        if state in ("kickoff_ours", "free_kick_ours", "penalty_ours", "placement_ours") or (
            state.endswith("_prepare") and "_ours" in state
        ):
            assert len(kickers) == 1, state
        else:
            assert kickers == [], state


def test_robots_lost_from_vision_drop_out_and_roles_hold() -> None:
    cfg = load_config(["sim"])
    layer = GameLayer(cfg.play, cfg.planner.heading_gain)
    game = GameState("running", keeper_id=0)
    w = world()
    _, first = layer.step(w, game, [r.id for r in w.own])
    attacker = [i.robot_id for i in first if i.role == "attacker"]
    goals, again = layer.step(w, game, [r.id for r in w.own if r.id != 5])
    assert 5 not in goals and 5 not in {i.robot_id for i in again}
    assert [i.robot_id for i in again if i.role == "attacker"] == attacker


def test_the_layer_is_cheap_with_11_robots_a_side() -> None:
    cfg = load_config(["sim"])
    layer = GameLayer(cfg.play, cfg.planner.heading_gain)
    game = GameState("running", keeper_id=0)
    w = world()
    ids = [r.id for r in w.own]
    t0 = time.perf_counter()
    for k in range(50):
        layer.step(world(k * 16_000_000), game, ids)
    per_tick = (time.perf_counter() - t0) / 50
    assert per_tick < 0.05  # generous: the bench measures the real cost


def test_intents_reach_the_record_and_the_scene() -> None:
    from susano_ai.recording.records import proto_to_tick, tick_to_proto
    from susano_ai.recording.scene import build_scene
    from susano_ai.tick.record import TickRecord

    cfg = load_config(["sim"])
    layer = GameLayer(cfg.play, cfg.planner.heading_gain)
    w = world()
    _, intents = layer.step(w, GameState("running", keeper_id=0), [r.id for r in w.own])
    rec = TickRecord(1, 0, 0, 0, 0, 0, "ok", "", w, intents=intents)
    assert proto_to_tick(tick_to_proto(rec)).intents == intents
    update = build_scene(rec)
    texts = [t.text for e in update.entities for t in e.texts]
    assert any(t.startswith("attacker ") for t in texts) and any("keeper" in t for t in texts)


def test_our_free_kick_is_never_a_dribble() -> None:
    # the opponents stand 850 mm round the ball (the rules keep them away at our restart): in
    # play the attacker would push the ball on with soft kicks (nobody near), but a free
    # kick's kicker may touch the ball only once, so the restart kicks it properly
    cfg = load_config(["sim"])
    ball = (-2000.0, 0.0)
    own = tuple(RobotState(i, -5500.0 + 300.0 * i, -3500.0, 0.0) for i in range(6))
    ring = [(ball[0] + 850.0 * math.cos(a), 850.0 * math.sin(a)) for a in (0.0, 0.8, -0.8)]
    opp = tuple(RobotState(i, x, y, math.pi) for i, (x, y) in enumerate([*ring, (5800.0, 0.0)]))
    w = WorldState(0, own, opp, BallState(*ball), cfg.geometry)
    ids = [r.id for r in own]
    skills = {}
    for state in ("running", "free_kick_ours"):
        layer = GameLayer(cfg.play, cfg.planner.heading_gain)
        _, intents = layer.step(w, GameState(state, keeper_id=0), ids)
        skills[state] = next(i.skill for i in intents if i.role == "attacker")
    assert skills["running"] == "dribble"
    assert skills["free_kick_ours"] in ("pass", "chip", "shot", "advance")
