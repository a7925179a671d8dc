"""The one injected clock: integer nanoseconds, monotonic in a match, manual in tests."""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def now_ns(self) -> int:
        """The current time in integer nanoseconds (monotonic within a run)."""
        ...


class MonotonicClock:
    """The real clock: ``time.monotonic_ns``."""

    def now_ns(self) -> int:
        return time.monotonic_ns()


class ManualClock:
    """A clock that moves only when told to (tests, replay)."""

    def __init__(self, start_ns: int = 0) -> None:
        self._now = start_ns

    def now_ns(self) -> int:
        return self._now

    def advance(self, delta_ns: int) -> int:
        if delta_ns < 0:
            raise ValueError("a manual clock does not go back")
        self._now += delta_ns
        return self._now

    def set(self, t_ns: int) -> None:
        if t_ns < self._now:
            raise ValueError("a manual clock does not go back")
        self._now = t_ns
