"""Issue 10, finding 10: every configuration mistake is one clear line and exit status 2.

A non-UTF-8 file gave a traceback; an invalid ``vision.interface`` or group was accepted and the
vision edge restarted every 0.5 s for ever; unknown formation keys and duplicate robot ids were
accepted; a start that failed left an empty recording file behind. Each case runs the real
``susano-ai run`` on a temporary profile (loopback only, bounded by ``--duration``).
"""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest

from susano_ai.vision.multicast import free_udp_port

NOT_HERE = "203.0.113.77"  # TEST-NET-3: documentation only, no machine's address


def _base(tmp_path: Path) -> Path:
    """A profile that runs here: loopback vision on a free port, no radio, no referee."""
    path = tmp_path / "base.toml"
    path.write_text(
        f"""
[team]
color = "blue"
side = "negative"

[vision]
port = {free_udp_port()}
interface = "127.0.0.1"

[referee]
enabled = false
interface = "127.0.0.1"

[radio]
backend = "none"

[recording]
dir = "{tmp_path / "recordings"}"

[control]
socket = "{tmp_path / "ctl.sock"}"

[log]
level = "error"
format = "json"
"""
    )
    return path


def _run(tmp_path: Path, body: str) -> subprocess.CompletedProcess[str]:
    """``susano-ai run`` with the base profile and then ``match.toml`` holding ``body`` (Latin-1
    bytes, so a non-ASCII letter makes a file that is not UTF-8)."""
    mine = tmp_path / "match.toml"
    mine.write_bytes(body.encode("latin-1"))
    cmd = [sys.executable, "-m", "susano_ai", "run", "--config", str(_base(tmp_path))]
    return subprocess.run(
        [*cmd, "--config", str(mine), "--duration", "3"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )


def _only_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _no_recording(tmp_path: Path) -> None:
    left = list((tmp_path / "recordings").glob("*.mcap"))
    assert not left, f"a failed start left {left}"


CASES = {
    "not utf-8": ('[goals]\nscenario = "caf\xe9"\n', "match.toml: not UTF-8 text"),
    "interface not this machine's": (
        f'[vision]\ninterface = "{NOT_HERE}"\n',
        f"vision.interface: '{NOT_HERE}' is not an address of this machine",
    ),
    "interface not an address": (
        '[vision]\ninterface = "eth0"\n',
        "vision.interface: 'eth0' is not an IPv4 address",
    ),
    "group not multicast": (
        '[vision]\ngroup = "10.1.2.3"\n',
        "vision.group: '10.1.2.3' is not a multicast group",
    ),
    "short group": (
        '[referee]\ngroup = "224.5.23"\n',
        "referee.group: '224.5.23' is not an IPv4 address",
    ),
    "unknown formation key": (
        "[goals.formations]\nkickof = [[0.0, 0.0]]\n",
        "unknown key 'goals.formations.kickof' (known: default, halt, stop,",
    ),
    "duplicate robot id": (
        "[team]\nrobot_ids = [0, 1, 2, 1]\n",
        "team.robot_ids: robot id 1 is given twice",
    ),
    "duplicate formation spot": (
        "[goals.formations]\nstop = [[-1000.0, 0.0], [-2000.0, 0.0], [-1000.0, 0.0]]\n",
        "goals.formations.stop: spot [-1000.0, 0.0] is given twice",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_config_mistake_is_one_line_and_exit_2(case: str, tmp_path: Path) -> None:
    if case == "interface not this machine's":
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            probe.bind((NOT_HERE, 0))
            pytest.skip(f"{NOT_HERE} is an address of this machine")
        except OSError:
            pass
        finally:
            probe.close()
    body, message = CASES[case]
    done = _run(tmp_path, body)
    line = _only_line(done.stderr)
    assert done.returncode == 2, line
    assert line.startswith("susano-ai: config error: ") and message in line, line
    if case != "interface not this machine's":  # the others are found in the file, named
        assert f"{tmp_path / 'match.toml'}: " in line, line
    _no_recording(tmp_path)


def test_a_start_that_fails_leaves_no_recording(tmp_path: Path) -> None:
    (tmp_path / "ctl.sock").write_text("not a socket\n")  # the control socket cannot be made
    done = _run(tmp_path, "")
    line = _only_line(done.stderr)
    assert done.returncode == 1 and "ctl.sock" in line, line
    _no_recording(tmp_path)
