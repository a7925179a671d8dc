"""The tick scheduler on a manual clock: absolute deadlines, skipped (never doubled) late ticks."""

from __future__ import annotations

from susano_ai.clock import ManualClock
from susano_ai.service.scheduler import ManualWaiter, TickScheduler, TickTiming

PERIOD = 16_000_000


async def _run(delays: dict[int, int], ticks: int, work_ns: int = 0) -> list[TickTiming]:
    clock = ManualClock(1_000_000_000)
    waiter = ManualWaiter(clock, lambda deadline: delays.get(deadline, 0))
    sched = TickScheduler(PERIOD, clock, waiter)
    seen: list[TickTiming] = []

    async def on_tick(t: TickTiming) -> bool:
        seen.append(t)
        clock.advance(work_ns)
        return len(seen) < ticks

    await sched.run(on_tick, start_ns=2_000_000_000)
    return seen


async def test_deadlines_are_absolute_over_a_long_run() -> None:
    seen = await _run({}, 100_000, work_ns=3_000_000)
    # 100 000 ticks = 26.7 minutes of match: the last deadline is exactly on the grid.
    assert seen[-1].deadline_ns == 2_000_000_000 + 99_999 * PERIOD
    assert all(t.lateness_ns == 0 for t in seen)
    assert [t.index for t in seen[:3]] == [0, 1, 2]


async def test_a_late_tick_is_measured_and_the_grid_does_not_move() -> None:
    start = 2_000_000_000
    seen = await _run({start + 5 * PERIOD: 3_000_000}, 10)
    assert seen[5].lateness_ns == 3_000_000
    assert seen[6].deadline_ns == start + 6 * PERIOD
    assert seen[6].lateness_ns == 0


async def test_missed_deadlines_are_skipped_never_run_twice() -> None:
    start = 2_000_000_000
    clock = ManualClock(1_000_000_000)
    sched = TickScheduler(PERIOD, clock, ManualWaiter(clock))
    seen: list[TickTiming] = []

    async def on_tick(t: TickTiming) -> bool:
        seen.append(t)
        if t.index == 3:
            clock.advance(3 * PERIOD + 1_000_000)  # this tick's work took 3.06 periods
        return len(seen) < 8

    await sched.run(on_tick, start_ns=start)
    indices = [t.index for t in seen]
    assert indices[:4] == [0, 1, 2, 3]
    assert indices[4] == 6  # deadlines 4 and 5 were skipped; 6 runs 1 ms late
    assert len(indices) == len(set(indices))
    assert sched.stats.missed == 2
    assert sched.stats.overruns == 1
    assert sched.stats.squeezed == 0  # an overrun leaves more than half a period: no hold-back
    assert seen[4].lateness_ns == 1_000_000


def test_spin_margin_follows_how_late_sleeps_wake() -> None:
    from susano_ai.service.scheduler import SpinWaiter

    w = SpinWaiter(1_500_000, min_ns=500_000, max_ns=5_000_000, guard_ns=250_000, window=256)
    for _ in range(256):
        w._note(1_000_000)  # a quiet machine: sleeps wake 1 ms late
    assert w.margin_ns == 1_250_000
    for i in range(256):
        w._note(3_000_000 if i % 50 == 0 else 1_000_000)  # a few wake-ups 3 ms late
    assert w.margin_ns == 3_250_000
    for _ in range(256):
        w._note(9_000_000)
    assert w.margin_ns == 5_000_000  # never more than max_ns
    assert SpinWaiter(0).margin_ns == 0  # 0: plain sleep, no spin


async def test_between_ticks_runs_after_each_tick_and_before_the_next_wait() -> None:
    clock = ManualClock(1_000_000_000)
    events: list[str] = []

    class Recording(ManualWaiter):
        async def wait_until(self, deadline_ns: int) -> None:
            events.append("wait")
            await super().wait_until(deadline_ns)

    sched = TickScheduler(
        PERIOD, clock, Recording(clock), between_ticks=lambda: events.append("between")
    )

    async def on_tick(t: TickTiming) -> bool:
        events.append(f"tick {t.index}")
        return t.index < 2

    await sched.run(on_tick, start_ns=2_000_000_000)
    # Not after the last tick: the loop ends there.
    assert events == ["wait", "tick 0", "between", "wait", "tick 1", "between", "wait", "tick 2"]
