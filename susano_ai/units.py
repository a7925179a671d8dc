"""Durations at the boundaries: settings say milliseconds or seconds (floats), the code counts
integer nanoseconds. Every conversion goes through here, so each rounds the same way."""

from __future__ import annotations

NS_PER_US = 1_000
NS_PER_MS = 1_000_000
NS_PER_S = 1_000_000_000


def us_to_ns(us: float) -> int:
    """Microseconds to integer nanoseconds, rounded to the nearest."""
    return round(us * NS_PER_US)


def ms_to_ns(ms: float) -> int:
    """Milliseconds to integer nanoseconds, rounded to the nearest."""
    return round(ms * NS_PER_MS)


def s_to_ns(seconds: float) -> int:
    """Seconds to integer nanoseconds, rounded to the nearest."""
    return round(seconds * NS_PER_S)
