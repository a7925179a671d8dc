"""Simulator links: the official SSL simulation protocol and grSim's legacy command packet.

Both take the tick's commands (not the radio payload) and stream one UDP datagram per tick.

- :class:`SimProtocolLink`: ``RobotControl`` with a ``MoveLocalVelocity`` per robot to UDP 10301
  (blue) or 10302 (yellow); the simulator answers ``RobotControlResponse`` to the sender, whose
  errors are counted (``sim_errors``, last one in ``detail``).
- :class:`GrSimLink`: ``grSim_Packet`` with ``grSim_Commands`` to UDP 20011 (veltangent = forward,
  velnormal = left, velangular = angular); grSim answers nothing.

A command with a non-finite field, or with ``stop`` set, is sent as zero velocity, no kick.

Health: every send failing (the ICMP errors of a port where nothing listens) for
``radio.sim_fail_timeout_s`` makes the link ``failing`` (logged once), and its socket is recreated
(at once, then with the reopen backoff) until a datagram goes out without an error again (logged
once as recovered). The verdict is :class:`susano_ai.radio.health.SendHealth`'s, at send time,
on the tick's ``now_ns``.
"""

from __future__ import annotations

import asyncio
import math
from collections import Counter
from collections.abc import Sequence
from typing import Any

import structlog
from google.protobuf.message import DecodeError

from susano_ai.proto import (
    grSim_Packet_pb2,
    ssl_simulation_robot_control_pb2,
    ssl_simulation_robot_feedback_pb2,
)
from susano_ai.radio.health import HealthChange, SendHealth
from susano_ai.radio.types import LinkStatus, RobotCommand
from susano_ai.settings import RadioSettings
from susano_ai.units import s_to_ns


def safe_command(command: RobotCommand) -> RobotCommand:
    """The command itself, or a halt when it asks to stop or holds NaN / infinity."""
    values = (
        command.forward,
        command.left,
        command.angular,
        command.kick,
        command.chip,
        command.dribbler,
    )
    if command.stop or not all(math.isfinite(v) for v in values):
        return RobotCommand.halt(command.id)
    return command


def robot_control(commands: Sequence[RobotCommand], settings: RadioSettings) -> bytes:
    """A serialised ``RobotControl`` for the official simulation protocol."""
    msg = ssl_simulation_robot_control_pb2.RobotControl()
    for raw in commands:
        c = safe_command(raw)
        rc = msg.robot_commands.add()
        rc.id = c.id
        local = rc.move_command.local_velocity
        local.forward = c.forward
        local.left = c.left
        local.angular = c.angular
        if c.chip > 0.0:
            rc.kick_speed = c.chip
            rc.kick_angle = settings.chip_angle_deg
        else:
            rc.kick_speed = max(c.kick, 0.0)
            rc.kick_angle = 0.0
        rc.dribbler_speed = min(max(c.dribbler, 0.0), 1.0) * settings.dribbler_max_rpm
    return msg.SerializeToString()


def grsim_packet(
    commands: Sequence[RobotCommand], yellow: bool, now_ns: int, settings: RadioSettings
) -> bytes:
    """A serialised ``grSim_Packet`` carrying ``grSim_Commands``."""
    packet = grSim_Packet_pb2.grSim_Packet()
    cmds = packet.commands
    cmds.timestamp = now_ns / 1e9
    cmds.isteamyellow = yellow
    angle = math.radians(settings.chip_angle_deg)
    for raw in commands:
        c = safe_command(raw)
        rc = cmds.robot_commands.add()
        rc.id = c.id
        if c.chip > 0.0:
            rc.kickspeedx = c.chip * math.cos(angle)
            rc.kickspeedz = c.chip * math.sin(angle)
        else:
            rc.kickspeedx = max(c.kick, 0.0)
            rc.kickspeedz = 0.0
        rc.veltangent = c.forward
        rc.velnormal = c.left
        rc.velangular = c.angular
        rc.spinner = c.dribbler > 0.0
        rc.wheelsspeed = False
    return packet.SerializeToString()


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, link: _UdpLink) -> None:
        self.link = link
        self.transport: Any = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        self.link._on_datagram(data)

    def error_received(self, exc: Exception) -> None:
        self.link._counters["send_errors"] += 1
        self.link._detail = f"UDP error: {exc}"
        self.link._health.error()

    def connection_lost(self, exc: Exception | None) -> None:
        if self.link._transport is self.transport:  # not a replaced socket's late callback
            self.link._transport = None


class _UdpLink:
    backend = "udp"

    def __init__(self, settings: RadioSettings, host: str, port: int, log: Any = None) -> None:
        self.settings = settings
        self.host = host
        self.port = port
        self._log = log if log is not None else structlog.get_logger("radio")
        self._counters: Counter[str] = Counter()
        self._transport: Any = None
        self._detail = ""
        self._closing = False
        self._reopen_due = False
        self._wake = asyncio.Event()  # close() or a reopen asked for
        self._health = SendHealth(
            s_to_ns(settings.sim_fail_timeout_s),
            s_to_ns(settings.reopen_min_s),
            s_to_ns(settings.reopen_max_s),
        )

    def _encode(self, commands: Sequence[RobotCommand], now_ns: int) -> bytes:
        raise NotImplementedError

    def _on_datagram(self, data: bytes) -> None:
        self._counters["rx_unexpected"] += 1

    def send(self, commands: Sequence[RobotCommand], frames: Sequence[bytes], now_ns: int) -> None:
        transport = self._transport
        if transport is None:
            self._counters["dropped_down"] += 1
            return
        if transport.get_write_buffer_size() > 0:
            # The socket did not take the last datagram: drop this one rather than queue it.
            self._counters["dropped_busy"] += 1
            return
        change = self._health.sending(now_ns)
        if change is not None:
            self._on_health(change)
        try:
            transport.sendto(self._encode(commands, now_ns))
        except (OSError, ValueError) as exc:
            self._counters["send_errors"] += 1
            self._detail = str(exc)
            self._health.error()
            return
        self._counters["sent"] += 1

    def _on_health(self, change: HealthChange) -> None:
        where = {"backend": self.backend, "host": self.host, "port": self.port}
        if change == "recovered":
            self._log.info("sim link recovered", **where)
            return
        if change == "failing":
            self._counters["failures"] += 1
            self._log.warning(
                "sim link failing",
                **where,
                error=self._detail,
                failing_for_s=self.settings.sim_fail_timeout_s,
            )
        self._reopen_due = True  # "failing" and "reopen": recreate the socket
        self._wake.set()

    def status(self) -> LinkStatus:
        if self._health.failing:
            state = "failing"
        else:
            state = "open" if self._transport is not None else "down"
        return LinkStatus(self.backend, state, dict(self._counters), self._detail)

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        first = True
        while not self._closing:
            transport, _ = await loop.create_datagram_endpoint(
                lambda: _Datagrams(self), remote_addr=(self.host, self.port)
            )
            self._transport = transport
            self._health.reopened()
            self._counters["opens"] += 1
            log = self._log.info if first else self._log.debug
            log("sim link open", backend=self.backend, host=self.host, port=self.port)
            first = False
            try:
                while not (self._closing or self._reopen_due):
                    await self._wake.wait()
                    self._wake.clear()
            finally:
                self._reopen_due = False
                if self._transport is transport:
                    self._transport = None
                transport.close()

    async def close(self) -> None:
        self._closing = True
        self._wake.set()
        transport, self._transport = self._transport, None
        if transport is not None:
            transport.close()


class SimProtocolLink(_UdpLink):
    """The official simulation protocol (ER-Force simulator and others)."""

    backend = "sim"

    def _encode(self, commands: Sequence[RobotCommand], now_ns: int) -> bytes:
        return robot_control(commands, self.settings)

    def _on_datagram(self, data: bytes) -> None:
        response = ssl_simulation_robot_feedback_pb2.RobotControlResponse()
        try:
            response.ParseFromString(data)
        except DecodeError:
            self._counters["bad_responses"] += 1
            return
        self._counters["responses"] += 1
        if response.errors:
            self._counters["sim_errors"] += len(response.errors)
            last = response.errors[-1]
            self._detail = f"simulator error {last.code}: {last.message}"


class GrSimLink(_UdpLink):
    """grSim's legacy command packet."""

    backend = "grsim"

    def __init__(self, settings: RadioSettings, yellow: bool, log: Any = None) -> None:
        super().__init__(settings, settings.grsim_host, settings.grsim_port, log=log)
        self.yellow = yellow

    def _encode(self, commands: Sequence[RobotCommand], now_ns: int) -> bytes:
        return grsim_packet(commands, self.yellow, now_ns, self.settings)


__all__ = ["GrSimLink", "SimProtocolLink", "grsim_packet", "robot_control", "safe_command"]
