"""Issue 10, finding 8: a hung XBee and a dead simulator are detected, reported and reopened.

(a) A real pseudo-terminal with the emulated XBee: the module stops answering (the pty stays open,
nothing comes back). Before, the link stayed "open" and only ``tx_ok`` stopped rising. Now: within
``radio.tx_status_timeout_s`` it is "failing" (logged once), the port is closed and reopened, the
AT identity check of every reopen fails while the module is hung (still "failing"), and after the
module answers again the link is "open" (logged once as recovered).

(b) The simulator links on loopback UDP, the peer closed: the ICMP "port unreachable" errors
counted only as ``send_errors`` before. Now: after ``radio.sim_fail_timeout_s`` of failed sends
the link is "failing" (logged once), its socket is recreated, and it is "open" again (logged once)
as soon as a peer listens on the port again.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from susano_ai.clock import ManualClock
from susano_ai.radio.backends import make_link
from susano_ai.radio.emulator import RfPayload, XBeeEmulator
from susano_ai.radio.link import XBeeLink
from susano_ai.radio.payload import encode_frames
from susano_ai.radio.types import RobotCommand
from susano_ai.settings import RadioSettings
from susano_ai.units import s_to_ns

GUARD_S = 10.0  # generous: a busy 2-core machine; no assertion is on timing
TICK_NS = 16_000_000
COMMANDS = [RobotCommand(i, forward=0.5, left=-0.25, angular=1.0) for i in range(3)]


class Log:
    """A structlog-shaped logger that keeps what it is told (a fake, not a mock)."""

    def __init__(self) -> None:
        self.events: list[tuple[str, str, dict[str, Any]]] = []

    def _keep(self, level: str) -> Callable[..., None]:
        def log(event: str, **fields: Any) -> None:
            self.events.append((level, event, fields))

        return log

    def __getattr__(self, level: str) -> Callable[..., None]:
        if level in ("debug", "info", "warning", "error"):
            return self._keep(level)
        raise AttributeError(level)

    def named(self, *events: str) -> list[tuple[str, str]]:
        return [(level, event) for level, event, _ in self.events if event in events]


async def until(predicate: Callable[[], bool], guard_s: float = GUARD_S) -> None:
    """Yield to the loop until ``predicate`` holds; fail after a generous guard."""
    deadline = time.monotonic() + guard_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached within the guard time")
        await asyncio.sleep(0.001)


# (a) the hung XBee -------------------------------------------------------------------------------
async def test_a_hung_xbee_is_failing_reopened_and_open_again_once_it_answers(
    tmp_path: Path,
) -> None:
    rf: asyncio.Queue[RfPayload] = asyncio.Queue()
    port_file = tmp_path / "xbee-port"
    emu = XBeeEmulator(api_mode=1, on_rf=rf.put_nowait, port_file=port_file)
    await emu.start()
    cfg = replace(  # radio.tx_status_timeout_s as shipped (0.5 s)
        RadioSettings(),
        port_file=str(port_file),
        at_timeout_s=0.2,
        reopen_min_s=0.02,
        reopen_max_s=0.2,
    )
    log = Log()
    states: list[str] = []
    changed = asyncio.Event()

    def on_state(state: str) -> None:
        states.append(state)
        changed.set()

    link = XBeeLink(cfg, log=log, on_state=on_state)

    async def wait_state(state: str, guard_s: float = GUARD_S) -> None:
        async with asyncio.timeout(guard_s):
            while link.status().state != state:
                changed.clear()
                await changed.wait()

    def counter(name: str) -> int:
        return link.status().counters.get(name, 0)

    async def ticks() -> None:
        seq = 0
        while True:
            link.send(COMMANDS, encode_frames(seq, COMMANDS), seq * TICK_NS)
            seq += 1
            await asyncio.sleep(0.005)  # the pace of the ticks, not synchronisation

    task = asyncio.create_task(link.run())
    tick = asyncio.create_task(ticks())
    try:
        await wait_state("open")
        await until(lambda: counter("tx_ok") >= 10)
        emu.set_answering(False)  # hung: the pty stays open, nothing comes back
        ok_at_hang = counter("tx_ok")
        await wait_state("failing")  # within the timeout; the guard is far longer
        status = link.status()
        assert counter("failures") == 1
        assert "no TX status within 0.5 s" in status.detail
        assert counter("tx_ok") <= ok_at_hang + 2  # only statuses already on their way
        # The port was closed and is being reopened; the AT identity check fails while hung.
        attempts = counter("reopen_attempts")
        await until(lambda: counter("reopen_attempts") >= attempts + 2)
        await until(lambda: "no answer to AT" in link.status().detail)
        assert link.status().state == "failing"
        dropped = counter("dropped_down")
        await until(lambda: counter("dropped_down") > dropped)  # the ticks go on, dropped
        emu.set_answering(True)
        await wait_state("open")
        ok = counter("tx_ok")
        await until(lambda: counter("tx_ok") > ok + 5)  # answering again
        logged = log.named("xbee failing", "xbee recovered", "xbee port lost", "xbee open")
    finally:
        tick.cancel()
        with pytest.raises(asyncio.CancelledError):
            await tick
        await link.close()
        async with asyncio.timeout(GUARD_S):
            await task
        await emu.stop()
    assert states == ["opening", "open", "failing", "open", "down"]
    c = link.status().counters
    assert c["failures"] == 1 and c["opens"] == 2 and c.get("losses", 0) == 0
    # Logged once each way (every failed reopen is its own "xbee open failed", as for a port
    # that is missing); the link's own close of the hung module is no "port lost".
    assert logged == [
        ("info", "xbee open"),
        ("warning", "xbee failing"),
        ("info", "xbee open"),
        ("info", "xbee recovered"),
    ]
    assert any(e == "xbee open failed" for _, e, _ in log.events)


# (b) the dead simulator ---------------------------------------------------------------------------
class Peer(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.got = 0
        self.closed = False

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        self.got += 1

    def connection_lost(self, exc: Exception | None) -> None:
        self.closed = True  # the socket is closed: nothing listens on the port any more


async def listen(port: int) -> tuple[asyncio.DatagramTransport, Peer]:
    loop = asyncio.get_running_loop()
    return await loop.create_datagram_endpoint(Peer, local_addr=("127.0.0.1", port))


@pytest.mark.parametrize("backend", ["sim", "grsim"])
async def test_a_dead_simulator_is_failing_its_socket_recreated_and_open_when_it_listens(
    backend: str,
) -> None:
    transport, peer = await listen(0)
    port = transport.get_extra_info("sockname")[1]
    cfg = RadioSettings(  # radio.sim_fail_timeout_s as shipped (0.5 s)
        backend=backend,  # type: ignore[arg-type]
        sim_host="127.0.0.1",
        sim_blue_port=port,
        grsim_host="127.0.0.1",
        grsim_port=port,
        reopen_min_s=0.05,
        reopen_max_s=0.1,
    )
    log = Log()
    link = make_link(cfg, "blue", log)
    clock = ManualClock()  # the ticks' time: 16 ms a send, whatever the machine's load

    def counter(name: str) -> int:
        return link.status().counters.get(name, 0)

    async def send(done: Callable[[], bool]) -> None:
        """One tick's send; waits until ``done`` or the datagram was not handed to a socket
        (a socket being recreated) or a new socket took over."""
        dropped, opens = counter("dropped_down"), counter("opens")
        clock.advance(TICK_NS)
        link.send(COMMANDS, (), clock.now_ns())
        await until(lambda: done() or counter("dropped_down") > dropped or counter("opens") > opens)
        # Pacing, not synchronisation: at most 500 datagrams a second, so that the kernel's
        # global ICMP rate limit (1000/s, bursts of 50) never swallows a "port unreachable".
        await asyncio.sleep(0.002)

    task = asyncio.create_task(link.run())
    peers = [transport]
    try:
        await until(lambda: link.status().state == "open")
        for _ in range(5):
            got = peer.got
            await send(lambda g=got: peer.got > g)  # type: ignore[misc]
        assert counter("send_errors") == 0
        transport.close()  # the simulator is gone: ICMP port unreachable from now on
        await until(lambda: peer.closed)
        sends = 0
        while link.status().state != "failing":
            errors = counter("send_errors")
            await send(lambda e=errors: counter("send_errors") > e)  # type: ignore[misc]
            sends += 1
            assert sends < 200, "never failing"
        # Failing at the first send 0.5 s (tick time) after the first failed one: the 33rd.
        assert sends == math.ceil(s_to_ns(cfg.sim_fail_timeout_s) / TICK_NS) + 1 == 33
        assert counter("failures") == 1
        await until(lambda: counter("opens") >= 2)  # the socket is recreated
        while counter("opens") < 3:  # and again with the backoff while it keeps failing
            errors = counter("send_errors")
            await send(lambda e=errors: counter("send_errors") > e)  # type: ignore[misc]
            assert link.status().state == "failing"
            sends += 1
            assert sends < 400, "no second reopen"
        transport, peer = await listen(port)  # the simulator is back
        peers.append(transport)
        for _ in range(20):
            got = peer.got
            await send(lambda g=got: peer.got > g)  # type: ignore[misc]
            if link.status().state == "open":
                break
        assert link.status().state == "open"
        assert counter("failures") == 1
    finally:
        await link.close()
        async with asyncio.timeout(GUARD_S):
            await task
        for t in peers:
            t.close()
    assert log.named("sim link failing", "sim link recovered") == [
        ("warning", "sim link failing"),
        ("info", "sim link recovered"),
    ]
