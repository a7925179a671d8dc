"""Issue 10, finding 1: a live ``halt`` holds until ``resume``. A ``goto`` (or a scenario script's
next goto) used to lift it for every robot: ``"halted": false, "safety": "ok"``, all moving."""

from __future__ import annotations

import asyncio
import math
from typing import Any, get_args

from conftest import FakeOpener, ListRecorder

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.radio.base import NullLink
from susano_ai.radio.payload import decode_frame
from susano_ai.scenario import parse_scenario
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import Edges
from susano_ai.service.scheduler import ManualWaiter
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.tick.goals import ControlVerb, parse_control
from susano_ai.tick.record import TickRecord
from susano_ai.tick.script import ScenarioScript
from susano_ai.vision.camera import FrameBuilder, Scene

PERIOD = 16_000_000
T0 = 5_000_000_000
BLUE = ((0, -4000.0, 0.0, 0.0), (1, -3000.0, -1500.0, 0.0), (2, -2000.0, 1500.0, 0.0))
SCENE = Scene(blue=BLUE, yellow=((0, 2000.0, 0.0, math.pi),), ball=(0.0, 0.0))
GUARD_S = 30.0  # a bound on a daemon run, never reached when it works

# One request of every kind the control protocol knows, as a client sends it.
REQUESTS: dict[str, dict[str, Any]] = {
    "goto": {"cmd": "goto", "robot": 2, "x": 1000, "y": -2000},
    "release": {"cmd": "release", "robot": 1},
    "halt": {"cmd": "halt"},
    "status": {"cmd": "status"},
    "resume": {"cmd": "resume"},
}


def _cfg() -> Config:
    return load_config(
        [CONFIG_DIR / "sim.toml"], ["control.enabled=false", "tick.gc_between_ticks=false"]
    )


def _datagram(t_ns: int, data: bytes) -> Datagram:
    return Datagram(t_ns, data, "127.0.0.1:10006")


class _Feed:
    """A tick core fed every camera's packet of a fixed scene each tick."""

    def __init__(self) -> None:
        self.core = TickCore(_cfg())
        self.builder = FrameBuilder(self.core.tracker.field, seed=7)
        self.k = 0

    def tick(self, *requests: dict[str, Any]) -> TickOutput:
        t = T0 + self.k * PERIOD
        vision = [_datagram(t - 2_000_000, p) for p in self.builder.build(t - 5_000_000, SCENE)]
        control = [parse_control(r) for r in requests]
        out = self.core.step(self.k, t, TickInputs(vision=vision, control=control))
        self.k += 1
        return out


def _all_stopped(out: TickOutput) -> bool:
    sent = [c for frame in out.frames for c in decode_frame(frame).commands]
    return (
        out.safety == "halt"
        and not out.decisions
        and len(sent) == len(BLUE)
        and all(c.stop for c in sent)
    )


def test_no_command_but_resume_lifts_a_live_halt() -> None:
    assert set(REQUESTS) == set(get_args(ControlVerb))  # every kind the protocol knows
    feed = _Feed()
    feed.tick({"cmd": "goto", "robot": 1, "x": -3000, "y": 2500})
    for _ in range(10):
        moving = feed.tick()
    assert moving.safety == "ok" and any(not c.stop for c in moving.commands)
    assert _all_stopped(feed.tick(REQUESTS["halt"]))
    for verb in get_args(ControlVerb):
        if verb == "resume":
            continue
        outs = [feed.tick(REQUESTS[verb])] + [feed.tick() for _ in range(3)]
        assert all(_all_stopped(o) for o in outs), f"{verb} lifted the halt"
        assert feed.core.goals.halted
    every = [{"cmd": "goto", "robot": r, "x": 0, "y": 0} for r in range(6)]
    assert _all_stopped(feed.tick(*every, REQUESTS["release"], REQUESTS["status"]))
    feed.tick(REQUESTS["resume"])
    after = [feed.tick() for _ in range(5)]
    assert all(o.safety == "ok" for o in after) and not feed.core.goals.halted
    assert any(not c.stop for c in after[-1].commands)
    # the gotos given while halted are where the robots go once resumed
    assert {(d.robot_id, d.target_x, d.target_y) for d in after[-1].decisions} >= {(2, 0.0, 0.0)}


# -- the daemon: a scenario script's timed goto during a halt ---------------------------------


SCRIPT = {
    "field": "div-a-2026",
    "robots": [
        {"id": 1, "start": [-3000, -1500], "target": [-3000, 2500], "schedule": [[0.3, 0, -2500]]},
        {"id": 2, "start": [-2000, 1500], "target": [0, 2500]},
    ],
}
HALT_AT, RESUME_AT, STOP_AT = 5, 45, 55


async def test_a_scenario_goto_does_not_lift_a_live_halt() -> None:
    cfg = _cfg()
    clock = ManualClock(T0)
    recorder = ListRecorder()
    vision = FakeOpener()
    sources = vision.sources

    edges = Edges(clock, ManualWaiter(clock), NullLink(), recorder, vision)
    script = ScenarioScript(parse_scenario(SCRIPT, "halt-test"))
    builder = FrameBuilder(cfg.geometry, seed=5)
    status: dict[int, dict[str, Any]] = {}
    holder: list[Daemon] = []

    def on_tick(rec: TickRecord) -> None:
        daemon = holder[0]
        status[rec.tick] = daemon.status()
        for packet in builder.build(clock.now_ns(), SCENE):
            sources[-1].queue.append(_datagram(clock.now_ns(), packet))
        if rec.tick == HALT_AT:
            daemon.submit(parse_control(REQUESTS["halt"]))
        if rec.tick == RESUME_AT:
            daemon.submit(parse_control(REQUESTS["resume"]))
        if rec.tick == STOP_AT:
            daemon.request_stop()

    holder.append(Daemon(cfg, edges, script=script, on_tick=on_tick))
    async with asyncio.timeout(GUARD_S):
        assert await holder[0].run() == 0

    ticks = {r.tick: r for r in recorder.ticks}
    assert ticks[HALT_AT].safety == "ok"  # vision is fresh: only the halt can stop them
    t_halt = ticks[HALT_AT + 1].t_ns
    scripted = [c for t, c in recorder.control if t > t_halt and c["cmd"] == "goto"]
    assert scripted == [{"cmd": "goto", "robot": 1, "x": 0.0, "y": -2500.0, "keeper": False}]
    for k in range(HALT_AT + 1, RESUME_AT + 1):
        rec = ticks[k]
        sent = [c for frame in rec.radio_frames for c in decode_frame(frame).commands]
        assert rec.safety == "halt" and not rec.decisions, f"tick {k}: {rec.safety}"
        assert sent and all(c.stop for c in sent)
        assert status[k]["halted"] is True and status[k]["safety"] == "halt"
    assert ticks[RESUME_AT + 1].safety == "ok" and status[RESUME_AT + 1]["halted"] is False
    assert any(d.robot_id == 1 and d.target_y == -2500.0 for d in ticks[RESUME_AT + 2].decisions)
