"""A second team AI drives the opponents through the official simulation protocol: the simulator
runs the scenario's yellow robots, and a yellow daemon (radio.backend = "sim") sends them
RobotControl over UDP while both read the simulator's SSL-Vision."""

from __future__ import annotations

import asyncio
import contextlib
import math
import re
import sys
from pathlib import Path

from susano_ai.config import CONFIG_DIR
from susano_ai.recording.reader import iter_ticks
from susano_ai.vision.multicast import free_udp_port

SIM = CONFIG_DIR / "sim.toml"


async def test_a_yellow_daemon_drives_the_opponents_over_the_sim_protocol(tmp_path: Path) -> None:
    port = free_udp_port()
    common = ["--set", f"vision.port={port}", "--set", f"sim.vision_port={port}"]
    simulator = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "susano_ai", "simulator", "--scenario", "sim-default",
        "--config", str(SIM), *common,
        "--set", "sim.control_port=0", "--set", "sim.blue_port=0", "--set", "sim.yellow_port=0",
        "--set", f'sim.xbee_port_file="{tmp_path / "xbee"}"',
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.DEVNULL,
    )  # fmt: skip
    yellow = None
    try:
        assert simulator.stdout is not None
        yellow_port = None
        async with asyncio.timeout(30):
            while yellow_port is None:
                line = (await simulator.stdout.readline()).decode()
                assert line, "the simulator ended before it said where it listens"
                found = re.search(r"yellow (\d+)", line)
                yellow_port = int(found.group(1)) if found else None
        yellow = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "susano_ai", "run", "--config", str(SIM), *common,
            "--set", "team.color=yellow", "--set", "team.side=positive",
            "--set", "radio.backend=sim", "--set", f"radio.sim_yellow_port={yellow_port}",
            "--set", "goals.source=idle", "--set", f'recording.dir="{tmp_path}"',
            "--set", f'control.socket="{tmp_path / "yellow.sock"}"', "--label", "yellow",
            "--duration", "6", "--set", "log.format=json",
            stdout=asyncio.subprocess.DEVNULL,
            stderr=asyncio.subprocess.PIPE,
        )  # fmt: skip
        assert yellow.stderr is not None
        async with asyncio.timeout(30):  # until the daemon says its control socket is open
            while b'"control socket"' not in (line := await yellow.stderr.readline()):
                assert line, "the yellow daemon ended early"
        # The yellow team's robot 3 stands at the centre; in yellow's own frame (its goal at
        # -x, i.e. SSL-Vision's +x) send it toward (-1000, 1500).
        goto = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "susano_ai", "goto", "3", "-1000", "1500",
            "--set", f'control.socket="{tmp_path / "yellow.sock"}"',
            stdout=asyncio.subprocess.DEVNULL,
            stderr=asyncio.subprocess.DEVNULL,
        )  # fmt: skip
        assert await goto.wait() == 0
        async with asyncio.timeout(60):
            await yellow.communicate()
            assert yellow.returncode == 0
    finally:
        for proc in (yellow, simulator):
            if proc is not None and proc.returncode is None:
                with contextlib.suppress(ProcessLookupError):
                    proc.kill()
                await proc.wait()
    (path,) = tmp_path.glob("susano-*-yellow.mcap")
    ticks = [t for t in iter_ticks(path) if t.world is not None]
    assert ticks and ticks[0].link.backend == "sim"
    assert max(t.link.counters.get("responses", 0) for t in ticks) > 100
    last = ticks[-1].world
    assert last is not None
    robot = last.own_robot(3)
    assert robot is not None
    assert math.dist((robot.x, robot.y), (-1000.0, 1500.0)) < 100.0
