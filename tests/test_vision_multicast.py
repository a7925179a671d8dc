"""Real loopback multicast: sockets, the stamping receiver, and publisher -> tracker round trip."""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

import pytest

from susano_ai.clock import ManualClock, MonotonicClock
from susano_ai.config import load_config
from susano_ai.tracker import Tracker
from susano_ai.vision.camera import FrameBuilder, camera_grid, demo_scene
from susano_ai.vision.codec import VisionDecoder
from susano_ai.vision.frames import CameraFrame, GeometryFrame
from susano_ai.vision.multicast import (
    DatagramReceiver,
    free_udp_port,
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
    try:
        async with await DatagramReceiver.open(GROUP, port, LOOPBACK, clock) as receiver:
            sender.sendto(b"one", (GROUP, port))
            assert await asyncio.wait_for(receiver.get(), TIMEOUT) == (1000, b"one")
            clock.advance(5)
            sender.sendto(b"two", (GROUP, port))
            assert await asyncio.wait_for(receiver.get(), TIMEOUT) == (1005, b"two")
    finally:
        sender.close()


async def test_a_full_queue_drops_the_oldest() -> None:
    port = free_udp_port()
    sender = open_multicast_sender(LOOPBACK)
    try:
        async with await DatagramReceiver.open(GROUP, port, LOOPBACK, ManualClock(), 3) as receiver:
            for i in range(6):
                sender.sendto(bytes([i]), (GROUP, port))
            # the last datagram sent is the last one in the queue once all have arrived
            await asyncio.wait_for(receiver.wait_received(6), TIMEOUT)
            assert [data for _, data in receiver.drain()] == [b"\x03", b"\x04", b"\x05"]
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
                    t, data = await receiver.get()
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
