"""Issue 10, finding 4 (the recorder): nothing the recorder loses is silent.

At 20,000 datagrams/s, 81 of 376 tick records were missing from the file (the recorder dropped
15,820 items and said so only in the log); on a full disk about 2,200 ticks were discarded while
``record_dropped`` stayed 0. Now datagrams may fill only part of the recorder's queue, so a flood
drops datagrams (counted) and never a tick record; every drop and write failure is counted in the
tick records' ``counts`` (``record_*``) and marked in the file by a ``/recording/gap`` message
with the count and time span of what was lost; a failed write cuts the file back to its last good
flush and is tried again, and the file is read back here with the project's reader.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import os
import resource
import shutil
import signal
import sys
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import FakeOpener
from structlog.testing import capture_logs

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.radio.base import NullLink
from susano_ai.recording.reader import RecordedMessage, read_recording, scan
from susano_ai.recording.writer import Recorder, open_recorder
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import Edges
from susano_ai.service.scheduler import ManualWaiter
from susano_ai.tick.record import TOPIC_TICK, TickRecord
from susano_ai.vision.camera import FrameBuilder, Scene
from susano_ai.vision.multicast import free_udp_port

TOPIC_GAP = "/recording/gap"
SIM = CONFIG_DIR / "sim.toml"
BLUE = ((0, -3000.0, 0.0, 0.0), (1, -2000.0, -1500.0, 0.0))
SCENE = Scene(blue=BLUE, yellow=((0, 2000.0, 0.0, math.pi),), ball=(0.0, 0.0))
GUARD_S = 60.0  # a bound on a whole run, never reached when it works
FAILING = "recording: the file cannot be written; dropping (counted) until it can"
JUNK = bytes(range(256)) * 2  # a datagram that is no SSL-Vision packet (rejected, still recorded)


def _cfg(tmp_path: Path, *sets: str) -> Config:
    return load_config(
        [SIM],
        [
            "control.enabled=false",
            "tick.gc_between_ticks=false",
            f'recording.dir="{tmp_path}"',
            *sets,
        ],
    )


def _messages_in_file_order(path: Path) -> list[RecordedMessage]:
    return [m for m in read_recording(path).messages if m.topic in (TOPIC_TICK, TOPIC_GAP)]


# -- a flood: datagrams dropped and counted, every tick record in the file ---------------------

FLOOD_TICKS = 60  # ticks that bring a flood of datagrams
WRITER_FROM = 20  # the writer thread starts only here: until then nothing drains the queue
PER_TICK = 400  # datagrams per tick: more than the datagrams' share of the queue in 8 ticks


async def test_a_flood_drops_datagrams_never_ticks_and_marks_every_gap(tmp_path: Path) -> None:
    cfg = _cfg(tmp_path)
    clock = ManualClock(1_000_000_000)
    recorder = open_recorder(cfg.recording, cfg.to_dict(), label="flood", clock=clock)
    assert isinstance(recorder, Recorder)
    vision = FakeOpener()
    sources = vision.sources

    builder = FrameBuilder(cfg.geometry, seed=3)

    def on_tick(rec: TickRecord) -> None:
        now = clock.now_ns()
        if sources and rec.tick < FLOOD_TICKS:
            frames = [Datagram(now, p, "127.0.0.1:1") for p in builder.build(now, SCENE)]
            junk = [Datagram(now - 1000 + i, JUNK, "127.0.0.1:2") for i in range(PER_TICK)]
            sources[-1].queue += frames + junk
        if rec.tick == WRITER_FROM:
            recorder.start()
        if rec.tick == FLOOD_TICKS:
            daemon.request_stop()

    edges = Edges(
        clock=clock,
        waiter=ManualWaiter(clock),
        link=NullLink(),
        recorder=recorder,
        vision=vision,
        restart_delay_s=0.01,
    )
    daemon = Daemon(cfg, edges, on_tick=on_tick)
    with capture_logs() as logs:
        async with asyncio.timeout(GUARD_S):
            assert await daemon.run() == 0
    got = read_recording(recorder.path)
    assert got.report.complete and not got.report.error
    ticks = got.ticks()
    assert [t.tick for t in ticks] == list(range(daemon.stats.ticks))  # every tick record
    s = recorder.stats()
    per_tick = PER_TICK + len(builder.build(0, SCENE))
    limit = int(cfg.recording.queue_size * cfg.recording.datagram_share)
    # Before the writer started, ticks 1..WRITER_FROM brought their datagrams into a queue that
    # nothing drained: all but the datagrams' share had to be dropped.
    assert s.dropped_datagrams >= WRITER_FROM * per_tick - limit > 0
    assert s.dropped_ticks == 0 and s.queue_full == s.dropped_datagrams
    # The running counters are in the tick records (the flood ended before the last tick).
    assert ticks[-1].counts["record_dropped_datagrams"] == s.dropped_datagrams
    assert ticks[-1].counts["record_dropped_ticks"] == 0
    assert ticks[-1].counts["record_dropped_bytes"] == s.dropped_bytes
    # One gap marker right before each tick whose datagrams were dropped, saying how many.
    gaps = got.topic(TOPIC_GAP)
    assert gaps and sum(g.message.datagrams for g in gaps) == s.dropped_datagrams
    assert sum(g.message.datagram_bytes for g in gaps) == s.dropped_bytes
    assert all(g.message.ticks == 0 and g.message.first_tick == -1 for g in gaps)
    assert len(gaps) == s.gaps
    marked: dict[int, int] = {}
    pending = 0
    for m in _messages_in_file_order(recorder.path):
        if m.topic == TOPIC_GAP:
            pending += m.message.datagrams
            assert m.message.t_first_ns <= m.message.t_last_ns
        else:
            marked[m.message.tick] = pending
            pending = 0
    for k in range(len(ticks) - 1):
        lost_in_tick = ticks[k + 1].counts["record_dropped_datagrams"] - ticks[k].counts.get(
            "record_dropped_datagrams", 0
        )
        assert marked[k] == lost_in_tick, f"tick {k}"
    # Said in the log when the losses began (once per episode of losses), never once per item.
    warnings = [e for e in logs if e["event"].startswith("recording: dropping")]
    assert 1 <= len(warnings) <= 3 < s.dropped_datagrams


# -- a full disk: the real daemon, its file-size limit set from outside (Linux's prlimit) -----


@contextlib.asynccontextmanager
async def _daemon(tmp_path: Path) -> AsyncIterator[asyncio.subprocess.Process]:
    sets = {
        "vision.port": str(free_udp_port()),
        "radio.backend": "none",
        "recording.dir": f'"{tmp_path}"',
        "recording.flush_s": "0.2",
        "control.enabled": "false",
        "log.format": "json",
    }
    args = [sys.executable, "-m", "susano_ai", "run", "--config", str(SIM), "--label", "disk"]
    for key, value in sets.items():
        args += ["--set", f"{key}={value}"]
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    proc = await asyncio.create_subprocess_exec(
        *args, stdout=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE, env=env
    )
    try:
        yield proc
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()


async def _events(proc: asyncio.subprocess.Process) -> AsyncIterator[dict[str, Any]]:
    assert proc.stderr is not None
    while line := await proc.stderr.readline():
        with contextlib.suppress(ValueError):
            event = json.loads(line)
            if isinstance(event, dict):
                yield event


async def _until(events: AsyncIterator[dict[str, Any]], *names: str) -> dict[str, Any]:
    """The next event named one of ``names`` (a status line with a write error counts as
    ``record_error``)."""
    async with asyncio.timeout(GUARD_S):
        async for e in events:
            if e.get("event") in names:
                return e
            if "record_error" in names and e.get("event") == "tick" and e.get("record_error"):
                return e
    raise AssertionError(f"the daemon ended before {names}")


def _set_file_limit(pid: int, soft: int) -> None:
    hard = resource.getrlimit(resource.RLIMIT_FSIZE)[1]
    resource.prlimit(pid, resource.RLIMIT_FSIZE, (soft, hard))


def _tick_indices(messages: list[RecordedMessage]) -> Iterator[int]:
    return (m.message.tick for m in messages if m.topic == TOPIC_TICK)


@pytest.mark.skipif(not hasattr(resource, "prlimit"), reason="prlimit is Linux's")
async def test_a_full_disk_is_counted_marked_and_the_file_stays_readable(tmp_path: Path) -> None:
    async with _daemon(tmp_path) as proc:
        events = _events(proc)
        await _until(events, "tick")
        await _until(events, "tick")  # a second of ticks on disk
        (path,) = tmp_path.glob("susano-*-disk.mcap")
        # The disk fills up: a few KB more and no write gets through.
        _set_file_limit(proc.pid, path.stat().st_size + 4096)
        await _until(events, FAILING, "record_error")
        _set_file_limit(proc.pid, path.stat().st_size)  # full: no retry writes a byte now
        copy = tmp_path / "while-full.mcap"
        shutil.copyfile(path, copy)
        # While the disk is full, the file is readable up to its last good flush: no torn end.
        during = scan(copy)
        assert not during.complete and during.error == "no footer: file not finished"
        early = list(_tick_indices(read_recording(copy).messages))
        assert early and early == sorted(set(early))
        await _until(events, "tick")  # a second of ticks lost on the full disk
        _set_file_limit(proc.pid, resource.RLIM_INFINITY)  # room again
        await _until(events, "recording: writing again")
        await _until(events, "tick")
        proc.send_signal(signal.SIGTERM)
        stopped = await _until(events, "stopped")
        async with asyncio.timeout(GUARD_S):
            assert await proc.wait() == 0

    got = read_recording(path)
    assert got.report.complete and not got.report.error
    ticks = got.ticks()
    gaps = [m.message for m in got.topic(TOPIC_GAP)]
    lost = sum(g.ticks for g in gaps)
    assert lost > 0 and all(g.write_failed == g.ticks + g.datagrams for g in gaps)
    assert all(g.error for g in gaps)
    # Every tick the daemon ran is in the file or counted in a gap marker, which sits where the
    # lost ticks were (tick indices skip the ticks a loaded machine missed: not contiguous).
    in_file = [t.tick for t in ticks]
    assert in_file[: len(early)] == early and in_file == sorted(set(in_file))
    assert len(in_file) + lost == stopped["ticks"]
    before = -1
    for m in _messages_in_file_order(path):
        if m.topic == TOPIC_TICK:
            before = m.message.tick
        elif m.message.ticks:
            after = min(k for k in in_file if k > before)
            assert before < m.message.first_tick <= m.message.last_tick < after
    last = ticks[-1].counts
    assert last["record_dropped_ticks"] == lost
    assert last["record_write_failed"] == sum(g.write_failed for g in gaps)
    assert last["record_write_errors"] >= 1
