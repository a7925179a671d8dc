"""Finding 2 (the receive-time part): a datagram's receive time is when the kernel received it,
not when the loop got round to reading it.

The loop is held on purpose (this coroutine does not await) while datagram A arrives and, 100 ms
later, B; then the reader drains both at once. Stamped at the read they would get nearly the same
time (what the finding saw after a 200-300 ms stall); with the kernel's receive times (Linux,
SO_TIMESTAMPNS) they keep their arrival times, about 100 ms apart, both well before the read.
The 100 ms ``time.sleep`` is the fault being simulated (a stalled loop), not synchronisation.
"""

from __future__ import annotations

import asyncio
import sys
import time

import pytest

from susano_ai.clock import MonotonicClock
from susano_ai.vision.multicast import DatagramReceiver, free_udp_port, open_multicast_sender

GROUP = "224.5.23.2"
LOOPBACK = "127.0.0.1"
TIMEOUT = 10.0
GAP_S = 0.1
MS = 1_000_000

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="kernel receive times: Linux only"
)


async def test_a_backlog_read_after_a_stall_keeps_its_arrival_times() -> None:
    port = free_udp_port()
    clock = MonotonicClock()
    sender = open_multicast_sender(LOOPBACK)
    try:
        async with await DatagramReceiver.open(GROUP, port, LOOPBACK, clock) as receiver:
            # The stall: the loop cannot run the reader while A and B arrive.
            sender.sendto(b"A", (GROUP, port))
            time.sleep(GAP_S)
            sender.sendto(b"B", (GROUP, port))
            time.sleep(GAP_S)
            read_from = clock.now_ns()
            a = await asyncio.wait_for(receiver.get(), TIMEOUT)
            b = await asyncio.wait_for(receiver.get(), TIMEOUT)
    finally:
        sender.close()
    assert (a[1], b[1]) == (b"A", b"B")
    assert b[0] - a[0] >= 80 * MS, f"A and B stamped {(b[0] - a[0]) / MS:.3f} ms apart"
    assert read_from - a[0] >= 160 * MS  # A arrived at least 200 ms before the read
    assert a[0] <= b[0] <= clock.now_ns()
