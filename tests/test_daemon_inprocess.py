"""The daemon built in-process from fake edges: a manual clock, fake datagram sources, a null
link and a list recorder. The supervision promise: an edge that raises is restarted, the tick
never stops, and the error and the restart count are in the tick records."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable

from conftest import FakeOpener, ListRecorder

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.radio.base import NullLink
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import Edges
from susano_ai.service.scheduler import ManualWaiter
from susano_ai.tick.record import TickRecord
from susano_ai.vision.camera import FrameBuilder, Scene

BLUE = ((0, -3000.0, 0.0, 0.0), (1, -2000.0, -1500.0, 0.0))
YELLOW = ((0, 2000.0, 0.0, math.pi),)
SCENE = Scene(blue=BLUE, yellow=YELLOW, ball=(0.0, 0.0))
OUTAGE_TICKS = 20  # ticks between the vision failure and its reopening (vision_stale_ms: 7)
GUARD_S = 30.0  # a bound on the whole run, never reached when the daemon works


class FailingOnceLink(NullLink):
    """A null link whose first ``run`` raises."""

    def __init__(self) -> None:
        super().__init__()
        self.runs = 0

    async def run(self) -> None:
        self.runs += 1
        if self.runs == 1:
            raise OSError("radio edge broke")
        await super().run()


def _cfg() -> Config:
    return load_config(
        [CONFIG_DIR / "sim.toml"], ["control.enabled=false", "tick.gc_between_ticks=false"]
    )


async def _run_daemon(
    cfg: Config,
    vision: FakeOpener,
    link: NullLink,
    on_tick: Callable[[Daemon, ManualClock, TickRecord], None],
) -> ListRecorder:
    clock = ManualClock(1_000_000_000)
    recorder = ListRecorder()
    edges = Edges(
        clock=clock,
        waiter=ManualWaiter(clock),
        link=link,
        recorder=recorder,
        vision=vision,
        restart_delay_s=0.01,
    )
    holder: list[Daemon] = []
    daemon = Daemon(cfg, edges, on_tick=lambda rec: on_tick(holder[0], clock, rec))
    holder.append(daemon)
    async with asyncio.timeout(GUARD_S):
        assert await daemon.run() == 0
    return recorder


def _feeder(
    vision: FakeOpener, cfg: Config, fail_at: int, stop_at: int, edge: str = "vision"
) -> Callable[[Daemon, ManualClock, TickRecord], None]:
    """Each tick: camera packets into the open source; the source fails at tick ``fail_at``;
    the daemon is told to stop once ``stop_at`` ticks with a world went by after ``edge``
    was restarted."""
    builder = FrameBuilder(cfg.geometry, seed=5)
    seen_restart: list[int] = []

    def on_tick(daemon: Daemon, clock: ManualClock, rec: TickRecord) -> None:
        source = vision.current
        if source is not None and not source.closed:
            for packet in builder.build(clock.now_ns(), SCENE):
                source.push(clock.now_ns(), packet)
        if rec.tick == fail_at and source is not None:
            source.fail(OSError("vision socket broke"))
        if rec.tick == fail_at + OUTAGE_TICKS:
            vision.reopen.set()
        restarted = rec.counts.get(f"edge.{edge}.restarts", 0) >= 1 and not rec.errors
        if restarted and rec.world is not None:
            seen_restart.append(rec.tick)
        if len(seen_restart) >= stop_at:
            daemon.request_stop()

    return on_tick


async def test_a_failing_vision_source_is_restarted_and_the_tick_goes_on() -> None:
    cfg = _cfg()
    vision = FakeOpener(gated=True)
    recorder = await _run_daemon(cfg, vision, NullLink(), _feeder(vision, cfg, 30, 20))
    ticks = recorder.ticks
    assert [r.tick for r in ticks] == list(range(len(ticks)))  # the tick never stopped
    assert vision.opens == 2
    failed = [r for r in ticks if "vision: OSError: vision socket broke" in r.errors]
    assert failed, "the failure is in the tick records while the edge is down"
    assert all(r.counts["edge.vision.restarts"] == 0 for r in ticks if r.tick <= 30)
    assert ticks[-1].counts["edge.vision.restarts"] == 1
    # The source's counters are in every record; while it is down, its last ones.
    assert all("vision.kernel_dropped" in r.counts for r in ticks)
    assert all(r.counts["vision.received"] > 0 for r in failed)
    # During the outage the vision went stale and every robot stopped; after the restart the
    # new source's frames reached the tick again.
    assert any(r.safety == "vision_stale" for r in failed)
    assert any(r.world is not None and r.tick > failed[-1].tick for r in ticks)
    assert ticks[-1].safety == "shutdown" and recorder.closed


async def test_a_source_that_cannot_open_is_retried_until_it_can() -> None:
    cfg = _cfg()
    vision = FakeOpener(refuse=(1, 2))
    recorder = await _run_daemon(cfg, vision, NullLink(), _feeder(vision, cfg, -1, 10))
    assert vision.opens == 3
    assert any("vision: OSError: open 1 refused" in r.errors for r in recorder.ticks)
    assert recorder.ticks[-1].counts["edge.vision.restarts"] == 2
    assert recorder.ticks[-1].world is not None


async def test_a_failing_radio_edge_is_restarted() -> None:
    cfg = _cfg()
    vision = FakeOpener()
    link = FailingOnceLink()
    recorder = await _run_daemon(cfg, vision, link, _feeder(vision, cfg, -1, 10, "radio"))
    assert link.runs == 2
    ticks = recorder.ticks
    assert any("radio: OSError: radio edge broke" in r.errors for r in ticks)
    assert ticks[-1].counts["edge.radio.restarts"] == 1
    assert [r.tick for r in ticks] == list(range(len(ticks)))
    assert ticks[-1].link.counters["sent"] == len(ticks)  # every tick reached the link
