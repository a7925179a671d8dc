"""A sender's clock: properties of the least-delay estimate, the plausibility check, the
re-synchronisation and the stamps (susano_ai/sourceclock.py)."""

from __future__ import annotations

from hypothesis import example, given, settings
from hypothesis import strategies as st

from susano_ai.sourceclock import IMPLAUSIBLE, OK, ClockLimits, SourceClock

MS = 1_000_000
PERIOD = 16_666_667
LIMITS = ClockLimits()  # 20 ms early, 1 s late, 5 to re-synchronise, a 2 s window
JITTER = 10 * MS

delays = st.lists(st.integers(0, JITTER), min_size=1, max_size=150)


def _feed(clock: SourceClock, t_src: int, t_recv: int) -> str:
    verdict = clock.check(t_src, t_recv)
    if verdict == OK:
        clock.accept(t_src, t_recv)
    elif clock.suspect(t_src, t_recv):
        return "restart"
    return verdict


@settings(max_examples=200, deadline=None)
@given(delays, st.integers(-(10**18), 10**18), st.integers(0, 10**15))
def test_a_feed_with_jitter_keeps_its_receive_times(
    jitter: list[int], src0: int, recv0: int
) -> None:
    clock = SourceClock(LIMITS)
    for k, d in enumerate(jitter):
        t_src, t_recv = src0 + k * PERIOD, recv0 + k * PERIOD + d
        assert _feed(clock, t_src, t_recv) == OK
        assert clock.stamp(t_src, t_recv, JITTER) == t_recv


@settings(max_examples=200, deadline=None)
@given(
    delays,
    st.sets(st.integers(1, 149)),
    st.one_of(st.integers(2 * 10**9, 10**19), st.integers(-(10**19), -30 * MS)),
)
def test_isolated_implausible_times_are_rejected_and_move_nothing(
    jitter: list[int], spoofed: set[int], error: int
) -> None:
    clock = SourceClock(LIMITS)
    offset = None
    for k, d in enumerate(jitter):
        t_src, t_recv = k * PERIOD, 10**12 + k * PERIOD + d
        if k in spoofed and k - 1 not in spoofed:
            assert _feed(clock, t_src - error, t_recv) == IMPLAUSIBLE
            assert clock.offset_ns == offset
        assert _feed(clock, t_src, t_recv) == OK
        assert clock.stamp(t_src, t_recv, JITTER) == t_recv
        offset = clock.offset_ns


@settings(max_examples=200, deadline=None)
@given(delays, st.integers(-(10**18), 10**18), st.integers(1, 8))
def test_a_restarted_clock_is_followed_after_reset_count(
    jitter: list[int], new_src0: int, reset_count: int
) -> None:
    clock = SourceClock(ClockLimits(reset_count=reset_count))
    for k in range(10):
        assert _feed(clock, 10**15 + k * PERIOD, k * PERIOD) == OK
    verdicts = []
    for k, d in enumerate(jitter, start=10):
        t_src, t_recv = new_src0 + k * PERIOD, k * PERIOD + d
        verdicts.append(_feed(clock, t_src, t_recv))
        if verdicts[-1] != IMPLAUSIBLE:
            assert clock.stamp(t_src, t_recv, JITTER) == t_recv
    if abs(new_src0 - 10**15) < 2 * 10**9:  # a jump within the limits: as if nothing happened
        return
    n = min(len(jitter), reset_count - 1)
    assert verdicts[:n] == [IMPLAUSIBLE] * n
    assert verdicts[n:] == (["restart"] + [OK] * len(jitter))[: len(jitter) - n]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 900 * MS), min_size=1, max_size=100))
@example([1] * 40)  # the first, least delayed frame leaves the 0.5 s window
def test_stamps_are_never_later_than_the_receive_time_nor_earlier_than_the_clock(
    extra_delays: list[int],
) -> None:
    clock = SourceClock(LIMITS)
    assert _feed(clock, 0, 5 * MS) == OK  # the least delay: 5 ms, until it leaves the window
    seen: list[tuple[int, int]] = [(0, 5 * MS)]  # (sender time, delay)
    for k, d in enumerate(extra_delays, start=1):
        t_src = k * PERIOD
        t_recv = t_src + 5 * MS + d
        assert _feed(clock, t_src, t_recv) == OK
        seen.append((t_src, t_recv - t_src))
        least = min(delay for t, delay in seen if t >= t_src - LIMITS.window_ns)
        stamp = clock.stamp(t_src, t_recv, JITTER)
        assert t_src + 5 * MS <= stamp <= t_recv
        assert stamp == min(t_recv, t_src + least + JITTER)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.5, 1.0), st.lists(st.integers(0, 2 * MS), min_size=200, max_size=200))
def test_a_slower_sender_clock_is_stamped_at_most_its_slowness_times_the_window_late(
    rate: float, jitter: list[int]
) -> None:
    """A simulator running at ``rate`` of real time: its frames fall behind the least delay of the
    last 0.5 s of its clock by at most (1 / rate - 1) x 0.5 s, and are never rejected."""
    clock = SourceClock(LIMITS)
    bound = max(0.0, (1.0 / rate - 1.0) * LIMITS.window_ns - JITTER) + PERIOD / rate + 2 * MS
    for k, d in enumerate(jitter):
        t_src, t_recv = k * PERIOD, round(k * PERIOD / rate) + d
        assert _feed(clock, t_src, t_recv) == OK
        assert 0 <= t_recv - clock.stamp(t_src, t_recv, JITTER) <= bound
