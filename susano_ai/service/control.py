"""The live control socket: JSON lines over a Unix socket, owner-only, nothing on the network.

A client sends one JSON object per line (``{"cmd": "goto", "robot": 3, "x": 0, "y": 0}``) and gets
one JSON object back (``{"ok": true}`` or ``{"ok": false, "error": "..."}``). Accepted commands are
handed to the daemon, which applies them at the start of its next tick.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import socket
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import structlog

from ..tick.goals import ControlCommand, ControlParseError, parse_control

log = structlog.get_logger("control")

MAX_LINE = 4096


def default_socket_path(setting: str = "") -> Path:
    if setting:
        return Path(setting)
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    base = Path(runtime) if runtime and Path(runtime).is_dir() else Path(tempfile.gettempdir())
    return base / f"susano-ai-{os.getuid()}.sock"


class ControlServer:
    """Serves the control socket; ``on_command`` gets each valid command, ``status`` answers."""

    def __init__(
        self,
        path: Path,
        on_command: Callable[[ControlCommand], None],
        status: Callable[[], dict[str, Any]],
    ) -> None:
        self.path = path
        self._on_command = on_command
        self._status = status
        self._server: asyncio.AbstractServer | None = None
        self.rejected = 0

    async def start(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() or self.path.is_symlink():
            if not stat.S_ISSOCK(self.path.lstat().st_mode):
                raise OSError(f"{self.path} exists and is not a socket: refusing to replace it")
            if _is_live(self.path):
                raise OSError(f"{self.path}: another susano-ai daemon is listening there")
            self.path.unlink()
        old = os.umask(0o177)  # the socket is created 0600: owner only
        try:
            self._server = await asyncio.start_unix_server(self._serve, path=str(self.path))
        finally:
            os.umask(old)
        os.chmod(self.path, 0o600)

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
            self._server = None
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while True:
                try:
                    line = await reader.readuntil(b"\n")
                except asyncio.IncompleteReadError as exc:
                    line = exc.partial
                    if not line.strip():
                        return
                except asyncio.LimitOverrunError:
                    self.rejected += 1
                    writer.write(_reply({"ok": False, "error": "request too long"}))
                    await writer.drain()
                    return
                if len(line) > MAX_LINE:
                    self.rejected += 1
                    writer.write(_reply({"ok": False, "error": "request too long"}))
                else:
                    writer.write(_reply(self._handle(line)))
                await writer.drain()
        except (ConnectionError, OSError):
            return
        finally:
            writer.close()
            with contextlib.suppress(ConnectionError, OSError):
                await writer.wait_closed()

    def _handle(self, line: bytes) -> dict[str, Any]:
        try:
            command = parse_control(json.loads(line))
        except (ValueError, ControlParseError) as exc:
            self.rejected += 1
            return {"ok": False, "error": str(exc)}
        if command.verb == "status":
            return {"ok": True, "status": self._status()}
        self._on_command(command)
        log.info("control command", **command.to_json())
        return {"ok": True}


def _reply(obj: dict[str, Any]) -> bytes:
    return (json.dumps(obj) + "\n").encode()


def _is_live(path: Path) -> bool:
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        try:
            s.connect(str(path))
        except OSError:
            return False
        return True


def send_control(path: Path, request: dict[str, Any], timeout: float = 2.0) -> dict[str, Any]:
    """Send one request to a running daemon and return its answer (used by goto, halt, ...)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout)
        try:
            s.connect(str(path))
        except (FileNotFoundError, ConnectionRefusedError):
            raise ConnectionError(
                f"no susano-ai daemon is listening on {path} (is `susano-ai run` going?)"
            ) from None
        s.sendall(_reply(request))
        data = b""
        while not data.endswith(b"\n"):
            chunk = s.recv(4096)
            if not chunk:
                break
            data += chunk
    try:
        answer = json.loads(data)
    except ValueError:
        raise ConnectionError(f"the daemon on {path} sent an unreadable answer") from None
    if not isinstance(answer, dict):
        raise ConnectionError(f"the daemon on {path} sent an unreadable answer")
    return answer
