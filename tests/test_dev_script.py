"""``./dev`` as issue 16 found it: ``./dev help`` prints the help and nothing of the script
itself, and ``./dev run`` keeps the caller's folder, so a relative path works from anywhere."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from test_replay_cli import T0, write_log

ROOT = Path(__file__).resolve().parent.parent
DEV = ROOT / "dev"


def test_dev_help_is_the_help_only() -> None:
    done = subprocess.run([str(DEV), "help"], capture_output=True, timeout=30, check=True)
    lines = done.stdout.decode().splitlines()
    assert lines[0].startswith("Developer entry point")
    assert any(line.strip().startswith("./dev run ARGS") for line in lines)
    assert not any("set -euo" in line or line.startswith("#") for line in lines)


def test_dev_run_keeps_the_callers_folder(tmp_path: Path) -> None:
    venv = ROOT / ".venv"
    stamp = venv / ".installed-run"
    want = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if not stamp.is_file() or stamp.read_text().strip() != want:
        pytest.skip("./dev would install into .venv first (pyproject.toml changed): not here")
    write_log(tmp_path / "x.log", [(T0, 20)])
    env = {k: v for k, v in os.environ.items() if k != "SUSANO_AI_DEV"}
    done = subprocess.run(
        [str(DEV), "run", "inspect", "./x.log"],
        cwd=tmp_path,
        capture_output=True,
        timeout=120,
        check=False,
        env=env,
    )
    assert done.returncode == 0, done.stderr.decode()
    assert done.stdout.decode().startswith("x.log: finished")
