"""Simulator links against small UDP peers on 127.0.0.1 with ephemeral ports."""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import pytest

from susano_ai.proto import (
    grSim_Packet_pb2,
    ssl_simulation_robot_control_pb2,
    ssl_simulation_robot_feedback_pb2,
)
from susano_ai.radio.backends import make_link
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
