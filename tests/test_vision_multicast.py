"""Real loopback multicast: sockets, the stamping receiver, and publisher -> tracker round trip."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from susano_ai.clock import ManualClock, MonotonicClock
from susano_ai.config import load_config
from susano_ai.tracker import Tracker
from susano_ai.vision.camera import FrameBuilder, camera_grid, demo_scene
from susano_ai.vision.codec import VisionDecoder
from susano_ai.vision.frames import CameraFrame, GeometryFrame
from susano_ai.vision.multicast import (
    Datagram,
    DatagramReceiver,
    KernelClock,
    ReceiveCounters,
    free_udp_port,
    kernel_stamps_available,
    open_multicast_receiver,
    open_multicast_sender,
)
from susano_ai.vision.publisher import VisionPublisher

GROUP = "224.5.23.2"
LOOPBACK = "127.0.0.1"
TIMEOUT = 10.0
CFG = load_config([Path(__file__).resolve().parents[1] / "config" / "sim.toml"])


async def test_datagrams_arrive_stamped_with_the_injected_clock() -> None:
    port = free_udp_port()
    clock = ManualClock(1000)
    sender = open_multicast_sender(LOOPBACK)
    sender.bind((LOOPBACK, 0))
    who = "{}:{}".format(*sender.getsockname())
    try:
        receiver = await DatagramReceiver.open(GROUP, port, LOOPBACK, clock, kernel_time=False)
        async with receiver:
            sender.sendto(b"one", (GROUP, port))
            assert await asyncio.wait_for(receiver.get(), TIMEOUT) == (1000, b"one", who)
            clock.advance(5)
            sender.sendto(b"two", (GROUP, port))
            assert await asyncio.wait_for(receiver.get(), TIMEOUT) == Datagram(1005, b"two", who)
            assert receiver.counters() == {
                **ReceiveCounters().as_dict(),
                "received": 2,
                "read_stamped": 2,
            }
    finally:
        sender.close()


async def test_a_tick_drains_what_arrived_up_to_its_time_and_nothing_later() -> None:
    port = free_udp_port()
    clock = ManualClock(1000)
    sender = open_multicast_sender(LOOPBACK)
    try:
        receiver = await DatagramReceiver.open(GROUP, port, LOOPBACK, clock, kernel_time=False)
        async with receiver:
            sender.sendto(b"A", (GROUP, port))
            await asyncio.wait_for(receiver.wait_received(1), TIMEOUT)
            assert receiver.drain(999) == []  # A came at 1000: not yet
            clock.set(2000)
            sender.sendto(b"B", (GROUP, port))  # the loop has not read it: the drain does
            assert [(t, d) for t, d, _ in receiver.drain(2000)] == [(1000, b"A"), (2000, b"B")]
            sender.sendto(b"C", (GROUP, port))  # read at 2000, after the tick at 2000 drained
            await asyncio.wait_for(receiver.wait_received(3), TIMEOUT)
            assert receiver.drain(2000) == []
            assert [(t, d) for t, d, _ in receiver.drain(2001)] == [(2001, b"C")]
    finally:
        sender.close()


@pytest.mark.skipif(not kernel_stamps_available(), reason="kernel receive times: Linux only")
async def test_kernel_receive_times_are_on_the_clock_and_never_after_the_read() -> None:
    port = free_udp_port()
    clock = MonotonicClock()
    sender = open_multicast_sender(LOOPBACK)
    try:
        async with await DatagramReceiver.open(GROUP, port, LOOPBACK, clock) as receiver:
            assert receiver.kernel_timestamps
            before = clock.now_ns()
            sender.sendto(b"one", (GROUP, port))
            t, data, _ = await asyncio.wait_for(receiver.get(), TIMEOUT)
            after = clock.now_ns()
            assert data == b"one" and before - 5_000_000 <= t <= after
            counts = receiver.counters()
            assert counts["kernel_timestamps"] == 1 and counts["read_stamped"] == 0
    finally:
        sender.close()


class StepClock:
    """A clock and a realtime source that move only when read: each read adds ``step``."""

    def __init__(self, start: int, step: int) -> None:
        self.t = start
        self.step = step

    def now_ns(self) -> int:
        self.t += self.step
        return self.t


def test_the_kernel_clock_offset_and_its_error_bound() -> None:
    clock = StepClock(1_000, 10)
    realtime = StepClock(5_000_000_000, 7)
    kc = KernelClock(clock, realtime.now_ns)
    # realtime r0, clock c, realtime r1: offset = c - (r0 + r1) / 2, error half the span
    assert kc.error_ns == 7 // 2 + 1
    assert abs((clock.t - kc.offset_ns) - realtime.t) < 100
    assert kc.stamp(realtime.t, clock.t + 10**9) == realtime.t + kc.offset_ns
    assert kc.stamp(realtime.t + 10**9, clock.t) == clock.t  # never after the read time
    measured = kc.measurements
    kc.maybe_measure(kc.measured_ns + 10)
    assert kc.measurements == measured
    kc.maybe_measure(kc.measured_ns + 1_000_000_000)
    assert kc.measurements == measured + 1


@given(
    st.integers(0, 2**62),
    st.integers(-(2**61), 2**61),
    st.integers(0, 2**62),
)
def test_a_kernel_stamp_is_never_after_its_read_time(kernel: int, offset: int, read: int) -> None:
    kc = KernelClock(ManualClock(0), lambda: 0)
    kc.offset_ns = offset
    assert kc.stamp(kernel, read) <= read


def test_the_counters_name_every_field() -> None:
    assert list(ReceiveCounters().as_dict()) == [
        f.name for f in dataclasses.fields(ReceiveCounters)
    ]


async def test_a_closed_receiver_ends_a_waiting_get() -> None:
    receiver = await DatagramReceiver.open(GROUP, free_udp_port(), LOOPBACK, ManualClock())
    waiting = asyncio.create_task(receiver.get())
    await asyncio.sleep(0)
    receiver.close()
    with pytest.raises(OSError, match="closed"):
        await asyncio.wait_for(waiting, TIMEOUT)
    await asyncio.wait_for(receiver.run(), TIMEOUT)  # closed without an error: run returns


async def test_a_full_queue_drops_the_oldest() -> None:
    port = free_udp_port()
    sender = open_multicast_sender(LOOPBACK)
    try:
        async with await DatagramReceiver.open(GROUP, port, LOOPBACK, ManualClock(), 3) as receiver:
            for i in range(6):
                sender.sendto(bytes([i]), (GROUP, port))
            # the last datagram sent is the last one in the queue once all have arrived
            await asyncio.wait_for(receiver.wait_received(6), TIMEOUT)
            assert [d.data for d in receiver.drain()] == [b"\x03", b"\x04", b"\x05"]
            assert receiver.dropped == 3
    finally:
        sender.close()


def test_bad_addresses_are_clear_errors() -> None:
    with pytest.raises(OSError, match="not a multicast group"):
        open_multicast_receiver("10.0.0.1", free_udp_port(), LOOPBACK)
    with pytest.raises(OSError, match="interface address 'nope'"):
        open_multicast_receiver(GROUP, free_udp_port(), "nope")
    with pytest.raises(OSError, match=r"224\.5\.23\.2:\d+ on interface 192\.0\.2\.1"):
        open_multicast_receiver(GROUP, free_udp_port(), "192.0.2.1")  # not this machine's


def test_two_receivers_can_share_a_port() -> None:
    port = free_udp_port()
    a = open_multicast_receiver(GROUP, port, LOOPBACK)
    b = open_multicast_receiver(GROUP, port, LOOPBACK)
    a.close()
    b.close()


def test_camera_grid_covers_the_field_with_overlap() -> None:
    cams = camera_grid(CFG.geometry, 4, 400.0)
    area = CFG.geometry.outer_area()
    for x in range(int(area.x_min), int(area.x_max) + 1, 250):
        for y in range(int(area.y_min), int(area.y_max) + 1, 250):
            assert any(c.sees(x, y) for c in cams)
    assert sum(c.sees(0.0, 0.0) for c in cams) == 4
    assert sum(c.sees(150.0, 2000.0) for c in cams) == 2
    assert sum(c.sees(-3000.0, -2000.0) for c in cams) == 1
    assert len(camera_grid(CFG.geometry, 8)) == 8 and len(camera_grid(CFG.geometry, 3)) == 3


async def test_publisher_to_tracker_round_trip() -> None:
    port = free_udp_port()
    clock = MonotonicClock()
    decoder = VisionDecoder(CFG.geometry)
    tracker = Tracker(CFG.team, CFG.tracker, CFG.geometry)
    publisher = VisionPublisher(
        FrameBuilder(CFG.geometry, seed=3),
        demo_scene,
        clock,
        group=GROUP,
        port=port,
        interface=LOOPBACK,
        rate_hz=60.0,
    )
    async with await DatagramReceiver.open(GROUP, port, LOOPBACK, clock) as receiver:
        task = asyncio.create_task(publisher.run())
        try:
            cameras: set[int] = set()
            geometry = 0

            async def until_tracked() -> None:
                nonlocal geometry
                while True:
                    t, data, _sender = await receiver.get()
                    for f in decoder.decode(data, t):
                        if isinstance(f, CameraFrame):
                            cameras.add(f.camera_id)
                            tracker.update(f)
                        elif isinstance(f, GeometryFrame):
                            geometry += 1
                            tracker.update_geometry(f)
                    world = tracker.predict(clock.now_ns())
                    complete = len(world.own) == 6 and len(world.opponents) == 6
                    if complete and world.ball and decoder.accepted["detection"] >= 40:
                        return

            await asyncio.wait_for(until_tracked(), TIMEOUT)
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
    assert cameras == {0, 1, 2, 3} and geometry >= 1
    assert sum(decoder.rejections.values()) == 0
    assert tracker.predict(clock.now_ns()).field.penalty_width == CFG.geometry.penalty_width
    assert publisher.send_errors == 0 and publisher.sent >= 40
