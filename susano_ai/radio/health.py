"""Whether a datagram link's sends fail, judged from the errors between sends (no I/O, no clock).

A UDP socket connected to a port where nothing listens takes every datagram and reports the ICMP
"port unreachable" that comes back as an error on the socket (asyncio's ``error_received``), one
per datagram, shortly after it. So the link tells the watch of every error (:meth:`error`), and
of every datagram it hands to the socket with the time it does (:meth:`sending`); the interval
since the previous datagram is then judged: an error in it continues a failing streak, none ends
it. A streak as long as ``fail_after_ns`` makes the link failing: its socket is to be recreated
at once, then again ``reopen_min_ns`` later, doubling up to ``reopen_max_ns``, until an interval
passes without an error.
"""

from __future__ import annotations

from typing import Literal

HealthChange = Literal["failing", "reopen", "recovered"]


class SendHealth:
    """The failing / healthy verdict of a datagram link, with its reopen schedule."""

    def __init__(self, fail_after_ns: int, reopen_min_ns: int, reopen_max_ns: int) -> None:
        self.fail_after_ns = fail_after_ns
        self.reopen_min_ns = reopen_min_ns
        self.reopen_max_ns = reopen_max_ns
        self.failing = False
        self._last_ns: int | None = None  # the last datagram handed to the current socket
        self._errors = 0  # errors since then
        self._since_ns: int | None = None  # the first datagram of the failing streak
        self._reopen_at_ns = 0
        self._delay_ns = reopen_min_ns

    @property
    def since_ns(self) -> int | None:
        """When the current streak of failed sends began (None when the last one went through)."""
        return self._since_ns

    def error(self) -> None:
        """The socket reported an error (or a send raised)."""
        self._errors += 1

    def sending(self, now_ns: int) -> HealthChange | None:
        """A datagram is handed to the socket at ``now_ns``. Returns "failing" when the streak
        reaches ``fail_after_ns`` (recreate the socket), "reopen" when another recreation is due
        while failing, "recovered" when a failing link's last datagram raised no error, else
        None."""
        change: HealthChange | None = None
        if self._last_ns is not None:
            if self._errors:
                change = self._failed_interval(now_ns)
            else:
                self._since_ns = None
                if self.failing:
                    self.failing = False
                    change = "recovered"
        self._last_ns = now_ns
        self._errors = 0
        return change

    def reopened(self) -> None:
        """A new socket: nothing sent on it yet (the streak, if any, goes on)."""
        self._last_ns = None
        self._errors = 0

    def _failed_interval(self, now_ns: int) -> HealthChange | None:
        assert self._last_ns is not None
        if self._since_ns is None:
            self._since_ns = self._last_ns
        if self.failing:
            if now_ns < self._reopen_at_ns:
                return None
            self._schedule(now_ns)
            return "reopen"
        if now_ns - self._since_ns < self.fail_after_ns:
            return None
        self.failing = True
        self._delay_ns = self.reopen_min_ns
        self._schedule(now_ns)
        return "failing"

    def _schedule(self, now_ns: int) -> None:
        self._reopen_at_ns = now_ns + self._delay_ns
        self._delay_ns = min(self._delay_ns * 2, self.reopen_max_ns)


__all__ = ["HealthChange", "SendHealth"]
