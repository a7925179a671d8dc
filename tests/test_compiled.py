"""The compiled core (``tools/compile_core.py``, mypyc) decides exactly what the interpreted one
does: one recording (the tick bench's 11 v 11 scene, four cameras, the game layer on) is replayed
interpreted and compiled, each in its own process, and every replayed tick's radio frames,
decisions and world compare equal bit for bit (and equal to the recording).

Skipped when ``build/compiled`` is missing or stale: ``./dev test`` builds it first when a C
compiler is present (``SUSANO_AI_COMPILE=0`` turns that off)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from susano_ai.bench.replay import make_recording
from susano_ai.config import load_config

ROOT = Path(__file__).resolve().parent.parent


def _compile_core() -> Any:
    """tools/compile_core.py as a module (tools/ is not a package)."""
    spec = importlib.util.spec_from_file_location("compile_core", ROOT / "tools/compile_core.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# Run in a child process: replay FILE, print one JSON line with a digest of every replayed tick
# and which of the core's modules were loaded as extension modules.
CHILD = r"""
import hashlib, importlib.machinery, json, sys
from pathlib import Path
from susano_ai.recording.records import tick_to_proto
from susano_ai.replay import recorded_config, replay_recording

path = Path(sys.argv[1])
digests = []

def on_tick(rec):
    proto = tick_to_proto(rec)
    h = hashlib.sha256(b"".join(rec.radio_frames))
    for d in proto.decisions:
        h.update(d.SerializeToString())
    h.update(repr(rec.world).encode())
    h.update(repr(rec.intents).encode())
    digests.append(h.hexdigest())

result = replay_recording(path, recorded_config(path), on_tick=on_tick)
suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
compiled = sorted(
    name for name, m in sys.modules.items()
    if name.startswith("susano_ai") and str(getattr(m, "__file__", "")).endswith(suffixes)
)
print(json.dumps({"identical": result.all_identical, "ticks": result.ticks,
                  "digests": digests, "compiled": compiled}))
"""


def _replay(path: Path, pythonpath: Path) -> dict[str, object]:
    """Replay ``path`` in a child with ``pythonpath`` first on its path (the checkout: this
    test's own sources; the compiled folder: its copy of them)."""
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env=env,
        cwd=path.parent,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    out: dict[str, object] = json.loads(done.stdout.splitlines()[-1])
    return out


def test_compiled_replay_is_bit_identical_to_interpreted(tmp_path: Path) -> None:
    tool = _compile_core()
    if not tool.fresh():
        pytest.skip("build/compiled is missing or stale (./dev test builds it with a C compiler)")
    cfg = load_config(["sim"], ["goals.source=play"])
    path = tmp_path / "play.mcap"
    assert make_recording(cfg, 2.0, path) > 100
    plain = _replay(path, ROOT)
    fast = _replay(path, tool.OUT)
    assert plain["compiled"] == []
    expected = sorted(m.removesuffix(".py").replace("/", ".") for m in tool.MODULES)
    assert fast["compiled"] == expected
    assert plain["identical"] and fast["identical"]
    assert plain["ticks"] == fast["ticks"]
    assert plain["digests"] == fast["digests"]
