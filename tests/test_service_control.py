"""The control socket over a real Unix socket: owner-only, validated, answers every request."""

from __future__ import annotations

import asyncio
import json
import stat
from pathlib import Path

import pytest

from susano_ai.service.control import ControlServer, send_control
from susano_ai.tick.goals import ControlCommand


async def test_goto_halt_status_and_bad_requests(tmp_path: Path) -> None:
    got: list[ControlCommand] = []
    server = ControlServer(tmp_path / "ctl.sock", got.append, lambda: {"ticks": 42})
    await server.start()
    try:
        assert stat.S_IMODE((tmp_path / "ctl.sock").stat().st_mode) == 0o600
        loop = asyncio.get_running_loop()
        path = tmp_path / "ctl.sock"

        def ask(req: dict[str, object]) -> dict[str, object]:
            return send_control(path, req)

        ok = await loop.run_in_executor(None, ask, {"cmd": "goto", "robot": 2, "x": 1, "y": 2})
        assert ok == {"ok": True}
        assert got == [ControlCommand("goto", robot=2, x=1.0, y=2.0)]
        st_ = await loop.run_in_executor(None, ask, {"cmd": "status"})
        assert st_ == {"ok": True, "status": {"ticks": 42}}
        bad = await loop.run_in_executor(None, ask, {"cmd": "goto", "robot": 99, "x": 0, "y": 0})
        assert bad["ok"] is False and "robot" in str(bad["error"])
        # Raw garbage on the socket is answered, counted and does not stop the server.
        reader, writer = await asyncio.open_unix_connection(str(path))
        writer.write(b"\xff\xfe not json\n")
        await writer.drain()
        answer = json.loads(await reader.readline())
        assert answer["ok"] is False
        writer.close()
        await writer.wait_closed()
        assert server.rejected == 2
        assert (await loop.run_in_executor(None, ask, {"cmd": "halt"}))["ok"] is True
    finally:
        await server.close()
    assert not (tmp_path / "ctl.sock").exists()


async def test_refuses_a_second_daemon_and_a_non_socket(tmp_path: Path) -> None:
    path = tmp_path / "ctl.sock"
    first = ControlServer(path, lambda c: None, dict)
    await first.start()
    try:
        with pytest.raises(OSError, match="another susano-ai daemon"):
            await ControlServer(path, lambda c: None, dict).start()
    finally:
        await first.close()
    plain = tmp_path / "file"
    plain.write_text("x")
    with pytest.raises(OSError, match="not a socket"):
        await ControlServer(plain, lambda c: None, dict).start()


def test_client_explains_when_no_daemon_runs(tmp_path: Path) -> None:
    with pytest.raises(ConnectionError, match="no susano-ai daemon"):
        send_control(tmp_path / "none.sock", {"cmd": "halt"})
