"""A kick end to end: the running daemon is told (a live goto with a kick) to drive into the ball
and kick it, and the simulated ball leaves: over the emulated XBee's radio payload, and over the
official simulation protocol (``radio.backend = "sim"``). The simulator is a child process; the
ball is read back from its ground truth."""

from __future__ import annotations

import asyncio
import contextlib
import json
import sys
from pathlib import Path

import pytest

from susano_ai.config import load_config
from susano_ai.service.app import serve
from susano_ai.service.daemon import Daemon
from susano_ai.tick.goals import ControlCommand
from susano_ai.tick.record import TickRecord
from susano_ai.vision.multicast import free_udp_port

SCENARIO = """
name = "kick"
field = "div-a-2026"

[robot]
id = 1
start = [-1500.0, 0.0]
target = [-1500.0, 0.0]
"""


async def _simulator(tmp: Path, vision_port: int) -> tuple[asyncio.subprocess.Process, int]:
    (tmp / "kick.toml").write_text(SCENARIO)
    sets = {
        "sim.vision_port": vision_port,
        "sim.control_port": 0,
        "sim.blue_port": 0,
        "sim.yellow_port": 0,
        "sim.xbee_port_file": f'"{tmp / "xbee-port"}"',
    }
    cmd = [sys.executable, "-m", "susano_ai", "simulator", "--scenario", str(tmp / "kick.toml")]
    cmd += ["--config", "sim", "--truth", str(tmp / "truth.jsonl")]
    for key, value in sets.items():
        cmd += ["--set", f"{key}={value}"]
    child = await asyncio.create_subprocess_exec(
        *cmd, stdout=asyncio.subprocess.PIPE, stdin=asyncio.subprocess.DEVNULL
    )
    assert child.stdout is not None
    async with asyncio.timeout(30):
        while True:
            line = (await child.stdout.readline()).decode()
            assert line, "the simulator exited before starting"
            if line.startswith("sim protocol on"):
                return child, int(line.split("blue ")[1].split(",")[0])


async def _kick(tmp: Path, backend: str) -> list[tuple[float, float]]:
    """The ball's positions (ground truth) while robot 1 is told to kick it at 3 m/s."""
    vision_port = free_udp_port()
    child, blue_port = await _simulator(tmp, vision_port)
    try:
        cfg = load_config(
            ["sim"],
            [
                f"vision.port={vision_port}",
                f'radio.backend="{backend}"',
                f'radio.port_file="{tmp / "xbee-port"}"',
                f"radio.sim_blue_port={blue_port}",
                f'recording.dir="{tmp}"',
                "control.enabled=false",
                'goals.source="idle"',
            ],
        )
        seen = asyncio.Event()
        daemons: list[Daemon] = []

        def on_tick(rec: TickRecord) -> None:
            if rec.world is not None and rec.world.ball is not None and rec.world.own:
                seen.set()

        runner = asyncio.create_task(
            serve(cfg, label="kick", on_tick=on_tick, started=lambda d, _p: daemons.append(d))
        )
        try:
            async with asyncio.timeout(20):
                await seen.wait()
            # drive through the ball's place, facing it, with the kicker armed
            daemons[0].submit(ControlCommand("goto", robot=1, x=100.0, y=0.0, theta=0.0, kick=3.0))
            await asyncio.sleep(4.0)  # the scenario's own time: the robot drives and kicks
        finally:
            if daemons:
                daemons[0].request_stop()
            async with asyncio.timeout(30):
                assert await runner == 0
    finally:
        if child.returncode is None:
            child.terminate()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(10):
                    await child.wait()
            if child.returncode is None:
                child.kill()
                await child.wait()
    lines = [json.loads(line) for line in (tmp / "truth.jsonl").read_text().splitlines()]
    return [(b["ball"]["x"], b["ball"]["y"]) for b in lines if b.get("ball")]


@pytest.mark.parametrize("backend", ["xbee", "sim"])
async def test_a_kick_command_kicks_the_simulated_ball(tmp_path: Path, backend: str) -> None:
    balls = await _kick(tmp_path, backend)
    assert balls and abs(balls[0][0]) < 50.0  # it lay on the centre spot
    # a push at the robot's 1 m/s or so would leave it near the goto point; a 3 m/s kick sends
    # it well beyond
    assert max(x for x, _ in balls) > 1500.0, balls[-1]
