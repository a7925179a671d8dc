"""The terminal side of ``sim`` and the logs: no escape codes with NO_COLOR even on a terminal,
the standard library's logging through structlog, and no simulator left behind by a ``sim``
killed with SIGKILL. (A piped ``sim`` is checked in tests/test_inspect.py, on its shared run.)"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import pty
import select
import signal
import subprocess
import sys
from pathlib import Path

from susano_ai.logs import configure_logging, use_colour

sys.path.insert(0, str(Path(__file__).parent))
from sim_cli import sim_command


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _read_until(fd: int, marker: bytes, seen: bytes = b"", timeout_s: float = 60) -> bytes:
    while marker not in seen:
        ready, _, _ = select.select([fd], [], [], timeout_s)
        assert ready, f"{marker!r} never came: {seen[-500:]!r}"
        try:
            chunk = os.read(fd, 4096)
        except OSError:  # the other side closed the terminal
            break
        if not chunk:
            break
        seen += chunk
    return seen


def test_colour_only_on_a_terminal_and_never_with_no_color(monkeypatch: object) -> None:
    env = dict(os.environ)
    try:
        os.environ.pop("NO_COLOR", None)
        assert use_colour(_Tty()) and not use_colour(io.StringIO())
        os.environ["NO_COLOR"] = "1"
        assert not use_colour(_Tty())
        out = _Tty()
        configure_logging("info", "console", out)
        logging.getLogger("somelib").warning("careful %d", 3)
        assert "careful 3" in out.getvalue() and "\x1b" not in out.getvalue()
    finally:
        os.environ.clear()
        os.environ.update(env)


def test_stdlib_logging_goes_through_structlog() -> None:
    out = io.StringIO()
    configure_logging("info", "json", out)
    logging.getLogger("asyncio").error("Task was destroyed but it is pending: %s", "t1")
    logging.getLogger("asyncio").debug("below the level")
    (line,) = out.getvalue().splitlines()
    event = json.loads(line)
    assert event["event"] == "Task was destroyed but it is pending: t1"
    assert event["level"] == "error" and event["logger"] == "asyncio"
    configure_logging("info", "json", out)  # configuring again does not add a second handler
    logging.getLogger("x").warning("once")
    assert out.getvalue().count('"once"') == 1


def test_no_color_on_a_terminal_means_no_escape_codes(tmp_path: Path) -> None:
    env = dict(os.environ, NO_COLOR="1")
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        sim_command(tmp_path, "--duration", "1.5"),
        stdin=subprocess.DEVNULL,
        stdout=slave,
        stderr=slave,
        env=env,
    )
    os.close(slave)
    try:
        seen = _read_until(master, b"plot it:")
        seen = _read_until(master, b"\x00never", seen, timeout_s=30)  # to the end of output
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    assert b"tick " in seen and b"robot 1:" in seen
    assert b"\x1b" not in seen


def _children(pid: int) -> list[int]:
    text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    return [int(x) for x in text.split()]


def test_sigkill_of_sim_leaves_no_simulator(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        sim_command(tmp_path, "--duration", "60"),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
    )
    pidfds: list[int] = []
    try:
        assert proc.stdout is not None
        while b"recording:" not in proc.stdout.readline():  # the simulator is up, daemon running
            assert proc.poll() is None
        children = _children(proc.pid)
        assert children, "sim has its simulator child"
        pidfds = [os.pidfd_open(child) for child in children]
        for child in children:
            assert os.getpgid(child) != os.getpgid(proc.pid)  # its own process group
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        for fd in pidfds:  # a pidfd is readable once its process has ended
            ready, _, _ = select.select([fd], [], [], 2.0)
            assert ready, "the simulator outlived sim by more than 2 s"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for fd in pidfds:
            with contextlib.suppress(ProcessLookupError):  # a simulator left over: ended here
                signal.pidfd_send_signal(fd, signal.SIGKILL)
            os.close(fd)


def test_ctrl_c_reaches_sim_alone(tmp_path: Path) -> None:
    """Ctrl-C in a terminal signals the foreground process group: with the simulator in a group
    of its own, only ``sim`` gets it, stops the robots and the recording, then the simulator
    (no "xbee port lost" from a simulator that went first, no doubled prefix)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        sim_command(tmp_path, "--duration", "60"),
        stdin=slave,
        stdout=slave,
        stderr=slave,
        start_new_session=True,  # its own group, as a shell's foreground job
    )
    os.close(slave)
    try:
        seen = _read_until(master, b"tick     32")
        os.killpg(proc.pid, signal.SIGINT)
        seen = _read_until(master, b"plot it:", seen)
        seen = _read_until(master, b"\x00never", seen, timeout_s=30)
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    text = seen.decode(errors="replace")
    assert "robot 1:" in text
    assert "port lost" not in text and "simulator: simulator:" not in text


def test_hints_name_the_program_as_it_was_started(tmp_path: Path) -> None:
    """Outside ./dev the closing hint names the program the user started: ``python -m
    susano_ai`` as such, the venv's script by its path when it is not the one on PATH, and
    plain ``susano-ai`` when it is."""
    sys.path.insert(0, str(Path(__file__).parent))
    from test_replay_cli import T0, write_log

    log = tmp_path / "a.log"
    write_log(log, [(T0, 20)])
    script = str(Path(sys.executable).parent / "susano-ai")
    env = {k: v for k, v in os.environ.items() if k != "SUSANO_AI_DEV"}
    hidden = dict(env, PATH="/usr/bin:/bin")  # the venv's bin not on PATH
    shown = dict(env, PATH=f"{Path(script).parent}:/usr/bin:/bin")
    runs = [
        ([sys.executable, "-m", "susano_ai"], hidden, f"{sys.executable} -m susano_ai plot"),
        ([script], hidden, f"{script} plot"),
        (["susano-ai"], shown, "susano-ai plot"),
    ]
    for k, (program, run_env, hint) in enumerate(runs):
        out = tmp_path / f"o{k}.mcap"
        cmd = [*program, "replay", str(log), "--config", "sim", "--out", str(out)]
        done = subprocess.run(cmd, capture_output=True, env=run_env, timeout=120, check=False)
        assert done.returncode == 0, done.stderr
        assert f"plot it: {hint} {out}\n" in done.stdout.decode()
