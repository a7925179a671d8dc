"""The simulator's edges for real: UDP simulation protocol on 127.0.0.1, the XBee emulator's
pseudo-terminal, vision on loopback multicast, the command line. Ephemeral ports only."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import socket
import sys
import tty
from collections.abc import AsyncIterator, Callable
from pathlib import Path

import pytest

from susano_ai.config import CONFIG_DIR, load_config
from susano_ai.radio import xbee
from susano_ai.radio.payload import encode_frame
from susano_ai.radio.types import RobotCommand
from susano_ai.sim import protocol
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.setup import OpponentStart, RobotStart, SimSetup
from susano_ai.sim.simulator import Simulator
from susano_ai.vision.codec import VisionDecoder
from susano_ai.vision.frames import CameraFrame
from susano_ai.vision.multicast import open_multicast_receiver

GROUP = "224.5.23.2"
TIMEOUT = 10.0


@pytest.fixture
def vision_socket() -> socket.socket:
    sock = open_multicast_receiver(GROUP, 0, "127.0.0.1")
    yield sock
    sock.close()


@pytest.fixture
async def running(tmp_path: Path, vision_socket: socket.socket) -> AsyncIterator[Simulator]:
    port = vision_socket.getsockname()[1]
    cfg = load_config(
        [CONFIG_DIR / "sim.toml"],
        [
            f"sim.vision_port={port}",
            "sim.control_port=0",
            "sim.blue_port=0",
            "sim.yellow_port=0",
            f'sim.xbee_port_file="{tmp_path / "xbee-port"}"',
            "sim.latency_ms=0",
        ],
    )
    setup = SimSetup(
        own=(RobotStart(0, -2000.0, 0.0),),
        opponents=(OpponentStart(1, 2000.0, 0.0, theta=0.0),),
    )
    sim = Simulator(SimulatorCore(cfg, setup), speed=2.0, truth_path=tmp_path / "truth.jsonl")
    await sim.start()
    task = asyncio.create_task(sim.serve())
    try:
        yield sim
    finally:
        sim.request_stop()
        await asyncio.wait_for(task, TIMEOUT)
        await sim.stop()


async def udp_request(port: int, data: bytes) -> bytes:
    loop = asyncio.get_running_loop()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    try:
        sock.connect(("127.0.0.1", port))
        await loop.sock_sendall(sock, data)
        return await asyncio.wait_for(loop.sock_recv(sock, 65536), TIMEOUT)
    finally:
        sock.close()


async def wait_for_robot(
    sock: socket.socket,
    decoder: VisionDecoder,
    color: str,
    rid: int,
    ok: Callable[[float, float], bool],
) -> tuple[float, float]:
    """Read vision packets until robot (color, rid) is seen where ``ok(x, y)`` holds."""
    loop = asyncio.get_running_loop()

    async def scan() -> tuple[float, float]:
        while True:
            data = await loop.sock_recv(sock, 65536)
            for frame in decoder.decode(data, 0):
                if isinstance(frame, CameraFrame):
                    for r in frame.blue if color == "blue" else frame.yellow:
                        if r.id == rid and ok(r.x, r.y):
                            return r.x, r.y

    return await asyncio.wait_for(scan(), TIMEOUT)


async def test_teleport_over_the_control_port(
    running: Simulator, vision_socket: socket.socket
) -> None:
    control = protocol.SimulatorControl(
        ball=None,
        robots=(protocol.RobotTeleport("blue", 0, 1000.0, -1500.0, 0.0, None, None, None, None),),
        speed=None,
    )
    answer = await udp_request(running.ports["control"], protocol.encode_simulator_command(control))
    assert protocol.decode_response_errors(answer) == []
    decoder = VisionDecoder(running.core.config.geometry)
    x, _ = await wait_for_robot(
        vision_socket, decoder, "blue", 0, lambda x, y: abs(x - 1000.0) < 20 and abs(y + 1500) < 20
    )
    assert abs(x - 1000.0) < 20.0


async def test_robot_control_moves_an_opponent(
    running: Simulator, vision_socket: socket.socket
) -> None:
    data = protocol.encode_robot_control([protocol.Move(1, "local", (1.0, 0.0, 0.0))])
    answer = await udp_request(running.ports["yellow"], data)
    assert protocol.decode_response_errors(answer) == []
    decoder = VisionDecoder(running.core.config.geometry)
    await wait_for_robot(vision_socket, decoder, "yellow", 1, lambda x, y: x > 2100.0)
    bad = await udp_request(running.ports["yellow"], b"\x0a\xff")
    assert protocol.decode_response_errors(bad)[0][0] == "PARSE"


async def test_radio_through_the_xbee_pty_drives_an_own_robot(
    running: Simulator, vision_socket: socket.socket, tmp_path: Path
) -> None:
    port = (tmp_path / "xbee-port").read_text().strip()
    assert port == running.xbee_port
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        tty.setraw(fd)
        decoder = VisionDecoder(running.core.config.geometry)
        loop = asyncio.get_running_loop()
        stop = asyncio.Event()

        async def transmit() -> None:  # the daemon's job: a command every 16 ms
            seq = 0
            while not stop.is_set():
                payload = encode_frame(seq, [RobotCommand(0, forward=1.0)])
                os.write(fd, xbee.tx16(payload, api_mode=running.core.config.radio.api_mode))
                seq += 1
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), 0.016)

        sender = loop.create_task(transmit())
        try:
            await wait_for_robot(vision_socket, decoder, "blue", 0, lambda x, y: x > -1800.0)
        finally:
            stop.set()
            await sender
    finally:
        os.close(fd)
    assert running.core.counters.radio_commands > 0
    assert running.core.counters.radio_rejected == 0


async def test_truth_file_has_poses_and_a_summary(
    tmp_path: Path, vision_socket: socket.socket
) -> None:
    cfg = load_config(
        [CONFIG_DIR / "sim.toml"],
        [
            f"sim.vision_port={vision_socket.getsockname()[1]}",
            "sim.control_port=0",
            "sim.blue_port=0",
            "sim.yellow_port=0",
            f'sim.xbee_port_file="{tmp_path / "port"}"',
        ],
    )
    core = SimulatorCore(
        cfg, SimSetup(own=(RobotStart(0, 0.0, 0.0),), opponents=(OpponentStart(0, 100.0, 0.0),))
    )
    sim = Simulator(core, speed=50.0, truth_path=tmp_path / "t.jsonl")
    await sim.run(0.2)
    lines = [json.loads(line) for line in (tmp_path / "t.jsonl").read_text().splitlines()]
    assert any("contact" in line for line in lines)  # they start overlapping
    assert any("robots" in line for line in lines)
    assert lines[-1]["summary"]["sim_time_s"] == pytest.approx(0.2, abs=0.002)
    assert not (tmp_path / "port").exists()  # removed with the emulator


async def test_command_line_prints_the_pty_and_exits_0_on_sigterm(tmp_path: Path) -> None:
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "susano_ai",
        "simulator",
        "--set",
        "sim.control_port=0",
        "--set",
        "sim.blue_port=0",
        "--set",
        "sim.yellow_port=0",
        "--set",
        f'sim.xbee_port_file="{tmp_path / "port"}"',
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE,
    )
    try:
        assert proc.stdout is not None
        first = await asyncio.wait_for(proc.stdout.readline(), 30.0)
        assert first.startswith(b"xbee: /dev/")
        line = first.decode().split()[1]
        assert (tmp_path / "port").read_text().strip() == line
        await asyncio.wait_for(proc.stdout.readline(), 30.0)
        await asyncio.wait_for(proc.stdout.readline(), 30.0)
        proc.send_signal(signal.SIGTERM)
        rest, err = await asyncio.wait_for(proc.communicate(), 30.0)
        assert proc.returncode == 0, err.decode()
        assert b"simulator: sim_time_s" in rest
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
