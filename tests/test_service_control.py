"""The control socket over a real Unix socket: owner-only, validated, answers every request."""

from __future__ import annotations

import asyncio
import json
import math
import stat
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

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


async def test_pipelined_requests_are_answered_in_order_over_several_passes(
    tmp_path: Path,
) -> None:
    """More requests in one write than one pass of the loop handles: every one is answered, in
    order, and the last one (no newline, then end of stream) too."""
    got: list[ControlCommand] = []
    path = tmp_path / "ctl.sock"
    server = ControlServer(path, got.append, dict)
    await server.start()
    try:
        reader, writer = await asyncio.open_unix_connection(str(path))
        lines = [f'{{"cmd": "release", "robot": {i % 16}}}'.encode() for i in range(50)]
        writer.write(b"\n".join([*lines, b'{"cmd": "fly"}', b'{"cmd": "halt"}']))
        writer.write_eof()
        async with asyncio.timeout(30):
            answers = [json.loads(line) for line in (await reader.read()).splitlines()]
        writer.close()
        assert answers[:50] == [{"ok": True}] * 50
        assert answers[50]["ok"] is False and answers[51] == {"ok": True}
        assert got == [ControlCommand("release", robot=i % 16) for i in range(50)] + [
            ControlCommand("halt")
        ]
        assert server.stats.commands == 51 and server.stats.bad_request == {"invalid": 1}
        assert server.stats.open == 0
    finally:
        await server.close()


# Raw JSON tokens for a field's value, numbers of every kind included (NaN, Infinity, 1e400...).
_TOKENS = st.one_of(
    st.sampled_from(["null", "true", "false", "1e400", "-1e400", "NaN", "-Infinity", "1e-400"]),
    st.text(max_size=8).map(json.dumps),
    st.integers().map(str),
    st.integers(min_value=10**300, max_value=10**420).map(str),
    st.floats().map(json.dumps),
)


def _request_text(cmd: str, fields: dict[str, str]) -> bytes:
    items = [f'"cmd": {json.dumps(cmd)}', *(f'"{k}": {v}' for k, v in fields.items())]
    return ("{" + ", ".join(items) + "}").encode()


@given(
    st.one_of(
        st.binary(max_size=64),
        st.builds(
            _request_text,
            st.sampled_from(["goto", "release", "halt", "resume", "status", "fly"]),
            st.dictionaries(st.sampled_from(["robot", "x", "y", "theta", "keeper"]), _TOKENS),
        ),
    )
)
def test_every_request_line_gets_one_answer_and_is_counted_once(line: bytes) -> None:
    got: list[ControlCommand] = []
    server = ControlServer(Path("unused.sock"), got.append, dict)
    answer = server.handle(line)
    assert isinstance(answer["ok"], bool) and json.dumps(answer, allow_nan=False)
    assert server.stats.commands + server.stats.rejected == 1
    assert answer["ok"] == (server.stats.commands == 1)
    assert all(
        math.isfinite(v) for c in got for v in (c.x, c.y, c.theta or 0.0)
    )  # nothing non-finite reaches the daemon
