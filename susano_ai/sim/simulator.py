"""The simulator's asyncio edges around :class:`SimulatorCore` (thin: bytes in, bytes out).

- Radio in: the XBee emulator on a pseudo-terminal (``susano_ai.radio.emulator``); its slave
  path is written to ``sim.xbee_port_file`` for the daemon (``radio.port_file``) and exposed as
  :attr:`Simulator.xbee_port`. Every RF payload goes to ``core.receive_radio``.
- Simulation protocol in: UDP ``sim.control_port`` (SimulatorCommand -> SimulatorResponse),
  ``sim.blue_port`` / ``sim.yellow_port`` (RobotControl -> RobotControlResponse), bound on
  ``sim.host``; each answer goes back to the sender. A port of 0 binds an ephemeral one
  (:attr:`Simulator.ports` says which).
- Vision out: the core's packets, when due, on multicast ``sim.vision_group:sim.vision_port``
  out of ``sim.vision_interface``.
- Ground truth out (optional): JSON lines, one per contact and ``sim.truth_hz`` pose lines,
  and with a referee one per match event (goal, out, foul, card, placement, stage).
- Referee out (optional, ``--referee``): the game controller of ``susano_ai.sim.referee``,
  stepped after every slice; its ``Referee`` packets go to multicast
  ``referee.group:referee.port`` out of ``sim.vision_interface``. An optional built-in
  opponent (``susano_ai.sim.baseline``) drives the other team every ``tick.period_ms``.

The core runs at ``speed`` times real time (``sim.speed``, ``--speed``, or a SimulatorCommand's
``simulation_speed``), stepped in slices of at most 2 ms of simulated time between yields to the
event loop, so that inputs are stamped with a simulated time within one slice of their arrival.
Started and stopped explicitly; :meth:`run` does both.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any, cast

from ..clock import Clock, MonotonicClock
from ..radio.emulator import RfPayload, XBeeEmulator
from ..settings import TeamColor
from ..units import ms_to_ns, s_to_ns
from ..vision.multicast import open_multicast_sender
from .baseline import Baseline
from .core import SimulatorCore
from .referee import MatchEvent, MatchReferee

SLICE_NS = 2_000_000


class _Udp(asyncio.DatagramProtocol):
    def __init__(
        self, handle: Callable[[bytes], bytes], owner: Simulator, sock: socket.socket
    ) -> None:
        self.handle = handle
        self.owner = owner
        self.sock = sock  # for empty answers, which asyncio's transports do not send
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self.owner.catch_up()
        try:
            answer = self.handle(data)
        except Exception:  # a bug must not stop the simulator; the sender gets no answer
            self.owner.udp_errors += 1
            return
        with contextlib.suppress(OSError):
            if not answer:  # e.g. a SimulatorResponse without errors
                self.sock.sendto(answer, addr)
            elif self.transport is not None:
                self.transport.sendto(answer, addr)

    def error_received(self, exc: Exception) -> None:
        self.owner.udp_errors += 1


class TruthWriter:
    """Ground truth as JSON lines: ``{"t": s, "contact": {...}}`` per contact and
    ``{"t": s, "robots": [...], "ball": ...}`` at ``hz``; a ``{"summary": ...}`` line at the end."""

    def __init__(self, path: Path, hz: float) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.fh: IO[str] = path.open("w", encoding="utf-8")
        self.period_ns = round(1e9 / hz) if hz > 0 else 0
        self.next_ns = 0
        self.contacts_written = 0
        self.events_written = 0

    def write_events(self, events: list[MatchEvent]) -> None:
        """One line per referee event: ``{"t": s, "event": {...}}``."""
        for ev in events:
            self.fh.write(json.dumps({"t": round(ev.t_ns * 1e-9, 6), "event": ev.as_json()}) + "\n")
            self.events_written += 1

    def write(self, core: SimulatorCore) -> None:
        contacts = core.contacts
        for c in contacts[self.contacts_written :]:
            item = {
                "a": list(c.a),
                "b": list(c.b),
                "speed": round(c.speed, 4),
                "distance_mm": round(c.distance_mm, 2),
            }
            self.fh.write(json.dumps({"t": c.t_ns * 1e-9, "contact": item}) + "\n")
        self.contacts_written = len(contacts)
        if self.period_ns and core.t_ns >= self.next_ns:
            self.next_ns = core.t_ns + self.period_ns
            robots = [
                {
                    "color": p.color,
                    "id": p.id,
                    "x": round(p.x, 2),
                    "y": round(p.y, 2),
                    "theta": round(p.theta, 4),
                    "vx": round(p.vx, 4),
                    "vy": round(p.vy, 4),
                }
                for p in core.poses()
            ]
            ball = core.ball()
            line = {
                "t": round(core.t_ns * 1e-9, 6),
                "robots": robots,
                "ball": None if ball is None else {"x": round(ball[0], 2), "y": round(ball[1], 2)},
            }
            self.fh.write(json.dumps(line) + "\n")

    def close(self, summary: dict[str, Any]) -> None:
        self.fh.write(json.dumps({"summary": summary}) + "\n")
        self.fh.close()


class Simulator:
    """The running simulator: ``await start()``, ``await run_for(...)`` / ``await serve()``,
    ``await stop()``; or ``await run(duration_s)`` for all of it."""

    def __init__(
        self,
        core: SimulatorCore,
        *,
        clock: Clock | None = None,
        speed: float | None = None,
        truth_path: Path | None = None,
        referee: MatchReferee | None = None,
        opponent: Baseline | None = None,
        on_match_end: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        self.core = core
        self.referee = referee
        self.opponent = opponent
        self.on_match_end = on_match_end
        self._match_over = False
        self.referee_sent = 0
        self.referee_errors = 0
        self._referee_sock: socket.socket | None = None
        self._opponent_period_ns = ms_to_ns(core.config.tick.period_ms)
        self._next_opponent_ns = 0
        self.sim = core.config.sim
        self.clock = clock or MonotonicClock()
        self.speed = speed if speed is not None else self.sim.speed
        self.truth_path = truth_path
        self.emulator = XBeeEmulator(
            api_mode=core.config.radio.api_mode,
            on_rf=self._on_rf,
            port_file=Path(self.sim.xbee_port_file) if self.sim.xbee_port_file else None,
        )
        self.ports: dict[str, int] = {}
        self.udp_errors = 0
        self.vision_sent = 0
        self.vision_errors = 0
        self._transports: list[asyncio.DatagramTransport] = []
        self._vision_sock: socket.socket | None = None
        self._truth: TruthWriter | None = None
        self._stop = asyncio.Event()
        self._anchor_wall = 0
        self._anchor_sim = 0
        self._started = False

    @property
    def xbee_port(self) -> str:
        return self.emulator.port

    # -- lifecycle -------------------------------------------------------------------------

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            if self.emulator.port_file is not None:
                self.emulator.port_file.parent.mkdir(parents=True, exist_ok=True)
            await self.emulator.start()
            sim = self.sim
            endpoints: list[tuple[str, int, Callable[[bytes], bytes]]] = [
                ("control", sim.control_port, self.core.handle_simulator_command),
                ("blue", sim.blue_port, self._robot_control("blue")),
                ("yellow", sim.yellow_port, self._robot_control("yellow")),
            ]
            for name, port, handle in endpoints:
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                try:
                    sock.bind((sim.host, port))
                    sock.setblocking(False)
                except OSError as exc:
                    sock.close()
                    raise OSError(
                        exc.errno, f"simulator {name} port {sim.host}:{port}: {exc.strerror}"
                    ) from None
                transport, _ = await loop.create_datagram_endpoint(
                    lambda h=handle, s=sock: _Udp(h, self, s),  # type: ignore[misc]
                    sock=sock,
                )
                self._transports.append(transport)
                self.ports[name] = transport.get_extra_info("sockname")[1]
            self._vision_sock = open_multicast_sender(sim.vision_interface, ttl=1, loop=True)
            if self.referee is not None:
                self._referee_sock = open_multicast_sender(sim.vision_interface, ttl=1, loop=True)
            if self.truth_path is not None:
                self._truth = TruthWriter(self.truth_path, sim.truth_hz)
        except BaseException:
            await self.stop()
            raise
        self._anchor()
        self._started = True

    async def stop(self) -> None:
        self._stop.set()
        for transport in self._transports:
            transport.close()
        self._transports.clear()
        if self._vision_sock is not None:
            self._vision_sock.close()
            self._vision_sock = None
        if self._referee_sock is not None:
            self._referee_sock.close()
            self._referee_sock = None
        await self.emulator.stop()
        port_file = self.emulator.port_file
        if self._started and port_file is not None:
            with contextlib.suppress(OSError):
                port_file.unlink()  # the path it names is gone with the emulator
        if self._truth is not None:
            self._truth.close(self.summary())
            self._truth = None
        self._started = False

    def request_stop(self) -> None:
        """Ask :meth:`serve` to return (signal handlers call this)."""
        self._stop.set()

    async def run(self, duration_s: float | None = None) -> None:
        await self.start()
        try:
            await self.serve(duration_s)
        finally:
            await self.stop()

    # -- running ---------------------------------------------------------------------------

    def _anchor(self) -> None:
        self._anchor_wall = self.clock.now_ns()
        self._anchor_sim = self.core.t_ns

    def _sim_target(self) -> int:
        elapsed = self.clock.now_ns() - self._anchor_wall
        return self._anchor_sim + round(elapsed * self.speed)

    def catch_up(self) -> None:
        """Bring the core to the present (within a physics step) before an input is applied;
        at most one slice, so a callback never runs long."""
        target = min(self._sim_target(), self.core.t_ns + SLICE_NS)
        self.core.run_until(target)

    async def serve(self, duration_s: float | None = None) -> None:
        """Run the world until ``duration_s`` of simulated time has passed (None: until
        :meth:`request_stop`)."""
        end = None if duration_s is None else self.core.t_ns + s_to_ns(duration_s)
        self._anchor()
        while not self._stop.is_set():
            requested = self.core.requested_speed
            if requested is not None:
                self.core.requested_speed = None
                self.speed = requested
                self._anchor()
            target = self._sim_target()
            if end is not None:
                target = min(target, end)
            self.core.run_until(min(target, self.core.t_ns + SLICE_NS))
            self._flush()
            if end is not None and self.core.t_ns + self.core.dt_ns > end:
                break
            behind = self._sim_target() - self.core.t_ns
            if behind >= SLICE_NS:
                await asyncio.sleep(0)  # behind real time: let inputs in, then go on
                continue
            wait_sim = max(self.core.dt_ns, SLICE_NS - max(0, behind))
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._stop.wait(), wait_sim / self.speed * 1e-9)

    async def run_for(self, seconds: float) -> None:
        await self.serve(seconds)

    def _flush(self) -> None:
        packets = self.core.due_packets()
        sock = self._vision_sock
        if sock is not None:
            address = (self.sim.vision_group, self.sim.vision_port)
            for packet in packets:
                try:
                    sock.sendto(packet, address)
                    self.vision_sent += 1
                except OSError:
                    self.vision_errors += 1
        self._match()
        if self._truth is not None:
            self._truth.write(self.core)
            if self.referee is not None:
                self._truth.write_events(self.referee.drain_events())

    def _match(self) -> None:
        """The referee's packets, then the built-in opponent's commands when due."""
        ref = self.referee
        if ref is None:
            return
        t = self.core.t_ns
        packets = ref.step(t, self.core)
        sock = self._referee_sock
        if sock is not None:
            address = (self.core.config.referee.group, self.core.config.referee.port)
            for packet in packets:
                try:
                    sock.sendto(packet, address)
                    self.referee_sent += 1
                except OSError:
                    self.referee_errors += 1
        if ref.finished and not self._match_over:
            self._match_over = True
            if self.on_match_end is not None:
                self.on_match_end(ref.summary())
        if self.opponent is not None and t >= self._next_opponent_ns:
            self._next_opponent_ns = t + self._opponent_period_ns
            taker = ref.restart.team if ref.restart is not None else None
            self.opponent.drive(self.core, ref.command, ref.ball_in_play, taker, ref.designated)

    # -- inputs ----------------------------------------------------------------------------

    def _on_rf(self, payload: RfPayload) -> None:
        self.catch_up()
        self.core.receive_radio(payload.data)

    def _robot_control(self, color: TeamColor) -> Callable[[bytes], bytes]:
        def handle(data: bytes) -> bytes:
            return self.core.handle_robot_control(color, data)

        return handle

    def summary(self) -> dict[str, Any]:
        out = self._counters()
        if self.referee is not None:
            out["referee_sent"] = self.referee_sent
            out["referee_errors"] = self.referee_errors
            out["match"] = self.referee.summary()
        return out

    @property
    def referee_finished_reported(self) -> bool:
        """The match ended and ``on_match_end`` was told."""
        return self._match_over

    def _counters(self) -> dict[str, Any]:
        c = self.core.counters
        return {
            "sim_time_s": round(self.core.t_ns * 1e-9, 3),
            "contacts": len(self.core.contacts),
            "radio_payloads": c.radio_payloads,
            "radio_rejected": c.radio_rejected,
            "protocol_messages": c.protocol_messages,
            "protocol_errors": c.protocol_errors,
            "vision_sent": self.vision_sent,
            "vision_lost": c.vision_lost,
            "vision_errors": self.vision_errors,
            "udp_errors": self.udp_errors,
        }


def unix_epoch_ns() -> int:
    """The wall-clock time to put in vision packets' ``t_capture`` at simulated time 0."""
    return time.time_ns()
