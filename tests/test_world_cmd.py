"""``susano-ai world`` as a real subprocess against its embedded vision source on loopback."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import pty
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

from susano_ai.cli import main
from susano_ai.commands.world import world_json, world_table
from susano_ai.config import load_config
from susano_ai.field import FieldGeometry
from susano_ai.vision.multicast import free_udp_port
from susano_ai.world import BallState, RobotState, WorldState

REPO = Path(__file__).resolve().parents[1]
TIMEOUT = 60.0


def world_cmd(*extra: str) -> list[str]:
    port = free_udp_port()
    return [
        sys.executable,
        "-m",
        "susano_ai",
        "world",
        "--demo",
        "--set",
        f"vision.port={port}",
        *extra,
    ]


def check_object(obj: dict[str, Any]) -> None:
    assert set(obj) == {"t", "own", "opponents", "ball"}
    assert isinstance(obj["t"], float)
    for robot in obj["own"] + obj["opponents"]:
        assert set(robot) == {"id", "x", "y", "theta", "vx", "vy"}
        assert -7000 < robot["x"] < 7000 and -5000 < robot["y"] < 5000
    if obj["ball"] is not None:
        assert set(obj["ball"]) == {"x", "y", "vx", "vy"}


def test_demo_json_lines_for_one_second() -> None:
    done = subprocess.run(
        world_cmd("--json", "--duration", "1", "--rate", "20"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) >= 5
    objects = [json.loads(line) for line in lines]
    for obj in objects:
        check_object(obj)
    last = objects[-1]
    assert [r["id"] for r in last["own"]] == list(range(6))  # blue (sim.toml) circling at -x
    assert all(r["x"] < 0 for r in last["own"])
    assert [r["id"] for r in last["opponents"]] == list(range(6))
    assert last["ball"] is not None
    assert "rejected: none" in done.stderr and "accepted: detection" in done.stderr


async def test_ctrl_c_ends_it_cleanly_with_code_0() -> None:
    proc = await asyncio.create_subprocess_exec(
        *world_cmd("--json"),
        cwd=REPO,
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE,
    )
    try:
        assert proc.stdout is not None and proc.stderr is not None
        first = await asyncio.wait_for(proc.stdout.readline(), TIMEOUT)
        check_object(json.loads(first))
        proc.send_signal(signal.SIGINT)
        _, err = await asyncio.wait_for(proc.communicate(), TIMEOUT)
        assert proc.returncode == 0
        assert b"vision:" in err and b"Traceback" not in err
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()


def test_the_table_and_json_of_a_world() -> None:
    field = load_config([REPO / "config" / "sim.toml"]).geometry
    world = WorldState(
        t_ns=0,
        own=(RobotState(1, -1234.56, 7.0, 1.23456, 0.1234, -2.0),),
        opponents=(),
        ball=BallState(10.0, 20.0, 1.0, 0.0),
        field=field,
    )
    obj = world_json(1.23456, world)
    assert obj == {
        "t": 1.235,
        "own": [{"id": 1, "x": -1234.6, "y": 7.0, "theta": 1.235, "vx": 0.123, "vy": -2.0}],
        "opponents": [],
        "ball": {"x": 10.0, "y": 20.0, "vx": 1.0, "vy": 0.0},
    }
    cfg = load_config([REPO / "config" / "sim.toml"])
    text = world_table(1.0, world, cfg)
    assert "own    1    -1235        7" in text and "ball" in text
    assert isinstance(field, FieldGeometry)


def test_bad_arguments_are_usage_errors(capsys: Any) -> None:
    for argv in (["world", "--rate", "0"], ["world", "--duration", "abc"]):
        try:
            main(argv)
        except SystemExit as exc:
            assert exc.code == 2
        else:
            raise AssertionError("expected a usage error")
    assert "expected a positive number" in capsys.readouterr().err


def test_a_bad_interface_is_a_clear_error() -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "susano_ai",
            "world",
            "--duration",
            "1",
            "--set",
            "vision.interface=192.0.2.1",
            "--set",
            f"vision.port={free_udp_port()}",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert done.returncode == 1
    assert "cannot join the group" in done.stderr and "Traceback" not in done.stderr


async def test_on_a_terminal_the_table_is_redrawn_in_place() -> None:
    main_fd, child_fd = pty.openpty()
    proc = await asyncio.create_subprocess_exec(
        *world_cmd("--duration", "1", "--rate", "10"),
        cwd=REPO,
        stdout=child_fd,
        stderr=asyncio.subprocess.PIPE,
    )
    os.close(child_fd)
    output = bytearray()
    loop = asyncio.get_running_loop()

    def readable() -> None:  # drain the terminal while the child writes, so it never blocks
        try:
            output.extend(os.read(main_fd, 65536))
        except OSError:  # EIO once the child has closed the terminal
            loop.remove_reader(main_fd)

    loop.add_reader(main_fd, readable)
    try:
        _, err = await asyncio.wait_for(proc.communicate(), TIMEOUT)
        assert proc.returncode == 0, err
        with contextlib.suppress(OSError):
            while chunk := os.read(main_fd, 65536):  # what is left after the exit
                output.extend(chunk)
    finally:
        loop.remove_reader(main_fd)
        os.close(main_fd)
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    text = output.decode(errors="replace")
    assert text.count("\x1b[H\x1b[J") >= 3
    assert "team  id" in text and "own " in text and "opp " in text
