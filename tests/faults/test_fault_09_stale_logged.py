"""Issue 10, finding 9 (its logging part) and "safety transitions logged once each way": nothing
was logged when the daemon entered or left the stale-vision stop. The pure tick core now reports
each safety condition's start and end once (``TickOutput.events``), and the daemon logs them."""

from __future__ import annotations

import asyncio
import math
from typing import Any

from conftest import FakeOpener, ListRecorder
from structlog.testing import capture_logs

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.radio.base import NullLink
from susano_ai.referee import encode_referee
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import Edges
from susano_ai.service.scheduler import ManualWaiter
from susano_ai.tick.core import SAFETY_CONDITIONS, SafetyEvent, TickCore, TickInputs
from susano_ai.tick.goals import ControlCommand
from susano_ai.tick.record import TickRecord
from susano_ai.vision.camera import FrameBuilder, Scene

PERIOD = 16_000_000
T0 = 5_000_000_000
GC_EPOCH_US = 1_765_000_000_000_000  # the game controller's clock (unix time, us)
BLUE = ((0, -3000.0, -2000.0, 0.0), (1, -1500.0, 1000.0, 0.0), (2, -2500.0, 2500.0, 0.0))
SCENE = Scene(blue=BLUE, yellow=((0, 2000.0, 0.0, math.pi),), ball=(0.0, 0.0))
WITHOUT_1 = Scene(blue=(BLUE[0], BLUE[2]), yellow=SCENE.yellow, ball=SCENE.ball)
GUARD_S = 30.0


def _cfg(*overrides: str) -> Config:
    return load_config([CONFIG_DIR / "sim.toml"], ["referee.enabled=true", *overrides])


def _datagram(t_ns: int, data: bytes) -> Datagram:
    return Datagram(t_ns, data, "127.0.0.1:10006")


def _referee(command: str, counter: int, k: int, issued: int | None = None) -> bytes:
    """The game controller's packet at tick ``k`` for a command issued at tick ``issued``."""
    stamp = GC_EPOCH_US + k * PERIOD // 1000
    when = GC_EPOCH_US + (k if issued is None else issued) * PERIOD // 1000
    return encode_referee(
        command, command_counter=counter, packet_timestamp_us=stamp, command_timestamp_us=when
    )


def test_each_safety_condition_is_reported_once_each_way() -> None:
    core = TickCore(_cfg("referee.timeout_s=0.2"))  # silent 200 ms after its last packet
    builder = FrameBuilder(core.tracker.field, seed=2)
    control = {10: [ControlCommand("halt")], 12: [ControlCommand("goto", robot=1, x=0.0, y=0.0)]}
    control[15] = [ControlCommand("resume")]
    # the game controller is heard from the first tick (a silent one is a safety condition too)
    referee = {0: ("FORCE_START", 0), 20: ("HALT", 1), 25: ("STOP", 2), 30: ("FORCE_START", 3)}
    events: list[tuple[int, SafetyEvent]] = []
    current, issued = referee[0], 0
    for k in range(90):  # the controller sends every tick until tick 30, then falls silent
        t = T0 + k * PERIOD
        scene = WITHOUT_1 if 35 <= k < 50 else SCENE
        vision = []
        if 1 <= k < 55 or k >= 70:
            vision = [_datagram(t - 2_000_000, p) for p in builder.build(t - 5_000_000, scene)]
        if k in referee:
            current, issued = referee[k], k
        ref = [_datagram(t - 1_000_000, _referee(*current, k, issued))] if k <= 30 else []
        inputs = TickInputs(vision=vision, referee=ref, control=control.get(k, []))
        out = core.step(k, t, inputs, shutdown=k == 89)
        events += [(k, e) for e in out.events]

    def on(c: str, r: int = -1) -> SafetyEvent:
        return SafetyEvent(c, r, entered=True)

    def off(c: str, r: int = -1) -> SafetyEvent:
        return SafetyEvent(c, r, entered=False)

    # the last frames are read at tick 54 (received 2 ms before it): over 100 ms later is tick 61
    assert events == [
        (0, on("vision_stale")),
        (1, off("vision_stale")),
        (10, on("halt")),
        (15, off("halt")),
        (20, on("referee_halt")),
        (25, off("referee_halt")),
        (25, on("rule_stop")),
        (30, off("rule_stop")),
        (41, on("robot_stale", 1)),  # last seen at tick 34: over 100 ms later
        (43, on("referee_silent")),  # its last packet came at tick 30 (1 ms before it)
        (43, on("rule_stop")),  # a silent game controller: STOP behaviour
        (50, off("robot_stale", 1)),
        (61, on("robot_stale", 0)),
        (61, on("robot_stale", 1)),
        (61, on("robot_stale", 2)),
        (61, on("vision_stale")),
        (70, off("robot_stale", 0)),
        (70, off("robot_stale", 1)),
        (70, off("robot_stale", 2)),
        (70, off("vision_stale")),
        (89, on("shutdown")),
    ]
    assert {e.condition for _, e in events} == set(SAFETY_CONDITIONS)


async def test_the_daemon_logs_each_transition_once() -> None:
    cfg = _cfg("referee.enabled=false", "control.enabled=false", "tick.gc_between_ticks=false")
    clock = ManualClock(T0)
    vision = FakeOpener()
    sources = vision.sources

    edges = Edges(clock, ManualWaiter(clock), NullLink(), ListRecorder(), vision)
    builder = FrameBuilder(cfg.geometry, seed=5)
    holder: list[Daemon] = []

    def on_tick(rec: TickRecord) -> None:
        if 5 <= rec.tick < 20:  # vision read by the ticks 6 to 20, then none
            for packet in builder.build(clock.now_ns(), SCENE):
                sources[-1].queue.append(_datagram(clock.now_ns(), packet))
        if rec.tick == 8:
            holder[0].submit(ControlCommand("halt"))
        if rec.tick == 12:
            holder[0].submit(ControlCommand("resume"))
        if rec.tick == 45:
            holder[0].request_stop()

    holder.append(Daemon(cfg, edges, on_tick=on_tick))
    with capture_logs() as logs:
        async with asyncio.timeout(GUARD_S):
            assert await holder[0].run() == 0
    safety: list[tuple[Any, ...]] = [
        (e["event"], e["condition"], e.get("robot", -1), e["tick"])
        for e in logs
        if e["event"] in ("safety on", "safety off")
    ]
    # the last frames, stamped at tick 19's time, are read at tick 20: over 100 ms after tick 19
    # is tick 26; the stop is requested at tick 45, so tick 46 is the first shutdown tick
    stale = [("safety on", "robot_stale", r, 26) for r in range(3)]
    assert safety == [
        ("safety on", "vision_stale", -1, 0),
        ("safety off", "vision_stale", -1, 6),
        ("safety on", "halt", -1, 9),
        ("safety off", "halt", -1, 13),
        *stale,
        ("safety on", "vision_stale", -1, 26),
        ("safety on", "shutdown", -1, 46),
    ]
    levels = {
        (e["event"], e["condition"] == "shutdown"): e["log_level"]
        for e in logs
        if e["event"].startswith("safety")
    }  # a shutdown is asked for: info; the other conditions warn when they begin
    assert levels == {
        ("safety on", False): "warning",
        ("safety off", False): "info",
        ("safety on", True): "info",
    }
