"""The recording: tick records round trip, real MCAP files written and read back, finished files
fully indexed, torn files recovered chunk by chunk, drops counted, the Foxglove scene."""

from __future__ import annotations

import dataclasses
import errno
import itertools
import json
import math
import os
import selectors
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import IO, cast

import pytest
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import breakup_chunk
from mcap_protobuf.decoder import DecoderFactory

from susano_ai.config import load_config
from susano_ai.field import FieldGeometry
from susano_ai.planner.types import BodyVelocity, Decision
from susano_ai.recording.reader import (
    RecordingError,
    iter_datagrams,
    iter_gaps,
    iter_ticks,
    read_config,
    read_metadata,
    read_recording,
    scan,
)
from susano_ai.recording.records import decode_tick, encode_tick, proto_to_tick, tick_to_proto
from susano_ai.recording.scene import FRAME_ID, build_scene
from susano_ai.recording.writer import (
    TOPIC_GAP,
    WRITER_NICE,
    NullRecorder,
    Recorder,
    open_recorder,
    recording_path,
)
from susano_ai.settings import RecordingSettings
from susano_ai.tick.record import (
    TOPIC_REFEREE,
    TOPIC_SCENE,
    TOPIC_TICK,
    TOPIC_VISION,
    LinkStatus,
    RawDatagram,
    TickRecord,
)
from susano_ai.world import BallState, RobotState, WorldState

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / "recording" / "ticks-v1.mcap"
FIELD = FieldGeometry(
    name="div-a-2026",
    length=12000.0,
    width=9000.0,
    goal_width=1800.0,
    goal_depth=180.0,
    boundary_width=300.0,
    boundary_width_goal_line=600.0,
    penalty_depth=1800.0,
    penalty_width=3600.0,
)
NAN = float("nan")


# ---------------------------------------------------------------------------------------------
# Building records


def make_tick(i: int, robots: int = 6, period_ns: int = 16_000_000) -> TickRecord:
    t = 1_000_000_000 + i * period_ns
    own = tuple(
        RobotState(k, -3000.0 + 10.0 * i, 400.0 * k - 2000.0, 0.01 * i, 0.6, 0.0, 0.1, t - 5)
        for k in range(robots)
    )
    opp = tuple(RobotState(k, 2000.0, 400.0 * k - 2000.0, math.pi) for k in range(robots))
    world = WorldState(t, own, opp, BallState(10.0 * i, 0.0, 1.0, 0.0, t - 3), FIELD)
    decisions = tuple(
        Decision(
            robot_id=k,
            target_x=3000.0,
            target_y=400.0 * k - 2000.0,
            dist_to_target=6000.0 - 10.0 * i,
            blocker_id=-1 if k % 2 else k,
            side=(k % 3) - 1,
            ttp_x=NAN if k % 2 else 0.0,
            ttp_y=NAN if k % 2 else 100.0,
            inside_ecr=False,
            cap_distance=3.0,
            cap_turning=math.inf,
            cap_rule=3.0,
            sp_max=3.0,
            speed=min(3.0, 0.04 * i),
            heading=0.0,
            command=BodyVelocity(min(3.0, 0.04 * i), 0.0, 0.0),
            settled=False,
        )
        for k in range(robots)
    )
    return TickRecord(
        tick=i,
        t_ns=t,
        scheduled_ns=t - 1000,
        lateness_ns=1000,
        predict_ns=t + period_ns,
        vision_age_ns=4_000_000,
        safety="ok",
        referee_command="FORCE_START",
        world=world,
        decisions=decisions,
        radio_frames=(bytes([0x7E, 0, 5, i % 256]),),
        link=LinkStatus("xbee", "open", {"frames_sent": i, "write_errors": 0}),
        stage_ns={"ingest": 20_000, "plan": 150_000, "encode": 10_000},
        counts={"late_ticks": 0, "vision_rejected_outside": i // 10},
        errors=("planner: robot 3: ZeroDivisionError",) if i == 7 else (),
    )


def rec_settings(tmp_path: Path, **kw: object) -> RecordingSettings:
    base: dict[str, object] = {"dir": tmp_path, "flush_s": 1.0, "queue_size": 4096}
    base.update(kw)
    return RecordingSettings(**base)  # type: ignore[arg-type]


def write_recording(path: Path, ticks: int, *, chunk_every: int = 0, **kw: object) -> Recorder:
    """Ticks plus 2 vision datagrams per tick and a referee datagram every 10 ticks; a chunk is
    ended every ``chunk_every`` ticks (0: only by the time-based flush)."""
    recorder = Recorder(
        path, rec_settings(path.parent, **kw), config={"team": {"color": "blue"}, "n": 1}
    )
    recorder.start()
    for i in range(ticks):
        rec = make_tick(i)
        for cam in range(2):
            recorder.record_datagram(TOPIC_VISION, rec.t_ns - 100 + cam, bytes([cam, i % 256]) * 40)
        if i % 10 == 0:
            recorder.record_datagram(TOPIC_REFEREE, rec.t_ns - 50, b"ref%d" % i, "10.0.0.1:10003")
        assert recorder.record_tick(rec)
        if chunk_every and (i + 1) % chunk_every == 0:
            assert recorder.request_flush()
    recorder.close()
    return recorder


def _norm(rec: object) -> object:
    if isinstance(rec, TickRecord):
        link = dataclasses.replace(rec.link, counters=dict(sorted(rec.link.counters.items())))
        return dataclasses.replace(
            rec,
            link=link,
            stage_ns=dict(sorted(rec.stage_ns.items())),
            counts=dict(sorted(rec.counts.items())),
        )
    return rec


def same(a: object, b: object) -> bool:
    """Equal including NaNs in the same places (repr shows every field, nan as 'nan'); map
    fields compare as sorted (protobuf maps keep no order)."""
    return repr(_norm(a)) == repr(_norm(b))


# ---------------------------------------------------------------------------------------------
# Round trip (Hypothesis)

any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e7, max_value=1e7)
i64 = st.integers(min_value=-(2**63), max_value=2**63 - 1)
small = st.integers(min_value=-(2**31), max_value=2**31 - 1)
text = st.text(max_size=20)

robots = st.builds(RobotState, small, any_float, any_float, any_float, any_float, any_float,
                   any_float, i64)  # fmt: skip
balls = st.builds(BallState, any_float, any_float, any_float, any_float, i64)
fields = st.builds(FieldGeometry, text, *([finite] * 11))
worlds = st.builds(
    WorldState,
    i64,
    st.lists(robots, max_size=4).map(tuple),
    st.lists(robots, max_size=4).map(tuple),
    st.none() | balls,
    fields,
)
decisions = st.builds(
    Decision,
    robot_id=small,
    target_x=any_float,
    target_y=any_float,
    dist_to_target=any_float,
    blocker_id=small,
    side=st.integers(-1, 1) | small,
    ttp_x=any_float,
    ttp_y=any_float,
    inside_ecr=st.booleans(),
    cap_distance=any_float,
    cap_turning=any_float,
    cap_rule=any_float,
    sp_max=any_float,
    speed=any_float,
    heading=any_float,
    command=st.builds(BodyVelocity, any_float, any_float, any_float),
    settled=st.booleans(),
    note=text,
)
counters = st.dictionaries(text, i64, max_size=4)
ticks = st.builds(
    TickRecord,
    tick=i64,
    t_ns=i64,
    scheduled_ns=i64,
    lateness_ns=i64,
    predict_ns=i64,
    vision_age_ns=i64,
    safety=st.sampled_from(["ok", "vision_stale", "halt", "shutdown"]) | text,
    referee_command=text,
    world=st.none() | worlds,
    decisions=st.lists(decisions, max_size=3).map(tuple),
    radio_frames=st.lists(st.binary(max_size=40), max_size=3).map(tuple),
    link=st.builds(LinkStatus, text, text, counters),
    stage_ns=counters,
    counts=counters,
    errors=st.lists(text, max_size=3).map(tuple),
)


@given(ticks)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_tick_record_round_trips_through_protobuf(rec: TickRecord) -> None:
    back = proto_to_tick(tick_to_proto(rec))
    assert same(back, rec)
    assert same(decode_tick(encode_tick(rec)), rec)


def test_round_trip_keeps_nan_infinity_and_absent_ball() -> None:
    rec = make_tick(3)
    back = decode_tick(encode_tick(rec))
    assert math.isnan(back.decisions[1].ttp_x) and back.decisions[1].cap_turning == math.inf
    assert back.world is not None and back.world.ball is not None
    no_ball = dataclasses.replace(rec, world=None)
    assert decode_tick(encode_tick(no_ball)).world is None
    empty_ball = WorldState(1, (), (), None, FIELD)
    r2 = TickRecord(1, 1, 1, 0, 1, -1, "halt", "", empty_ball)
    assert decode_tick(encode_tick(r2)).world == empty_ball


def test_decode_tick_rejects_garbage_with_value_error() -> None:
    with pytest.raises(ValueError, match="TickRecord"):
        decode_tick(b"\xff\xff\xff\xff")


# ---------------------------------------------------------------------------------------------
# Real files


def test_finished_file_is_valid_and_fully_indexed(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    rec = write_recording(path, 120, chunk_every=25)
    st_ = rec.stats()
    assert st_.error == "" and st_.dropped == 0 and st_.queued == 0
    assert st_.bytes == path.stat().st_size
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        stats = summary.statistics
        assert stats.message_count == st_.written
        assert stats.chunk_count == len(summary.chunk_indexes) >= 5
        by_topic = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
        assert by_topic[TOPIC_TICK] == 120
        assert by_topic[TOPIC_VISION] == 240
        assert by_topic[TOPIC_REFEREE] == 12
        assert by_topic[TOPIC_SCENE] == sum(by_topic.values()) - 372 > 0
        for ci in summary.chunk_indexes:
            assert ci.message_index_offsets, "every chunk has message indexes"
        assert {s.name for s in summary.schemas.values()} == {
            "susano_ai.record.TickRecord",
            "susano_ai.record.Datagram",
            "foxglove.SceneUpdate",
            "susano_ai.record.Gap",
        }
        assert len(summary.metadata_indexes) == 2 and len(summary.attachment_indexes) == 1
        # log_time is the record's own time, and matches publish_time
        decoded = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, proto in decoded.iter_decoded_messages(topics=[TOPIC_TICK]):
            assert message.log_time == message.publish_time == proto.t_ns
            assert channel.message_encoding == "protobuf"

    got = read_recording(path)
    assert got.report.complete and got.report.indexed and got.report.error == ""
    assert got.report.messages == st_.written and got.report.undecodable == 0
    ticks_back = got.ticks()
    assert [t.tick for t in ticks_back] == list(range(120))
    assert same(ticks_back[7], make_tick(7))
    assert ticks_back[7].errors == ("planner: robot 3: ZeroDivisionError",)


def test_datagrams_config_and_metadata_read_back(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write_recording(path, 30)
    vision = list(iter_datagrams(path, TOPIC_VISION))
    assert len(vision) == 60
    first_t = make_tick(0).t_ns
    assert vision[0] == RawDatagram(first_t - 100, bytes([0, 0]) * 40, "")
    referee = list(iter_datagrams(path, TOPIC_REFEREE))
    assert [d.data for d in referee] == [b"ref0", b"ref10", b"ref20"]
    assert referee[0].source == "10.0.0.1:10003"
    assert read_config(path) == {"team": {"color": "blue"}, "n": 1}
    run = read_metadata(path)["susano-ai/run"]
    assert run["version"] and run["hostname"] and int(run["start_unix_ns"]) > 0
    with pytest.raises(ValueError):
        list(iter_datagrams(path, "/nope"))


def test_whole_config_is_stored_as_json(tmp_path: Path) -> None:
    cfg = load_config([ROOT / "config" / "sim.toml"])
    path = tmp_path / "cfg.mcap"
    recorder = Recorder(path, cfg.recording, config=cfg.to_dict())
    recorder.start()
    recorder.close()
    assert read_config(path) == json.loads(json.dumps(cfg.to_dict(), default=str))
    got = read_recording(path)
    assert json.loads(got.report.attachments["config.json"]) == read_config(path)


def _chunk_layout(path: Path) -> list[tuple[int, int]]:
    """(end offset, message count) of every chunk of a finished file."""
    out = []
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        for ci in summary.chunk_indexes:
            fh.seek(ci.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(fh))
            n = sum(1 for r in breakup_chunk(chunk) if type(r).__name__ == "Message")
            out.append((ci.chunk_start_offset + ci.chunk_length, n))
    return out


def test_torn_file_recovers_every_complete_chunk_at_any_cut(tmp_path: Path) -> None:
    path = tmp_path / "full.mcap"
    write_recording(path, 100, chunk_every=10, scene_hz=0.0)
    data = path.read_bytes()
    layout = _chunk_layout(path)
    assert len(layout) == 10
    full = [m.data for m in read_recording(path).messages]
    torn = tmp_path / "torn.mcap"
    cuts = sorted({*range(8, len(data), max(1, len(data) // 150)), *(e for e, _ in layout)})
    cuts += [e - 1 for e, _ in layout] + [e + 1 for e, _ in layout] + [len(data) - 1]
    for cut in cuts:
        torn.write_bytes(data[:cut])
        got = read_recording(torn)  # never raises
        want = sum(n for end, n in layout if end <= cut)
        assert got.report.messages == want, f"cut at {cut}"
        assert [m.data for m in got.messages] == full[:want]
        assert not got.report.complete
        ticks_back = [proto_to_tick(m.message) for m in got.messages if m.topic == TOPIC_TICK]
        assert [t.tick for t in ticks_back] == list(range(len(ticks_back)))
        if want:
            assert got.report.error
    assert scan(path).complete


def test_damaged_chunk_is_skipped_and_counted(tmp_path: Path) -> None:
    path = tmp_path / "full.mcap"
    write_recording(path, 40, chunk_every=10, scene_hz=0.0, compression="none")
    layout = _chunk_layout(path)
    data = bytearray(path.read_bytes())
    data[layout[1][0] - 40] ^= 0xFF  # inside the second chunk's payload
    torn = tmp_path / "bad.mcap"
    torn.write_bytes(bytes(data[: layout[3][0] + 5]))  # and no footer
    rep = scan(torn)
    assert rep.bad_chunks == 1 and rep.chunks == 3
    assert rep.messages == sum(n for i, (_e, n) in enumerate(layout[:4]) if i != 1)


def test_not_a_recording_gives_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="cannot open"):
        scan(tmp_path / "missing.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello, world")
    with pytest.raises(RecordingError, match="not an MCAP"):
        scan(junk)
    magic_only = tmp_path / "magic.mcap"
    magic_only.write_bytes(bytes([137, 77, 67, 65, 80, 48, 13, 10]) + os.urandom(500))
    rep = scan(magic_only)  # garbage after the magic: stops cleanly
    assert rep.messages == 0 and rep.error


def _child_code(path: Path) -> str:
    return textwrap.dedent(
        f"""
        import sys, time
        sys.path.insert(0, {str(ROOT)!r})
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from pathlib import Path
        from test_recording import make_tick, rec_settings
        from susano_ai.recording.writer import Recorder
        path = Path({str(path)!r})
        r = Recorder(path, rec_settings(path.parent, flush_s=0.05))
        r.start()
        seen = 0
        i = 0
        while True:
            r.record_tick(make_tick(i))
            i += 1
            s = r.stats()
            if s.flushes != seen:
                seen = s.flushes
                print("flushed", s.flushed, s.bytes, flush=True)
            time.sleep(0.002)  # pacing like a tick loop, not synchronisation
        """
    )


def _lines(proc: subprocess.Popen[str], timeout_s: float) -> Iterator[str]:
    assert proc.stdout is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            if sel.select(timeout=deadline - time.monotonic()):
                line = proc.stdout.readline()
                if not line:
                    return
                yield line
    finally:
        sel.close()


def test_sigkilled_writer_leaves_a_file_readable_up_to_the_last_flush(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", _child_code(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        flushed = 0
        flushes = 0
        for line in _lines(proc, 60.0):
            _, n, size = line.split()
            flushed = int(n)
            flushes += 1
            assert path.stat().st_size >= int(size)
            if flushes >= 4 and flushed > 0:
                break
        if flushes < 4:
            proc.kill()
            _, err = proc.communicate(timeout=30)
            pytest.fail(f"the child reported {flushes} flushes; stderr: {err[-2000:]}")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
    assert proc.returncode == -signal.SIGKILL
    got = read_recording(path)
    assert not got.report.complete
    assert got.report.messages >= flushed
    ticks_back = got.ticks()
    assert [t.tick for t in ticks_back] == list(range(len(ticks_back)))
    assert same(ticks_back[-1], make_tick(len(ticks_back) - 1))
    assert read_metadata(path)["susano-ai/run"]["flush_s"] == "0.05"
    assert len(list(iter_ticks(path))) == len(ticks_back)


# ---------------------------------------------------------------------------------------------
# Queue, lifecycle, paths


def test_full_queue_drops_and_counts_without_blocking(tmp_path: Path) -> None:
    path = tmp_path / "drops.mcap"
    recorder = Recorder(path, rec_settings(tmp_path, queue_size=8))
    # Not started yet: nothing drains the queue, so the ninth item on has to be dropped.
    accepted = [recorder.record_tick(make_tick(i)) for i in range(20)]
    assert accepted == [True] * 8 + [False] * 12
    assert not recorder.record_datagram(TOPIC_VISION, 1, b"x")
    s = recorder.stats()
    assert (s.dropped, s.dropped_ticks, s.dropped_datagrams, s.queued) == (13, 12, 1, 8)
    recorder.start()
    recorder.close()
    recorder.close()  # idempotent
    assert not recorder.record_tick(make_tick(99))
    assert recorder.stats().dropped_ticks == 13
    assert [t.tick for t in iter_ticks(path)] == list(range(8))
    assert scan(path).complete


def test_datagrams_fill_only_their_share_and_every_gap_is_marked(tmp_path: Path) -> None:
    path = tmp_path / "share.mcap"
    recorder = Recorder(path, rec_settings(tmp_path, queue_size=40, datagram_share=0.5))
    # Not started: nothing drains. 20 datagrams fit (half of 40), the rest of the queue is kept
    # for the tick records.
    expected = [[True] * 9, [True] * 9, [True] * 2 + [False] * 7, [False] * 9, [False] * 9]
    for i in range(5):
        rec = make_tick(i)
        kept = [
            recorder.record_datagram(TOPIC_VISION, rec.t_ns - 9 + k, b"v" * 10) for k in range(9)
        ]
        assert kept == expected[i]
        assert recorder.record_tick(rec)
    s = recorder.stats()
    assert (s.dropped_datagrams, s.dropped_ticks, s.dropped_bytes, s.queue_full) == (25, 0, 250, 25)
    assert s.counts()["record_dropped_datagrams"] == 25
    recorder.start()
    assert recorder.sync()
    recorder.close()
    got = read_recording(path)
    assert [t.tick for t in got.ticks()] == [0, 1, 2, 3, 4]
    gaps = got.gaps()
    # one marker before each tick whose datagrams were dropped: 7 of tick 2, 9 of 3 and of 4
    assert [(g.datagrams, g.datagram_bytes, g.ticks) for g in gaps] == [
        (7, 70, 0),
        (9, 90, 0),
        (9, 90, 0),
    ]
    t2 = make_tick(2).t_ns
    assert (gaps[0].t_first_ns, gaps[0].t_last_ns) == (t2 - 7, t2 - 1)
    order = [m.topic for m in got.messages if m.topic in (TOPIC_TICK, TOPIC_GAP)]
    assert order == [TOPIC_TICK] * 2 + [TOPIC_GAP, TOPIC_TICK] * 3
    assert list(iter_gaps(path)) == gaps and recorder.stats().gaps == 3


class TinyDisk:
    """A real file on a disk with room for ``room`` bytes: a write past it is cut short, the
    next one fails with ENOSPC, as a full file system does. ``room`` can be changed."""

    def __init__(self, path: Path, room: int) -> None:
        self.fh = open(path, "xb", buffering=0)  # noqa: SIM115 - closed by the recorder
        self.room = room

    def write(self, data: bytes) -> int:
        free = self.room - self.fh.tell()
        if free <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        return self.fh.write(bytes(data[:free]))

    def __getattr__(self, name: str) -> object:
        return getattr(self.fh, name)


def test_a_full_disk_is_counted_marked_and_retried(tmp_path: Path) -> None:
    path = tmp_path / "full.mcap"
    disks: list[TinyDisk] = []

    def open_file(p: Path) -> IO[bytes]:
        disks.append(TinyDisk(p, 1 << 30))
        return cast(IO[bytes], disks[-1])

    recorder = Recorder(path, rec_settings(tmp_path, flush_s=60.0), open_file=open_file)
    recorder.start()
    for i in range(160):
        rec = make_tick(i)
        recorder.record_datagram(TOPIC_VISION, rec.t_ns - 5, b"d" * 100)
        recorder.record_tick(rec)
        if i == 29:
            assert recorder.sync()
            good = path.stat().st_size
        if i == 40:
            disks[0].room = path.stat().st_size + 3000  # the disk fills during the next flush
            assert not recorder.sync()
            assert path.stat().st_size == good  # cut back to the last good flush
            # readable up to there, no torn end
            assert scan(path).error == "no footer: file not finished"
            assert [t.tick for t in iter_ticks(path)] == list(range(30))
        if i == 120:
            disks[0].room = 1 << 30
            assert recorder.sync()
    recorder.close()
    s = recorder.stats()
    # ticks 0..40 were written when the disk filled, kept in memory and written on the retry;
    # 41..120 came while the file could not be written
    assert (s.dropped_ticks, s.dropped_datagrams, s.dropped_bytes) == (80, 80, 8000)
    assert s.write_failed == 160 and s.queue_full == 0 and s.write_errors == 1
    assert not s.failing and s.error.startswith("OSError: [Errno 28]")
    got = read_recording(path)
    assert got.report.complete
    assert [t.tick for t in got.ticks()] == list(range(41)) + list(range(121, 160))
    (gap,) = got.gaps()
    assert (gap.ticks, gap.datagrams, gap.first_tick, gap.last_tick) == (80, 80, 41, 120)
    assert gap.t_first_ns == make_tick(41).t_ns - 5 and gap.t_last_ns == make_tick(120).t_ns
    assert gap.write_failed == 160 and "No space left" in gap.error


def test_a_disk_still_full_at_close_loses_what_was_not_flushed(tmp_path: Path) -> None:
    path = tmp_path / "still-full.mcap"
    disks: list[TinyDisk] = []

    def open_file(p: Path) -> IO[bytes]:
        disks.append(TinyDisk(p, 1 << 30))
        return cast(IO[bytes], disks[-1])

    recorder = Recorder(path, rec_settings(tmp_path, flush_s=60.0), open_file=open_file)
    recorder.start()
    for i in range(20):
        recorder.record_tick(make_tick(i))
    assert recorder.sync()
    disks[0].room = path.stat().st_size  # full
    for i in range(20, 30):
        recorder.record_tick(make_tick(i))
    recorder.close()
    s = recorder.stats()
    assert s.failing and s.write_errors >= 1
    assert s.dropped_ticks == 10 == s.write_failed  # written, never in the file: counted
    assert [t.tick for t in iter_ticks(path)] == list(range(20))
    assert scan(path).error == "no footer: file not finished"


def test_a_header_that_cannot_be_written_leaves_no_file(tmp_path: Path) -> None:
    path = tmp_path / "no-room.mcap"
    recorder = Recorder(
        path, rec_settings(tmp_path), open_file=lambda p: cast(IO[bytes], TinyDisk(p, 100))
    )
    with pytest.raises(OSError, match="No space left"):
        recorder.start()
    assert not path.exists()


def test_lifecycle_rules(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    never = Recorder(path, rec_settings(tmp_path))
    never.close()
    assert not path.exists(), "a recorder never started creates no file"
    r = Recorder(path, rec_settings(tmp_path))
    r.start()
    with pytest.raises(RuntimeError):
        r.start()
    r.close()
    with pytest.raises(FileExistsError):
        Recorder(path, rec_settings(tmp_path)).start()
    with pytest.raises(ValueError, match="datagram topic"):
        r.record_datagram("/tick", 1, b"")


@pytest.mark.skipif(sys.platform != "linux", reason="per-thread niceness is Linux's")
def test_the_writer_thread_runs_at_a_lower_priority_than_the_loop(tmp_path: Path) -> None:
    r = Recorder(tmp_path / "nice.mcap", rec_settings(tmp_path))
    r.start()
    try:
        tid = r.writer_thread_id
        assert tid is not None and tid != threading.get_native_id()
        loop_nice = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        assert os.getpriority(os.PRIO_PROCESS, tid) == min(19, loop_nice + WRITER_NICE)
    finally:
        r.close()


def test_empty_started_file_is_valid(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    r = Recorder(path, rec_settings(tmp_path))
    r.start()
    r.close()
    rep = scan(path)
    assert rep.complete and rep.messages == 0 and rep.error == ""


def test_recording_path_and_open_recorder(tmp_path: Path) -> None:
    s = rec_settings(tmp_path / "rec")
    now = datetime(2026, 7, 3, 14, 5, 9)
    assert recording_path(s, now) == tmp_path / "rec" / "susano-20260703-140509.mcap"
    assert recording_path(s, now, "final").name == "susano-20260703-140509-final.mcap"
    with pytest.raises(ValueError, match="label"):
        recording_path(s, now, "../etc")
    assert isinstance(open_recorder(rec_settings(tmp_path, enabled=False)), NullRecorder)
    first = open_recorder(s, now=now)
    assert isinstance(first, Recorder)
    first.start()
    first.close()
    second = open_recorder(s, now=now)
    assert isinstance(second, Recorder)
    assert second.path.name == "susano-20260703-140509-2.mcap"
    null = NullRecorder()
    null.start()
    assert not null.record_tick(make_tick(0))
    null.close()
    assert null.stats().written == 0


def test_scene_is_written_at_scene_hz(tmp_path: Path) -> None:
    path = tmp_path / "scene.mcap"
    write_recording(path, 125, scene_hz=15.0)  # 2 s of ticks at 16 ms
    got = read_recording(path, topics=[TOPIC_SCENE])
    n = got.report.topic_counts[TOPIC_SCENE]
    assert n == 30  # 15 Hz on a fixed grid over 1.984 s (not 12.5 Hz: 80 ms between pictures)
    times = [m.log_time_ns for m in got.messages]
    # each picture at the first tick at or after its due time: never more than a tick late
    assert all(1e9 / 15 - 16e6 <= b - a <= 1e9 / 15 + 16e6 for a, b in itertools.pairwise(times))
    assert all(
        e.lifetime.ToNanoseconds() > 0
        for m in got.messages
        for e in m.message.entities
        if e.id != "field"
    )
    assert all(isinstance(m.message, SceneUpdate) for m in got.messages)


# ---------------------------------------------------------------------------------------------
# Scene


def test_scene_for_a_full_field_of_22_robots() -> None:
    rec = make_tick(40, robots=11)
    scene = build_scene(rec)
    parsed = SceneUpdate.FromString(scene.SerializeToString())
    assert parsed == scene
    ids = [e.id for e in scene.entities]
    assert len(ids) == len(set(ids))
    robots_ = [e for e in scene.entities if e.id.startswith(("own-", "opp-"))]
    assert len(robots_) == 22
    for e in robots_:
        assert e.frame_id == FRAME_ID
        assert len(e.cylinders) == 1 and len(e.arrows) == 1
        cyl = e.cylinders[0]
        assert cyl.size.x == pytest.approx(0.18)  # metres
        assert abs(cyl.pose.position.x) < 7.0 and abs(cyl.pose.position.y) < 5.0
    own_colour = robots_[0].cylinders[0].color
    opp_colour = next(e for e in robots_ if e.id.startswith("opp-")).cylinders[0].color
    assert (own_colour.r, own_colour.b) != (opp_colour.r, opp_colour.b)
    own3 = next(e for e in robots_ if e.id == "own-3")
    q = own3.arrows[0].pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(rec.world.own[3].theta)  # type: ignore[union-attr]
    ball = next(e for e in scene.entities if e.id == "ball")
    assert ball.spheres[0].pose.position.x == pytest.approx(0.4)
    field_lines = next(e for e in scene.entities if e.id == "field").lines
    assert len(field_lines) >= 6
    xs = [p.x for line in field_lines for p in line.points]
    assert max(xs) == pytest.approx(6.0 + 0.18)  # goal back, metres
    paths = next(e for e in scene.entities if e.id == "paths")
    assert len(paths.lines) == 11
    with_ttp = [len(line.points) for line in paths.lines]
    assert sorted(set(with_ttp)) == [2, 3]  # robot -> target, robot -> TTP -> target


def test_scene_without_world_or_with_non_finite_values() -> None:
    assert len(build_scene(TickRecord(0, 0, 0, 0, 0, -1, "ok", "", None)).entities) == 0
    rec = make_tick(0, robots=2)
    assert rec.world is not None
    bad = WorldState(
        rec.world.t_ns, (RobotState(0, NAN, 0.0, 0.0),), (), BallState(NAN, 0.0), FIELD
    )
    scene = build_scene(TickRecord(0, 0, 0, 0, 0, -1, "ok", "", bad, rec.decisions))
    own0 = next(e for e in scene.entities if e.id == "own-0")
    assert len(own0.cylinders) == 0
    assert len(next(e for e in scene.entities if e.id == "ball").spheres) == 0


# ---------------------------------------------------------------------------------------------
# Golden file: recordings made by this version stay readable by later versions


def _write_golden(path: Path) -> None:
    r = Recorder(path, RecordingSettings(dir=path.parent, scene_hz=0.0), config={"golden": 1})
    r.start()
    for i in range(5):
        r.record_datagram(TOPIC_VISION, make_tick(i).t_ns - 10, b"vision%d" % i)
        r.record_tick(make_tick(i, robots=2))
    r.close()


def test_golden_recording_still_reads() -> None:
    if os.environ.get("SUSANO_REGEN_GOLDEN"):
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        GOLDEN.unlink(missing_ok=True)
        _write_golden(GOLDEN)
    got = read_recording(GOLDEN)
    assert got.report.complete and got.report.error == ""
    ticks_back = got.ticks()
    assert len(ticks_back) == 5
    for i, t in enumerate(ticks_back):
        assert same(t, make_tick(i, robots=2))
    assert [d.data for d in iter_datagrams(GOLDEN, TOPIC_VISION)] == [
        b"vision%d" % i for i in range(5)
    ]
    assert read_config(GOLDEN) == {"golden": 1}


def test_recording_bench_runs_end_to_end() -> None:
    from susano_ai.bench.recording import run_recording_bench

    result = run_recording_bench(ticks=40, compression="lz4", flush_s=0.05)
    assert result["dropped"] == 0
    assert result["written"] >= 40 * 5  # ticks + 4 datagrams each (+ scenes)
    assert result["convert_us"]["median"] > 0 and result["tick_bytes"] > 1000


def test_a_record_that_cannot_be_encoded_is_skipped_and_counted(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    recorder = Recorder(path, rec_settings(tmp_path))
    recorder.start()
    recorder.record_tick(make_tick(0))
    bad = dataclasses.replace(make_tick(1), errors=("\udcff not utf-8",))
    recorder.record_tick(bad)
    recorder.record_datagram(TOPIC_VISION, 5, "not bytes")  # type: ignore[arg-type]
    recorder.record_tick(make_tick(2))
    recorder.close()
    s = recorder.stats()
    assert s.bad_records == 2 and s.error == "" and s.last_bad
    assert [t.tick for t in iter_ticks(path)] == [0, 2]
    assert scan(path).complete
