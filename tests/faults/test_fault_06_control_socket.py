"""Issue 10, finding 6: the control socket had no connection limit and no idle timeout (1,100 idle
connections at a 1,024-descriptor limit delayed a ``halt`` by ~5 s and filled the log with
accept tracebacks), and a request with a 400-digit integer raised ``OverflowError``: no answer,
not counted. Now the connections held are bounded (a new one takes the place of the longest
idle), an idle one is closed, a long line is refused, every malformed request is answered and
counted by reason, out of descriptors a ``halt`` still gets through and the condition is logged
once, and the counters are in ``status`` and in every tick record (so in the recording)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import resource
import socket
import sys
from pathlib import Path
from typing import Any

import pytest
from structlog.testing import capture_logs

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, load_config
from susano_ai.radio.base import NullLink
from susano_ai.recording.reader import iter_ticks
from susano_ai.recording.writer import open_recorder
from susano_ai.service.control import ControlServer, send_control
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import DatagramSource, Edges
from susano_ai.service.scheduler import ManualWaiter
from susano_ai.settings import ControlSettings
from susano_ai.tick.goals import ControlCommand

GUARD_S = 30.0  # a bound on each wait, never reached when the server works
HALT = b'{"cmd": "halt"}\n'


async def _answers(reader: asyncio.StreamReader, n: int) -> list[dict[str, Any]]:
    async with asyncio.timeout(GUARD_S):
        return [json.loads(await reader.readline()) for _ in range(n)]


async def _ask(path: Path, request: dict[str, Any]) -> dict[str, Any]:
    """The real client (``susano-ai halt`` uses it), run beside the loop the server is on."""
    loop = asyncio.get_running_loop()
    return await loop.run_in_executor(None, lambda: send_control(path, request, timeout=GUARD_S))


async def test_idle_connections_are_bounded_and_a_halt_still_gets_through(
    tmp_path: Path,
) -> None:
    got: list[ControlCommand] = []
    path = tmp_path / "ctl.sock"
    settings = ControlSettings(max_connections=16, idle_timeout_s=600.0)
    server = ControlServer(path, got.append, dict, settings)
    await server.start()
    clients = [await asyncio.open_unix_connection(str(path)) for _ in range(100)]
    try:
        # Each connection over the limit is answered with one error line and closed: either the
        # new one (every held one was brand new) or the one idle the longest.
        reads = [asyncio.ensure_future(reader.read()) for reader, _ in clients]
        async with asyncio.timeout(GUARD_S):
            while sum(t.done() for t in reads) < 100 - 16:
                await asyncio.wait(
                    [t for t in reads if not t.done()], return_when="FIRST_COMPLETED"
                )
        closed = [json.loads(t.result()) for t in reads if t.done()]
        assert len(closed) == 84
        assert all(a["ok"] is False and "too many connections" in a["error"] for a in closed)
        s = server.stats
        assert (s.accepted, s.open, s.refused_over_limit + s.evicted) == (100, 16, 84)
        # The operator's halt takes the place of an idle connection and is applied.
        assert await _ask(path, {"cmd": "halt"}) == {"ok": True}
        assert got == [ControlCommand("halt")]
        assert server.stats.evicted + server.stats.refused_over_limit == 85
        assert server.stats.open <= 16
        for t in reads:
            t.cancel()
    finally:
        for _, writer in clients:
            writer.close()
        await server.close()


async def test_an_idle_connection_is_answered_closed_and_counted(tmp_path: Path) -> None:
    path = tmp_path / "ctl.sock"
    server = ControlServer(path, lambda c: None, dict, ControlSettings(idle_timeout_s=0.2))
    await server.start()
    try:
        silent = await asyncio.open_unix_connection(str(path))
        slow = await asyncio.open_unix_connection(str(path))
        slow[1].write(b'{"cmd": ')  # a request begun and never finished does not keep it open
        for reader, _ in (silent, slow):
            async with asyncio.timeout(GUARD_S):
                answer = json.loads(await reader.read())
            assert answer["ok"] is False and "no request" in answer["error"]
        assert server.stats.idle_closed == 2 and server.stats.open == 0
        for _, writer in (silent, slow):
            writer.close()
    finally:
        await server.close()


async def test_a_long_line_is_answered_counted_and_its_connection_closed(tmp_path: Path) -> None:
    path = tmp_path / "ctl.sock"
    got: list[ControlCommand] = []
    server = ControlServer(path, got.append, dict, ControlSettings(max_line_bytes=256))
    await server.start()
    try:
        reader, writer = await asyncio.open_unix_connection(str(path))
        exact = b'{"cmd": "halt"' + b" " * (256 - 15) + b"}"
        assert len(exact) == 256
        writer.write(exact + b"\n" + b"x" * 300 + b"\n" + HALT)
        ok, too_long = await _answers(reader, 2)
        assert ok == {"ok": True} and got == [ControlCommand("halt")]
        assert too_long["ok"] is False and "longer than 256" in too_long["error"]
        async with asyncio.timeout(GUARD_S):
            assert await reader.read() == b""  # closed: the halt after it was not taken
        writer.close()
        # A line that never ends is refused as soon as it is too long.
        reader, writer = await asyncio.open_unix_connection(str(path))
        writer.write(b"y" * 1000)
        async with asyncio.timeout(GUARD_S):
            assert "longer than 256" in json.loads(await reader.read())["error"]
        writer.close()
        assert server.stats.too_long == 2 and server.rejected == 2
        assert got == [ControlCommand("halt")]
    finally:
        await server.close()


MALFORMED = {
    "bad_number": [
        b'{"cmd": "goto", "robot": 1, "x": 1e400, "y": 0}',
        b'{"cmd": "goto", "robot": 1, "x": ' + b"9" * 400 + b', "y": 0}',
        b'{"cmd": "goto", "robot": ' + b"1" * 400 + b', "x": 0, "y": 0}',
        b'{"cmd": "goto", "robot": 1, "x": NaN, "y": 0}',
        b'{"cmd": "goto", "robot": 1, "x": 0, "y": -Infinity}',
        b'{"cmd": "goto", "robot": 1, "x": 0, "y": 0, "theta": Infinity}',
    ],
    "not_json": [b"\xff\xfe not json", b"[" * 3000, b'{"cmd": "halt"'],
    "invalid": [b'"halt"', b'{"cmd": "fly"}', b'{"cmd": "goto", "robot": 16, "x": 0, "y": 0}'],
}


async def test_every_malformed_request_is_answered_and_counted_by_reason(tmp_path: Path) -> None:
    path = tmp_path / "ctl.sock"
    got: list[ControlCommand] = []
    server = ControlServer(path, got.append, dict)  # the default settings
    await server.start()
    try:
        reader, writer = await asyncio.open_unix_connection(str(path))
        lines = [line for group in MALFORMED.values() for line in group]
        for line in lines:  # one at a time: each is answered, the connection stays usable
            writer.write(line + b"\n")
            (answer,) = await _answers(reader, 1)
            assert answer["ok"] is False and answer["error"], line[:60]
        writer.write(HALT)
        assert await _answers(reader, 1) == [{"ok": True}]
        writer.close()
        assert got == [ControlCommand("halt")]
        counts = server.stats.to_dict()
        for reason, group in MALFORMED.items():
            assert counts[f"bad_request.{reason}"] == len(group), reason
        assert counts["rejected"] == server.rejected == len(lines)
        assert counts["commands"] == 1
    finally:
        await server.close()


def _fd_numbers() -> list[int]:
    return [int(n) for n in os.listdir("/proc/self/fd")]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="counts /proc/self/fd")
async def test_out_of_descriptors_a_halt_is_served_and_it_is_logged_once(tmp_path: Path) -> None:
    path = tmp_path / "ctl.sock"
    got: list[ControlCommand] = []
    server = ControlServer(path, got.append, dict)
    await server.start()
    loop = asyncio.get_running_loop()
    clients = [socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) for _ in range(2)]
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    fillers: list[int] = []
    try:
        resource.setrlimit(resource.RLIMIT_NOFILE, (max(_fd_numbers()) + 16, hard))
        with capture_logs() as logs:
            while True:  # the process is out of descriptors from here on
                try:
                    fillers.append(os.open(os.devnull, os.O_RDONLY))
                except OSError:
                    break
            for c in clients:  # both sent before the loop runs (connect needs no descriptor)
                c.connect(str(path))
                c.sendall(HALT)
                c.setblocking(False)
            async with asyncio.timeout(GUARD_S):
                first = json.loads(await loop.sock_recv(clients[0], 4096))
            assert first == {"ok": True} and got == [ControlCommand("halt")]
            async with asyncio.timeout(GUARD_S):  # it keeps trying, a few times a second
                while server.stats.accept_errors < 3:  # noqa: ASYNC110 (a counter, no event)
                    await asyncio.sleep(0.05)
            clients[0].close()  # a descriptor free again: the second one gets through too
            async with asyncio.timeout(GUARD_S):
                second = json.loads(await loop.sock_recv(clients[1], 4096))
            assert second == {"ok": True} and len(got) == 2
        assert server.stats.accept_errors >= 3  # each time it tried and could not accept
        events = [e["event"] for e in logs]
        assert events.count("control socket cannot accept") == 1
        assert events.count("control socket accepting again") == 1
    finally:
        for fd in fillers:
            os.close(fd)
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))
        for c in clients:
            c.close()
        await server.close()


async def test_the_counters_are_in_status_and_in_the_recorded_tick_records(
    tmp_path: Path,
) -> None:
    cfg = load_config(
        [CONFIG_DIR / "sim.toml"],
        ["tick.gc_between_ticks=false", f'recording.dir="{tmp_path}"'],
    )
    clock = ManualClock(1_000_000_000)
    recorder = open_recorder(cfg.recording, cfg.to_dict(), clock=clock)

    async def no_vision() -> DatagramSource:
        await asyncio.Event().wait()  # never opens: the test is about the control socket
        raise AssertionError

    path = tmp_path / "ctl.sock"
    edges = Edges(
        clock=clock,
        waiter=ManualWaiter(clock),
        link=NullLink(),
        recorder=recorder,
        vision=no_vision,
        control_path=path,
    )
    client = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    received = bytearray()

    def on_tick(rec: Any) -> None:
        if rec.tick == 3:
            client.connect(str(path))
            client.sendall(b'{"cmd": "fly"}\n{"cmd": "status"}\n')
            client.setblocking(False)
        elif rec.tick > 3:
            with contextlib.suppress(BlockingIOError):
                received.extend(client.recv(65536))
            if received.count(b"\n") >= 2 or rec.tick > 20_000:
                daemon.request_stop()

    daemon = Daemon(cfg, edges, on_tick=on_tick)
    recorder.start()
    try:
        async with asyncio.timeout(GUARD_S):
            assert await daemon.run() == 0
    finally:
        client.close()
    bad, status = (json.loads(line) for line in received.splitlines())
    assert bad["ok"] is False and "unknown cmd" in bad["error"]
    control = status["status"]["control"]
    assert control["bad_request.invalid"] == 1 and control["rejected"] == 1
    assert control["accepted"] == 1
    last = list(iter_ticks(recorder.path))[-1]
    assert last.counts["control.bad_request.invalid"] == 1
    assert last.counts["control.rejected"] == 1
    assert last.counts["control.accepted"] == last.counts["control.commands"] == 1
