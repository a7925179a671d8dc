"""Issue 10, finding 7: without ``$XDG_RUNTIME_DIR`` the default control socket was
``/tmp/susano-ai-UID.sock``: another user who created it first kept the daemon from starting, and
the client then sent ``halt`` to that user's socket and exited 0. Now the default socket lives in
a directory private to the user (``$XDG_RUNTIME_DIR`` when it is one, else a 0700 directory the
daemon creates and checks), the daemon refuses a directory that is not the user's, and the client
refuses to talk to a socket that is not the user's.

The tests run as root in CI: "another user" is a directory with the wrong mode, ``os.chown`` to
another uid when running as root, or the expected uid passed as a parameter."""

from __future__ import annotations

import asyncio
import os
import socket
import stat
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest

from susano_ai.service.control import ControlServer, default_socket_path, send_control
from susano_ai.tick.goals import ControlCommand

UID = os.getuid()
OTHER_UID = UID + 4242
GUARD_S = 30.0


@pytest.fixture
def no_runtime_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """No ``$XDG_RUNTIME_DIR``; the temporary directory is ``tmp_path/tmp``."""
    tmp = tmp_path / "tmp"
    tmp.mkdir(mode=0o1777)
    os.chmod(tmp, 0o1777)  # like /tmp: anybody may create entries
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


async def _ask(path: Path, request: dict[str, Any], **kw: Any) -> dict[str, Any]:
    loop = asyncio.get_running_loop()
    return await loop.run_in_executor(None, lambda: send_control(path, request, **kw))


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


async def test_without_xdg_runtime_dir_the_socket_is_in_a_private_dir(no_runtime_dir: Path) -> None:
    path = default_socket_path("")
    assert path.parent == no_runtime_dir / f"susano-ai-{UID}"
    got: list[ControlCommand] = []
    server = ControlServer(path, got.append, dict)
    await server.start()
    try:
        assert stat.S_ISDIR(os.lstat(path.parent).st_mode)  # a real directory, created 0700
        assert _mode(path.parent) == 0o700 and os.lstat(path.parent).st_uid == UID
        assert _mode(path) == 0o600
        assert await _ask(path, {"cmd": "halt"}) == {"ok": True}
        assert got == [ControlCommand("halt")]
    finally:
        await server.close()


def test_xdg_runtime_dir_is_used_only_when_it_is_private(
    tmp_path: Path, no_runtime_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = tmp_path / "run"
    run.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(run))
    assert default_socket_path("").parent == run
    os.chmod(run, 0o777)  # anybody may write there: not used
    assert default_socket_path("").parent == no_runtime_dir / f"susano-ai-{UID}"
    os.chmod(run, 0o700)
    assert (
        default_socket_path("", uid=OTHER_UID).parent == no_runtime_dir / f"susano-ai-{OTHER_UID}"
    )
    assert default_socket_path("/some/where.sock") == Path("/some/where.sock")


async def test_a_private_dir_that_is_not_private_is_refused(no_runtime_dir: Path) -> None:
    private = no_runtime_dir / f"susano-ai-{UID}"
    path = default_socket_path("")
    private.mkdir(mode=0o755)
    os.chmod(private, 0o755)  # created by the user, but others may look inside
    with pytest.raises(OSError, match="mode 0755"):
        await ControlServer(path, lambda c: None, dict).start()
    private.rmdir()
    elsewhere = no_runtime_dir / "elsewhere"
    elsewhere.mkdir(mode=0o700)
    private.symlink_to(elsewhere)  # somebody's symlink, even to a private directory
    with pytest.raises(OSError, match="symlink"):
        await ControlServer(path, lambda c: None, dict).start()
    private.unlink()
    # Another user made the directory first (here: this user, for a daemon of OTHER_UID).
    theirs = default_socket_path("", uid=OTHER_UID)
    theirs.parent.mkdir(mode=0o700)
    with pytest.raises(OSError, match=f"owned by uid {UID}, not by this user"):
        await ControlServer(theirs, lambda c: None, dict, uid=OTHER_UID).start()
    assert not any(p.name.endswith(".sock") for p in no_runtime_dir.rglob("*"))


@pytest.mark.skipif(UID != 0, reason="chown to another uid needs root")
async def test_a_directory_chowned_to_another_user_is_refused(tmp_path: Path) -> None:
    theirs = tmp_path / "theirs"
    theirs.mkdir(mode=0o700)
    os.chown(theirs, OTHER_UID, -1)
    with pytest.raises(OSError, match=f"owned by uid {OTHER_UID}"):
        await ControlServer(theirs / "ctl.sock", lambda c: None, dict).start()


async def test_the_server_refuses_a_configured_path_in_a_shared_directory(tmp_path: Path) -> None:
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o1777)
    with pytest.raises(OSError, match="mode 1777"):
        await ControlServer(shared / "ctl.sock", lambda c: None, dict).start()
    assert not (shared / "ctl.sock").exists()


async def test_the_client_refuses_a_socket_that_is_not_the_users(tmp_path: Path) -> None:
    d = tmp_path / "d"
    path = d / "ctl.sock"
    got: list[ControlCommand] = []
    server = ControlServer(path, got.append, dict)
    await server.start()
    try:
        os.chmod(d, 0o777)  # others could have put their socket there: not talked to
        with pytest.raises(OSError, match="refusing to talk"):
            await _ask(path, {"cmd": "halt"})
        os.chmod(d, 0o700)
        with pytest.raises(OSError, match=f"owned by uid {UID}, not by this user"):
            await _ask(path, {"cmd": "halt"}, uid=OTHER_UID)
        if UID == 0:  # a socket another user owns, in a directory of ours
            os.chown(path, OTHER_UID, -1)
            with pytest.raises(OSError, match=f"owned by uid {OTHER_UID}"):
                await _ask(path, {"cmd": "halt"})
            os.chown(path, UID, -1)
        assert server.stats.accepted == 0 and got == []
        assert await _ask(path, {"cmd": "halt"}) == {"ok": True}
        assert got == [ControlCommand("halt")]
    finally:
        await server.close()


def test_susano_ai_halt_exits_1_instead_of_halting_someone_elses_daemon(tmp_path: Path) -> None:
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o1777)
    path = shared / "susano-ai.sock"
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as theirs:  # somebody's listener
        theirs.bind(str(path))
        theirs.listen()
        theirs.settimeout(0)
        done = subprocess.run(
            [sys.executable, "-m", "susano_ai", "halt", "--config", "sim", "--set",
             f'control.socket="{path}"'],
            capture_output=True, text=True, timeout=GUARD_S, check=False,
        )  # fmt: skip
        with pytest.raises(BlockingIOError):
            theirs.accept()  # it never even connected
    assert done.returncode == 1, done.stderr
    assert "refusing to talk" in done.stderr and "mode 1777" in done.stderr


async def test_a_stale_socket_left_by_a_killed_daemon_is_replaced(tmp_path: Path) -> None:
    path = tmp_path / "ctl.sock"
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(str(path))
    stale.close()  # the file stays, nobody listens: what SIGKILL leaves behind
    assert stat.S_ISSOCK(os.lstat(path).st_mode)
    got: list[ControlCommand] = []
    server = ControlServer(path, got.append, dict)
    await server.start()
    try:
        assert await _ask(path, {"cmd": "halt"}) == {"ok": True}
        assert got == [ControlCommand("halt")]
    finally:
        await server.close()
