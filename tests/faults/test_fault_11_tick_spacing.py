"""Issue 10, finding 11: under load ticks ran as little as 0.9 ms apart. A tick that starts just
before the next deadline used to be followed by the next one at once; now two ticks never start
less than half a period apart, and each time the schedule gives way for that it is counted."""

from __future__ import annotations

import asyncio
import itertools
import math

from conftest import FakeSource, ListRecorder
from hypothesis import given, settings
from hypothesis import strategies as st

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, load_config
from susano_ai.radio.base import NullLink
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import DatagramSource, Edges
from susano_ai.service.scheduler import ManualWaiter, TickScheduler, TickTiming
from susano_ai.tick.record import TickRecord

PERIOD = 16_000_000
START = 2_000_000_000


async def _run(
    delay: dict[int, int], ticks: int, work: dict[int, int] | None = None
) -> tuple[TickScheduler, list[TickTiming]]:
    """``delay``: how late the waiter returns for a deadline; ``work``: a tick's cost, by index."""
    clock = ManualClock(1_000_000_000)
    sched = TickScheduler(PERIOD, clock, ManualWaiter(clock, lambda d: delay.get(d, 0)))
    seen: list[TickTiming] = []

    async def on_tick(t: TickTiming) -> bool:
        seen.append(t)
        clock.advance((work or {}).get(len(seen) - 1, 0))
        return len(seen) < ticks

    await sched.run(on_tick, start_ns=START)
    return sched, seen


def _gaps(seen: list[TickTiming]) -> list[int]:
    return [b.start_ns - a.start_ns for a, b in itertools.pairwise(seen)]


async def test_a_tick_started_just_before_the_next_deadline_is_not_followed_at_once() -> None:
    late = PERIOD - 100_000  # tick 3 starts 0.1 ms before deadline 4
    sched, seen = await _run({START + 3 * PERIOD: late}, 8, work={3: 900_000})
    assert min(_gaps(seen)) >= PERIOD / 2  # it used to be 0.9 ms (the tick's work)
    assert seen[4].index == 4 and seen[4].start_ns == seen[3].start_ns + PERIOD // 2
    assert sched.stats.squeezed == 1
    assert seen[5].deadline_ns == START + 5 * PERIOD and seen[5].lateness_ns == 0  # back on grid


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.integers(0, 3 * PERIOD), min_size=30, max_size=30),
    st.lists(st.integers(0, 2 * PERIOD), min_size=30, max_size=30),
)
def test_ticks_never_start_closer_than_half_a_period(delays: list[int], work: list[int]) -> None:
    sched, seen = asyncio.run(
        _run({START + k * PERIOD: d for k, d in enumerate(delays)}, 30, dict(enumerate(work)))
    )
    assert min(_gaps(seen)) >= math.ceil(PERIOD / 2)
    indices = [t.index for t in seen]
    assert indices == sorted(set(indices))  # no deadline runs twice
    assert all(t.deadline_ns == START + t.index * PERIOD and t.lateness_ns >= 0 for t in seen)
    assert sched.stats.squeezed <= len(seen) - 1


async def test_the_tick_record_counts_squeezed_ticks() -> None:
    cfg = load_config(
        [CONFIG_DIR / "sim.toml"], ["control.enabled=false", "tick.gc_between_ticks=false"]
    )
    clock = ManualClock(1_000_000_000)
    waited: list[int] = []  # every time the daemon's scheduler waited for

    def delay(until: int) -> int:  # tick 5 starts 0.1 ms before the deadline of tick 6
        waited.append(until)
        return PERIOD - 100_000 if until == waited[0] + 5 * PERIOD else 0

    async def vision() -> DatagramSource:
        return FakeSource()

    recorder = ListRecorder()
    edges = Edges(clock, ManualWaiter(clock, delay), NullLink(), recorder, vision)
    holder: list[Daemon] = []

    def on_tick(rec: TickRecord) -> None:
        if rec.tick == 10:
            holder[0].request_stop()

    holder.append(Daemon(cfg, edges, on_tick=on_tick))
    async with asyncio.timeout(30.0):
        assert await holder[0].run() == 0
    counts = [r.counts["squeezed_ticks"] for r in recorder.ticks]
    assert counts[:6] == [0] * 6 and all(c == 1 for c in counts[6:])
    starts = [r.t_ns for r in recorder.ticks]
    assert min(b - a for a, b in itertools.pairwise(starts)) >= PERIOD // 2
