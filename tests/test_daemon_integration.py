"""The real daemon, end to end: loopback multicast vision in, an emulated XBee on a pseudo-terminal
out, the MCAP recording read back as the only witness. SIGTERM ends it cleanly; after SIGKILL the
recording is still readable up to its last flush."""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import math
import signal
import sys
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from mcap.reader import make_reader

from susano_ai.clock import MonotonicClock
from susano_ai.config import CONFIG_DIR, load_config
from susano_ai.radio.emulator import RfPayload, XBeeEmulator
from susano_ai.radio.payload import decode_frame
from susano_ai.recording.reader import iter_ticks, scan
from susano_ai.replay import recorded_config, replay_recording
from susano_ai.stats import median
from susano_ai.vision.camera import FrameBuilder, Scene
from susano_ai.vision.multicast import free_udp_port
from susano_ai.vision.publisher import VisionPublisher

SIM = CONFIG_DIR / "sim.toml"
BLUE = ((0, -4000.0, 0.0, 0.0), (1, -2000.0, -2500.0, 0.5), (2, -1000.0, 2500.0, -1.0))
YELLOW = ((0, 2000.0, 0.0, math.pi), (1, 3000.0, 1000.0, math.pi))
SCENE = Scene(blue=BLUE, yellow=YELLOW, ball=(0.0, 0.0))


@dataclass
class Rig:
    tmp: Path
    port: int
    rf: list[bytes]
    rf_event: asyncio.Event
    emulator: XBeeEmulator

    def args(self, *extra: str) -> list[str]:
        sets = {
            "vision.port": str(self.port),
            "radio.port_file": f'"{self.tmp / "xbee-port"}"',
            "recording.dir": f'"{self.tmp}"',
            "control.socket": f'"{self.tmp / "ctl.sock"}"',
            "log.format": "json",
        }
        out = [sys.executable, "-m", "susano_ai", "run", "--config", str(SIM)]
        for key, value in sets.items():
            out += ["--set", f"{key}={value}"]
        return out + list(extra)

    async def start(
        self, label: str, *, stdout: bool = False, stderr: bool = False
    ) -> asyncio.subprocess.Process:
        """The daemon under test, labelled; stdout/stderr piped when asked, else discarded."""
        pipe, null = asyncio.subprocess.PIPE, asyncio.subprocess.DEVNULL
        return await asyncio.create_subprocess_exec(
            *self.args("--label", label),
            stdout=pipe if stdout else null,
            stderr=pipe if stderr else null,
        )


@contextlib.asynccontextmanager
async def rig(tmp_path: Path) -> AsyncIterator[Rig]:
    rf: list[bytes] = []
    event = asyncio.Event()

    def on_rf(p: RfPayload) -> None:
        rf.append(p.data)
        event.set()

    emulator = XBeeEmulator(api_mode=1, on_rf=on_rf, port_file=tmp_path / "xbee-port")
    await emulator.start()
    port = free_udp_port()
    field = load_config([SIM]).geometry
    publisher = VisionPublisher(
        FrameBuilder(field, seed=7),
        lambda t: SCENE,
        MonotonicClock(),
        group="224.5.23.2",
        port=port,
    )
    task = asyncio.create_task(publisher.run())
    try:
        yield Rig(tmp_path, port, rf, event, emulator)
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        await emulator.stop()


async def _wait_frames(r: Rig, n: int, proc: asyncio.subprocess.Process) -> None:
    async with asyncio.timeout(60):
        while len(r.rf) < n:
            if proc.returncode is not None:
                raise AssertionError(f"the daemon exited early with {proc.returncode}")
            r.rf_event.clear()
            await r.rf_event.wait()


async def _cli(*args: str) -> tuple[int, str, str]:
    """Run one susano-ai command to its end: (exit status, stdout, stderr)."""
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "susano_ai",
        *args,
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE,
    )
    try:
        async with asyncio.timeout(60):
            out, err = await proc.communicate()
    finally:
        await _end(proc)
    assert proc.returncode is not None
    return proc.returncode, out.decode(), err.decode()


async def _end(proc: asyncio.subprocess.Process) -> None:
    if proc.returncode is None:
        proc.kill()
        await proc.wait()


async def test_daemon_runs_records_and_stops_cleanly(tmp_path: Path) -> None:
    async with rig(tmp_path) as r:
        proc = await r.start("e2e", stdout=True, stderr=True)
        try:
            await _wait_frames(r, 200, proc)  # about 3.2 s of ticks reached the radio
            proc.send_signal(signal.SIGTERM)
            async with asyncio.timeout(30):
                _, err = await proc.communicate()
        finally:
            await _end(proc)
    assert proc.returncode == 0, err.decode()[-2000:]
    logs = [json.loads(line) for line in err.decode().splitlines() if line.startswith("{")]
    assert any(e.get("event") == "tick" for e in logs)

    files = list(tmp_path.glob("susano-*-e2e.mcap"))
    assert len(files) == 1
    path = files[0]
    report = scan(path)
    assert report.complete and report.indexed and not report.error
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.chunk_indexes, "the finished file has chunk indexes"

    ticks = list(iter_ticks(path))
    assert len(ticks) >= 150
    # about one tick per 16 ms, on the grid
    gaps = [b.t_ns - a.t_ns for a, b in itertools.pairwise(ticks)]
    assert abs(median(gaps) - 16e6) < 1e6
    span = ticks[-1].scheduled_ns - ticks[0].scheduled_ns
    assert len(ticks) >= 0.9 * (span / 16e6 + 1)
    assert [t.tick for t in ticks] == sorted({t.tick for t in ticks})

    # robots' commands point at their goals (the TTP while avoiding, else the target)
    moving = 0
    for rec in ticks:
        if rec.safety != "ok" or rec.world is None:
            continue
        for d in rec.decisions:
            robot = next(x for x in rec.world.own if x.id == d.robot_id)
            c = d.command
            if math.hypot(c.forward, c.left) < 0.05:
                continue
            vx = c.forward * math.cos(robot.theta) - c.left * math.sin(robot.theta)
            vy = c.forward * math.sin(robot.theta) + c.left * math.cos(robot.theta)
            ax, ay = (d.ttp_x, d.ttp_y) if math.isfinite(d.ttp_x) else (d.target_x, d.target_y)
            want = math.atan2(ay - robot.y, ax - robot.x)
            assert abs(math.remainder(math.atan2(vy, vx) - want, math.tau)) < 0.35
            moving += 1
    assert moving > 100

    # stop frames at the end: in the recording and on the radio
    cfg = load_config([SIM])
    tail = ticks[-cfg.safety.stop_ticks_on_exit :]
    assert all(t.safety == "shutdown" for t in tail)
    for t in tail:
        frame = decode_frame(t.radio_frames[0])
        assert frame.commands and all(c.stop for c in frame.commands)
    last_rf = decode_frame(r.rf[-1])
    assert {c.id for c in last_rf.commands} == {0, 1, 2} and all(c.stop for c in last_rf.commands)
    assert ticks[0].link.backend == "xbee"
    assert any(t.link.state == "open" for t in ticks)


async def test_sigkill_leaves_a_recording_readable_to_the_last_flush(tmp_path: Path) -> None:
    async with rig(tmp_path) as r:
        proc = await r.start("killed", stderr=True)
        try:
            assert proc.stderr is not None
            async with asyncio.timeout(60):
                while True:  # the status line (one a second) says when ticks are on disk
                    line = await proc.stderr.readline()
                    if not line:
                        raise AssertionError("the daemon ended before it was killed")
                    with contextlib.suppress(ValueError):
                        event = json.loads(line)
                        if event.get("event") == "tick" and event.get("recorded", 0) >= 100:
                            break
            files = list(tmp_path.glob("susano-*-killed.mcap"))
            assert len(files) == 1
            proc.send_signal(signal.SIGKILL)
            await proc.wait()
        finally:
            await _end(proc)
    path = files[0]
    report = scan(path)
    assert not report.complete
    ticks = list(iter_ticks(path))
    assert len(ticks) >= 50, report  # >= 100 messages were fsync'd, about half of them ticks
    # in order, none twice; not necessarily contiguous: a deadline the scheduler missed on a
    # loaded machine leaves its tick index out (docs/recording.md: tick indices not recorded)
    seq = [t.tick for t in ticks]
    assert seq == sorted(set(seq)), seq


@pytest.mark.parametrize("bad", ["--duration=-1", "--set=vision.port=x"])
async def test_run_refuses_bad_arguments(bad: str, tmp_path: Path) -> None:
    code, _, err = await _cli("run", "--config", str(SIM), bad)
    assert code == 2
    assert err.count("\n") <= 3


async def test_a_recording_replays_bit_for_bit(tmp_path: Path) -> None:
    async with rig(tmp_path) as r:
        proc = await r.start("replay")
        try:
            await _wait_frames(r, 40, proc)
            # a live command in the middle of the run: it is recorded and replayed too
            ctl = f"control.socket={tmp_path / 'ctl.sock'}"
            for args in (["goto", "1", "-500", "-500"], ["halt"], ["resume"], ["status"]):
                code, said, complaint = await _cli(*args, "--config", str(SIM), "--set", ctl)
                assert code == 0, complaint
                await _wait_frames(r, len(r.rf) + 15, proc)  # let the command act a while
            assert json.loads(said)["safety"] in ("ok", "vision_stale")
            await _wait_frames(r, 120, proc)
            proc.send_signal(signal.SIGTERM)
            async with asyncio.timeout(30):
                await proc.wait()
        finally:
            await _end(proc)
    (path,) = tmp_path.glob("susano-*-replay.mcap")
    result = replay_recording(path, recorded_config(path))
    assert result.ticks >= 100
    assert result.all_identical, result.differences
    halted = [t for t in iter_ticks(path) if t.safety == "halt"]
    assert len(halted) >= 10  # between `halt` and `resume`: every robot told to stop
    assert all(all(c.stop for c in decode_frame(t.radio_frames[0]).commands) for t in halted)
    goals = [d for t in iter_ticks(path) for d in t.decisions if d.robot_id == 1]
    assert any(abs(d.target_x + 500.0) < 1.0 and abs(d.target_y + 500.0) < 1.0 for d in goals)

    out = tmp_path / "tuned.mcap"
    code, stdout, _ = await _cli(
        "replay", str(path), "--check", "--set", "planner.sp0=0.5", "--out", str(out)
    )
    assert code == 1  # a changed planner decides differently: --check says so
    assert "differs: tick" in stdout
    assert scan(out).complete and len(list(iter_ticks(out))) == result.ticks

    code, stdout, _ = await _cli("replay", str(path), "--check")
    assert code == 0, stdout


async def test_a_second_daemon_on_the_same_socket_is_refused(tmp_path: Path) -> None:
    async with rig(tmp_path) as r:
        first = await r.start("first")
        try:
            await _wait_frames(r, 5, first)
            second = await r.start("second", stdout=True, stderr=True)
            async with asyncio.timeout(30):
                _, err = await second.communicate()
            assert second.returncode == 1
            assert "another susano-ai daemon" in err.decode()
            assert "Traceback" not in err.decode()
            first.send_signal(signal.SIGTERM)
            async with asyncio.timeout(30):
                await first.wait()
            assert first.returncode == 0
        finally:
            await _end(first)
