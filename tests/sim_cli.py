"""Running ``susano-ai sim`` as a user does, on loopback and ephemeral ports only (a helper of
tests/test_inspect.py and tests/test_terminal.py; not a test module)."""

from __future__ import annotations

import sys
from pathlib import Path

from susano_ai.vision.multicast import free_udp_port


def sim_command(tmp: Path, *extra: str) -> list[str]:
    """``python -m susano_ai sim`` with every port ephemeral, no control socket, the recording
    and the XBee port file under ``tmp``."""
    port = free_udp_port()
    sets = {
        "recording.dir": f'"{tmp}"',
        "sim.vision_port": port,
        "vision.port": port,
        "sim.control_port": 0,
        "sim.blue_port": 0,
        "sim.yellow_port": 0,
        "sim.xbee_port_file": f'"{tmp / "xbee-port"}"',
        "control.enabled": "false",
    }
    cmd = [sys.executable, "-m", "susano_ai", "sim", *extra]
    for key, value in sets.items():
        cmd += ["--set", f"{key}={value}"]
    return cmd


def recording_of(tmp: Path) -> Path:
    (path,) = tmp.glob("susano-*.mcap")
    return path
