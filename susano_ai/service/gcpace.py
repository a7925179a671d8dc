"""Python's cyclic garbage collector, run between ticks instead of whenever it likes.

CPython collects when enough container objects have been allocated, wherever that happens: in
the middle of a tick or of the wait before one. After start-up the daemon's heap holds about
40,000 tracked objects (modules, numpy, protobuf descriptors), and a full pass over it takes
11-14 ms on the development machine: a tick made late by most of a period, whenever CPython
decides the oldest generation is due. The pacer turns automatic collection off and runs the same
collections itself right after a tick's work, in the slack before the next deadline (a tick
takes about 1.5 ms of its 16).

On entry it also freezes what start-up built, so the oldest generation's passes skip it (the
full pass then takes well under 0.1 ms). Reference counting still frees everything without cycles at
once; only cycles wait for the next tick. On exit automatic collection is back as it was.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field
from types import TracebackType


@dataclass
class GcStats:
    collections: list[int] = field(default_factory=lambda: [0, 0, 0])  # per generation
    pause_ns_total: int = 0
    pause_ns_max: int = 0


class GcPacer:
    """``with GcPacer(): ...`` around the tick loop; ``collect()`` after each tick's work.

    ``collect()`` follows CPython's own rule (the oldest generation whose count passed its
    threshold is collected, with the younger ones) and costs nothing when no threshold has been
    reached. Disabled (``enabled=False``), it changes nothing and collects nothing.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self.stats = GcStats()
        self._was_enabled = False
        self._active = False

    def __enter__(self) -> GcPacer:
        if self.enabled and not self._active:
            self._active = True
            self._was_enabled = gc.isenabled()
            gc.collect()  # start from a clean heap, so the freeze keeps no garbage alive
            gc.freeze()
            gc.disable()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._active:
            self._active = False
            gc.unfreeze()
            if self._was_enabled:
                gc.enable()

    def collect(self) -> None:
        if not self._active:
            return
        counts = gc.get_count()
        thresholds = gc.get_threshold()
        for generation in (2, 1, 0):
            threshold = thresholds[generation]
            if threshold and counts[generation] > threshold:
                t0 = time.perf_counter_ns()
                gc.collect(generation)
                pause = time.perf_counter_ns() - t0
                s = self.stats
                s.collections[generation] += 1
                s.pause_ns_total += pause
                s.pause_ns_max = max(s.pause_ns_max, pause)
                return
