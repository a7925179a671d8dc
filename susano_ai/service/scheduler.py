"""The tick scheduler: a fixed period on absolute deadlines, drift-free, never running twice.

Deadline k is ``t0 + k * period``: it never accumulates error however long the run. A tick that
starts after its deadline is measured (lateness), and if whole periods were missed their deadlines
are skipped and counted, never run back to back to catch up. Nor does a tick ever start less than
half a period after the previous one started: when a late tick ended near (or past) the next
deadline, the next tick waits until half a period after the late one's start, and is counted
(``squeezed``).

Waiting is the job of a :class:`Waiter`. The real one sleeps with asyncio until ``spin`` before the
deadline (asyncio's timers wake up to a millisecond late: epoll's timeout is in milliseconds), then
spins, yielding to the event loop on every turn so datagrams keep being read, until the deadline.
The manual one moves a :class:`ManualClock` to the deadline: tests run the real loop at full speed.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Protocol

from ..clock import Clock, ManualClock


class Waiter(Protocol):
    async def wait_until(self, deadline_ns: int) -> None: ...


class SpinWaiter:
    """Sleep until a margin before the deadline, then spin with ``asyncio.sleep(0)``.

    The margin adapts: it is the 99.5th percentile of how late the recent sleeps woke up, plus
    ``guard_ns``, kept within [min_ns, max_ns] and starting at ``spin_ns`` (0: never spin, a
    plain asyncio sleep to the deadline, for comparison). On a quiet machine a
    sleep wakes about 1 ms late (epoll's millisecond timeout), on a busy or virtual one later;
    the margin follows, so the spin costs only what the machine needs.
    """

    def __init__(
        self,
        spin_ns: int,
        *,
        min_ns: int = 500_000,
        max_ns: int = 5_000_000,
        guard_ns: int = 250_000,
        window: int = 512,
    ) -> None:
        self._adaptive = spin_ns > 0
        self._margin = max(min_ns, min(max_ns, spin_ns)) if self._adaptive else 0
        self._min, self._max, self._guard = min_ns, max_ns, guard_ns
        self._late: deque[int] = deque(maxlen=window)
        self._sorted_every = max(1, window // 16)
        self._count = 0
        self.spin_ns_total = 0  # time spent spinning, for the CPU cost report

    @property
    def margin_ns(self) -> int:
        return self._margin

    async def wait_until(self, deadline_ns: int) -> None:
        wake = deadline_ns - self._margin
        now = time.monotonic_ns()
        if wake > now:
            await asyncio.sleep((wake - now) / 1e9)
            if self._adaptive:
                self._note(time.monotonic_ns() - wake)
        start = time.monotonic_ns()
        while time.monotonic_ns() < deadline_ns:  # noqa: ASYNC110 - a deliberate spin
            await asyncio.sleep(0)
        self.spin_ns_total += max(0, time.monotonic_ns() - start)

    def _note(self, overshoot_ns: int) -> None:
        self._late.append(overshoot_ns)
        self._count += 1
        if self._count % self._sorted_every == 0 and len(self._late) >= 32:
            ordered = sorted(self._late)
            p995 = ordered[min(len(ordered) - 1, int(0.995 * len(ordered)))]
            self._margin = max(self._min, min(self._max, p995 + self._guard))


class ManualWaiter:
    """Moves a manual clock to each deadline (plus an optional injected delay, for tests)."""

    def __init__(self, clock: ManualClock, delay_ns: Callable[[int], int] | None = None) -> None:
        self._clock = clock
        self._delay = delay_ns

    async def wait_until(self, deadline_ns: int) -> None:
        extra = self._delay(deadline_ns) if self._delay else 0
        target = deadline_ns + extra
        if target > self._clock.now_ns():
            self._clock.set(target)
        await asyncio.sleep(0)


@dataclass(frozen=True, slots=True)
class TickTiming:
    """When one tick ran: its index on the deadline grid, its deadline and its start."""

    index: int
    deadline_ns: int
    start_ns: int

    @property
    def lateness_ns(self) -> int:
        return self.start_ns - self.deadline_ns


@dataclass
class SchedulerStats:
    ticks: int = 0
    late: int = 0  # ticks that started more than late_threshold after their deadline
    missed: int = 0  # deadlines skipped because a whole period had passed
    overruns: int = 0  # ticks whose work took longer than one period
    squeezed: int = 0  # ticks held back to start half a period after the previous tick's start
    lateness_ns: list[int] = field(default_factory=list)  # bounded window, newest last


class TickScheduler:
    """Calls ``on_tick`` once per period until it returns False.

    ``between_ticks``, if given, runs after each tick's work and before the wait for the next
    deadline: housekeeping that must not land inside a tick or a wait (the garbage collector,
    :mod:`susano_ai.service.gcpace`)."""

    def __init__(
        self,
        period_ns: int,
        clock: Clock,
        waiter: Waiter,
        *,
        late_threshold_ns: int | None = None,
        window: int = 4096,
        between_ticks: Callable[[], None] | None = None,
    ) -> None:
        if period_ns <= 0:
            raise ValueError("the tick period must be positive")
        self.period_ns = period_ns
        self._clock = clock
        self._waiter = waiter
        self._late_ns = late_threshold_ns if late_threshold_ns is not None else period_ns // 4
        self._min_gap_ns = (period_ns + 1) // 2  # the closest two tick starts may ever be
        self._window = window
        self._between = between_ticks  # run after each tick's work, before the next wait
        self.stats = SchedulerStats()

    async def run(
        self,
        on_tick: Callable[[TickTiming], Awaitable[bool]],
        *,
        start_ns: int | None = None,
    ) -> None:
        """Run ticks; ``on_tick`` returns False to end the loop after that tick."""
        t0 = start_ns if start_ns is not None else self._clock.now_ns() + self.period_ns
        index = 0
        previous: int | None = None  # the previous tick's start
        while True:
            deadline = t0 + index * self.period_ns
            await self._waiter.wait_until(deadline)
            start = self._clock.now_ns()
            if previous is not None and start - previous < self._min_gap_ns:
                self.stats.squeezed += 1  # never (nearly) back to back: hold this one back
                await self._waiter.wait_until(previous + self._min_gap_ns)
                start = self._clock.now_ns()
            previous = start
            late = start - deadline
            if late >= self.period_ns:  # whole periods went by: skip them, never catch up
                skipped = late // self.period_ns
                self.stats.missed += skipped
                index += skipped
                deadline = t0 + index * self.period_ns
                late = start - deadline
            self._note(late)
            go_on = await on_tick(TickTiming(index, deadline, start))
            if self._clock.now_ns() - start > self.period_ns:
                self.stats.overruns += 1
            if not go_on:
                return
            if self._between is not None:
                self._between()
            index += 1

    def _note(self, late: int) -> None:
        s = self.stats
        s.ticks += 1
        if late > self._late_ns:
            s.late += 1
        s.lateness_ns.append(late)
        if len(s.lateness_ns) > self._window:
            del s.lateness_ns[: len(s.lateness_ns) - self._window]
