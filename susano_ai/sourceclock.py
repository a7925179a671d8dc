"""A sender's clock seen from the injected clock (pure): SSL-Vision's ``t_capture`` per camera,
the game controller's ``packet_timestamp``.

A sender's time and our receive time differ by an offset (the clocks) plus a delay that varies
(network, queues, a reader that stalled). The least delayed of the recent datagrams shows the
offset best (the standard one-way-delay trick): :class:`SourceClock` keeps the minimum of
``t_recv - t_src`` over the last ``window_ns`` (0.5 s) of the sender's time. That is longer than a
stall whose backlog should keep its spacing (a longer one degrades to receive times), and short
enough that a sender whose clock runs slower than ours (a simulator under load: x % slower) is
stamped at most x % of the window late. Against that estimate a time is:

- ``ok``: delayed at most ``late_ns`` more than the least delay, at most ``early_ns`` less (a
  new least delay), and newer than the last accepted time;
- ``time_went_back``: as plausible, but not newer than the last accepted time (a repeat, a
  reordered datagram);
- ``implausible_time``: further from the clock than that: a spoofed or damaged time, or a sender
  whose clock jumped (a restart).

The caller accepts an ``ok`` time (:meth:`SourceClock.accept`) and hands every other time to
:meth:`SourceClock.suspect`: ``reset_count`` suspects in a row with increasing times whose offsets
agree within ``early_ns`` mean the sender restarted its clock, and the clock is re-synchronised on
them. An accepted time ends the run (the sender is alive on its old clock), so isolated spoofed
times never move the clock, and a restarted sender is followed after ``reset_count`` datagrams.

:meth:`SourceClock.stamp` is the time a measurement is stamped with on the injected clock: the
receive time, but never later than the time the least delayed datagram would have arrived plus
``jitter_ns``. A feed with a steady delay keeps its receive times to the nanosecond; a backlog
that arrives at once after a stall keeps the sender's spacing.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

OK = "ok"
WENT_BACK = "time_went_back"
IMPLAUSIBLE = "implausible_time"

DEFAULT_WINDOW_NS = 500_000_000


@dataclass(frozen=True, slots=True)
class ClockLimits:
    """What a sender's times may do (ns), and how many suspects in a row re-synchronise."""

    early_ns: int = 20_000_000
    late_ns: int = 1_000_000_000
    reset_count: int = 5
    window_ns: int = DEFAULT_WINDOW_NS


class SourceClock:
    """The offset of one sender's clock from the injected clock (see the module docstring)."""

    __slots__ = ("_last_src", "_suspects", "_window", "limits")

    def __init__(self, limits: ClockLimits | None = None) -> None:
        self.limits = limits or ClockLimits()
        # (t_src, offset) with increasing offsets and times: the front is the least delay.
        self._window: deque[tuple[int, int]] = deque()
        self._last_src: int | None = None
        self._suspects: deque[tuple[int, int]] = deque()

    @property
    def offset_ns(self) -> int | None:
        """``t_recv - t_src`` of the least delayed recent datagram; None before the first."""
        return self._window[0][1] if self._window else None

    def check(self, t_src_ns: int, t_recv_ns: int) -> str:
        """``ok``, ``time_went_back`` or ``implausible_time``; changes nothing."""
        offset = self.offset_ns
        if offset is None:
            return OK
        excess = t_recv_ns - t_src_ns - offset
        if excess < -self.limits.early_ns or excess > self.limits.late_ns:
            return IMPLAUSIBLE
        if self._last_src is not None and t_src_ns <= self._last_src:
            return WENT_BACK
        return OK

    def accept(self, t_src_ns: int, t_recv_ns: int) -> None:
        """A time the caller uses: it joins the estimate and ends any run of suspects."""
        self._suspects.clear()
        self._push(t_src_ns, t_recv_ns - t_src_ns)
        self._last_src = t_src_ns

    def suspect(self, t_src_ns: int, t_recv_ns: int) -> bool:
        """A time that did not fit. True when it completes a run of ``reset_count`` that agree
        on a new clock: the clock is re-synchronised on the run and this time is accepted."""
        run = self._suspects
        offset = t_recv_ns - t_src_ns
        if run and t_src_ns <= run[-1][0]:
            run.clear()
        run.append((t_src_ns, offset))
        while max(o for _, o in run) - min(o for _, o in run) > self.limits.early_ns:
            run.popleft()
        if len(run) < self.limits.reset_count:
            return False
        self._window.clear()
        for t, o in run:
            self._push(t, o)
        self._last_src = t_src_ns
        run.clear()
        return True

    def stamp(self, t_src_ns: int, t_recv_ns: int, jitter_ns: int) -> int:
        """The receive time, or for a datagram delayed more than ``jitter_ns`` beyond the least
        delay, the sender's time on the estimated clock plus ``jitter_ns``."""
        offset = self.offset_ns
        if offset is None:
            return t_recv_ns
        return min(t_recv_ns, t_src_ns + offset + jitter_ns)

    def _push(self, t_src: int, offset: int) -> None:
        window = self._window
        while window and window[-1][1] >= offset:
            window.pop()
        window.append((t_src, offset))
        oldest = t_src - self.limits.window_ns
        while window[0][0] < oldest:
            window.popleft()
