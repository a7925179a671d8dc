"""Simulator links against small UDP peers on 127.0.0.1 with ephemeral ports."""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from susano_ai.proto import (
    grSim_Packet_pb2,
    ssl_simulation_robot_control_pb2,
    ssl_simulation_robot_feedback_pb2,
)
from susano_ai.radio.backends import make_link
from susano_ai.radio.health import SendHealth
from susano_ai.radio.simlink import GrSimLink, SimProtocolLink
from susano_ai.radio.types import RobotCommand
from susano_ai.settings import RadioSettings

GUARD_S = 5.0


async def until(predicate: Callable[[], bool], guard_s: float = GUARD_S) -> None:
    """Yield to the loop until ``predicate`` holds; fail after a generous guard."""
    deadline = time.monotonic() + guard_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached within the guard time")
        await asyncio.sleep(0.001)


class Peer(asyncio.DatagramProtocol):
    """A stand-in simulator: queues what it receives, optionally answers the sender."""

    def __init__(self, reply: bytes | None = None) -> None:
        self.got: asyncio.Queue[bytes] = asyncio.Queue()
        self.reply = reply
        self.transport: Any = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        self.got.put_nowait(data)
        if self.reply is not None:
            self.transport.sendto(self.reply, addr)


@pytest.fixture
async def peer_factory() -> AsyncIterator[Any]:
    transports: list[Any] = []

    async def make(reply: bytes | None = None) -> tuple[Peer, int]:
        loop = asyncio.get_running_loop()
        transport, peer = await loop.create_datagram_endpoint(
            lambda: Peer(reply), local_addr=("127.0.0.1", 0)
        )
        transports.append(transport)
        return peer, transport.get_extra_info("sockname")[1]

    yield make
    for t in transports:
        t.close()


COMMANDS = [
    RobotCommand(1, forward=1.5, left=-0.25, angular=2.0, kick=3.0, dribbler=0.5),
    RobotCommand(2, forward=0.5, chip=2.0),
    RobotCommand(3, forward=9.0, stop=True),
    RobotCommand(4, forward=math.nan),
]


async def test_official_protocol_streams_robot_control_and_counts_errors(peer_factory: Any) -> None:
    response = ssl_simulation_robot_feedback_pb2.RobotControlResponse()
    err = response.errors.add()
    err.code = "BAD_ROBOT"
    err.message = "robot 4 is not on the field"
    peer, port = await peer_factory(response.SerializeToString())
    settings = RadioSettings(backend="sim", sim_host="127.0.0.1", sim_yellow_port=port)
    link = make_link(settings, "yellow")
    assert isinstance(link, SimProtocolLink)
    task = asyncio.create_task(link.run())
    try:
        async with asyncio.timeout(GUARD_S):
            await until(lambda: link.status().state == "open")
            for tick in range(3):
                link.send(COMMANDS, b"", tick * 16_000_000)
                data = await peer.got.get()
            await until(lambda: link.status().counters.get("responses", 0) >= 3)
    finally:
        await link.close()
        await asyncio.wait_for(task, GUARD_S)
    msg = ssl_simulation_robot_control_pb2.RobotControl.FromString(data)
    by_id = {c.id: c for c in msg.robot_commands}
    assert sorted(by_id) == [1, 2, 3, 4]
    one = by_id[1]
    assert one.move_command.WhichOneof("command") == "local_velocity"
    v = one.move_command.local_velocity
    assert (v.forward, v.left, v.angular) == (1.5, -0.25, 2.0)
    assert (one.kick_speed, one.kick_angle, one.dribbler_speed) == (3.0, 0.0, 500.0)
    assert (by_id[2].kick_speed, by_id[2].kick_angle) == (2.0, 45.0)
    for stopped in (by_id[3], by_id[4]):  # stop, and NaN made into a stop
        lv = stopped.move_command.local_velocity
        assert (lv.forward, lv.left, lv.angular, stopped.kick_speed) == (0, 0, 0, 0)
    status = link.status()
    assert status.counters["sent"] == 3
    assert status.counters["sim_errors"] == 3
    assert "BAD_ROBOT" in status.detail


async def test_official_protocol_counts_garbage_answers(peer_factory: Any) -> None:
    peer, port = await peer_factory(b"\xff\xff\xff not protobuf")
    link = SimProtocolLink(RadioSettings(), "127.0.0.1", port)
    task = asyncio.create_task(link.run())
    try:
        async with asyncio.timeout(GUARD_S):
            await until(lambda: link.status().state == "open")
            link.send(COMMANDS[:1], b"", 0)
            await peer.got.get()
            await until(lambda: link.status().counters.get("bad_responses", 0) >= 1)
    finally:
        await link.close()
        await asyncio.wait_for(task, GUARD_S)


async def test_grsim_packet(peer_factory: Any) -> None:
    peer, port = await peer_factory()
    settings = RadioSettings(backend="grsim", grsim_host="127.0.0.1", grsim_port=port)
    link = make_link(settings, "blue")
    assert isinstance(link, GrSimLink)
    link.send(COMMANDS, b"", 0)
    assert link.status().counters["dropped_down"] == 1  # not running yet: dropped, not queued
    task = asyncio.create_task(link.run())
    try:
        async with asyncio.timeout(GUARD_S):
            await until(lambda: link.status().state == "open")
            link.send(COMMANDS, b"", 2_500_000_000)
            data = await peer.got.get()
    finally:
        await link.close()
        await asyncio.wait_for(task, GUARD_S)
    assert link.status().state == "down"
    packet = grSim_Packet_pb2.grSim_Packet.FromString(data)
    cmds = packet.commands
    assert cmds.isteamyellow is False and cmds.timestamp == 2.5
    by_id = {c.id: c for c in cmds.robot_commands}
    one = by_id[1]
    assert (one.veltangent, one.velnormal, one.velangular) == (1.5, -0.25, 2.0)
    assert one.kickspeedx == 3.0 and one.kickspeedz == 0.0 and one.spinner
    two = by_id[2]
    assert two.kickspeedx == pytest.approx(2.0 / math.sqrt(2), rel=1e-6)
    assert two.kickspeedz == pytest.approx(2.0 / math.sqrt(2), rel=1e-6)
    assert by_id[3].veltangent == 0.0 and by_id[4].veltangent == 0.0


# SendHealth: the verdict on a datagram link, without I/O ---------------------------------------
MS = 1_000_000


def health() -> SendHealth:
    return SendHealth(fail_after_ns=200 * MS, reopen_min_ns=50 * MS, reopen_max_ns=200 * MS)


def test_sends_failing_for_the_timeout_make_the_link_failing_and_reopen_with_backoff() -> None:
    h = health()
    changes: list[tuple[int, str | None]] = []
    for t in range(0, 1000 * MS, 10 * MS):  # every datagram answered by an error
        changes.append((t, h.sending(t)))
        h.error()
    marks = [(t, c) for t, c in changes if c is not None]
    # The streak began with the first datagram (t=0): failing 200 ms later, then new sockets
    # 50, 100, 200, 200 ... ms apart.
    assert marks == [
        (200 * MS, "failing"),
        (250 * MS, "reopen"),
        (350 * MS, "reopen"),
        (550 * MS, "reopen"),
        (750 * MS, "reopen"),
        (950 * MS, "reopen"),
    ]
    assert h.failing and h.since_ns == 0


def test_one_datagram_without_an_error_ends_the_streak_and_recovers() -> None:
    h = health()
    for t in range(0, 150 * MS, 10 * MS):
        assert h.sending(t) is None
        h.error()
    assert h.sending(150 * MS) is None  # 150 ms of failures: not yet
    assert h.sending(160 * MS) is None  # the 150 ms datagram had no error: the streak is over
    assert h.since_ns is None
    h.error()
    for t in range(170 * MS, 360 * MS, 10 * MS):  # a new streak, from the 160 ms datagram
        assert h.sending(t) is None
        h.error()
    assert h.sending(360 * MS) == "failing" and h.since_ns == 160 * MS
    h.error()
    h.reopened()  # a new socket: its first datagram is not judged on the old one's errors
    h.error()
    assert h.sending(380 * MS) is None and h.failing
    assert h.sending(390 * MS) == "recovered"
    assert not h.failing and h.since_ns is None


@given(st.lists(st.tuples(st.integers(1, 100 * MS), st.booleans()), max_size=200))
def test_failing_exactly_when_a_streak_of_failed_sends_lasts_the_timeout(
    sends: list[tuple[int, bool]],
) -> None:
    h = health()
    now, last, since, failing = 0, None, None, False
    for dt, failed in sends:
        now += dt
        change = h.sending(now)
        if last is not None:  # the interval since the last datagram: an error in it or not
            since = (last[0] if since is None else since) if last[1] else None
        was, failing = failing, (failing or (since is not None and now - since >= 200 * MS))
        failing = failing and since is not None
        if change == "failing":
            assert not was and failing
        elif change == "recovered":
            assert was and not failing
        elif change == "reopen":
            assert was and failing
        else:
            assert was == failing
        assert h.failing == failing and h.since_ns == since
        if failed:
            h.error()
        last = (now, failed)


async def test_the_failing_time_is_radio_sim_fail_timeout_s(peer_factory: Any) -> None:
    """A port where nothing listens (a peer bound, then closed): failing at the first send
    ``sim_fail_timeout_s`` of tick time after the first failed one (here 0.1 s: the 8th)."""
    loop = asyncio.get_running_loop()
    closed = asyncio.Event()

    class Gone(asyncio.DatagramProtocol):
        def connection_lost(self, exc: Exception | None) -> None:
            closed.set()

    transport, _ = await loop.create_datagram_endpoint(Gone, local_addr=("127.0.0.1", 0))
    port = transport.get_extra_info("sockname")[1]
    transport.close()
    async with asyncio.timeout(GUARD_S):
        await closed.wait()
    link = SimProtocolLink(RadioSettings(sim_fail_timeout_s=0.1), "127.0.0.1", port)
    task = asyncio.create_task(link.run())
    states = []
    try:
        await until(lambda: link.status().state == "open")
        for tick in range(1, 9):
            before = dict(link.status().counters)
            link.send(COMMANDS, b"", tick * 16_000_000)
            states.append(link.status().state)
            # Its error, or (once failing) the new socket that takes over.
            await until(
                lambda b=before: any(
                    link.status().counters.get(k, 0) > b.get(k, 0) for k in ("send_errors", "opens")
                )
            )  # type: ignore[misc]
            await asyncio.sleep(0.002)  # pacing (the kernel's ICMP rate limit), not sync
    finally:
        await link.close()
        await asyncio.wait_for(task, GUARD_S)
    assert states == ["open"] * 7 + ["failing"]
    assert link.status().counters["failures"] == 1
