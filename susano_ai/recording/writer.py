"""The MCAP recorder: the tick loop hands it records, one writer thread puts them in the file.

``record_tick`` and ``record_datagram`` never block: they put the item in a bounded queue and,
when the queue is full, drop it and count the drop. One writer thread (started by
:meth:`Recorder.start`, never by the constructor) converts, compresses and writes. At least every
``recording.flush_s`` the thread closes the current chunk (``mcap.writer.Writer.flush``), flushes
Python's buffer and ``fsync``s the file, so a crash or a power loss loses at most about that much.
:meth:`Recorder.close` drains the queue and ``finish()``es the writer, so the file is valid and
fully indexed (summary, statistics, chunk and message indexes).

Channels (docs/recording.md): ``/tick`` (susano_ai.record.TickRecord, one per tick),
``/vision/raw`` and ``/referee/raw`` (susano_ai.record.Datagram, as received), ``/scene``
(foxglove.SceneUpdate at ``recording.scene_hz``). Every message's ``log_time`` and
``publish_time`` are set explicitly to the record's own time on the injected clock.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import re
import socket
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import IO, Any, Protocol

from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.well_known import MessageEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_protobuf.schema import register_schema

from .. import __version__
from ..clock import Clock
from ..proto import susano_record_pb2 as pb
from ..settings import RecordingSettings
from ..tick.record import (
    DATAGRAM_TOPICS,
    TOPIC_CONTROL,
    TOPIC_REFEREE,
    TOPIC_SCENE,
    TOPIC_TICK,
    TOPIC_VISION,
    TickRecord,
)
from .records import datagram_to_proto, tick_to_proto
from .scene import build_scene

METADATA_CONFIG = "susano-ai/config"
METADATA_RUN = "susano-ai/run"
ATTACHMENT_CONFIG = "config.json"
PROFILE = "susano-ai"
# Chunks are closed by the periodic flush; this only caps a chunk when data arrives very fast.
CHUNK_SIZE = 4 * 1024 * 1024

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
_LABEL = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


def recording_path(settings: RecordingSettings, now: datetime, label: str = "") -> Path:
    """``DIR/susano-YYYYmmdd-HHMMSS[-label].mcap``; a label is 1-64 of ``[A-Za-z0-9_.-]``."""
    if label and not _LABEL.match(label):
        raise ValueError(f"recording label {label!r}: use 1-64 letters, digits, '_', '.', '-'")
    suffix = f"-{label}" if label else ""
    return Path(settings.dir) / f"susano-{now:%Y%m%d-%H%M%S}{suffix}.mcap"


@dataclass(frozen=True, slots=True)
class RecorderStats:
    """A snapshot of the recorder. ``written`` messages are in the file (maybe not yet flushed);
    ``flushed`` of them were on disk (fsync'd) at the last flush; ``dropped`` were never queued
    (queue full, or recorder closed); ``bytes`` is the file size at the last flush;
    ``last_flush_ns`` is ``time.monotonic_ns()`` at the last flush (0: none yet);
    ``bad_records`` could not be encoded (skipped; ``last_bad`` says why); ``error`` is the first
    write error, after which nothing more is written."""

    path: str
    written: int = 0
    flushed: int = 0
    dropped: int = 0
    dropped_ticks: int = 0
    dropped_datagrams: int = 0
    queued: int = 0
    bytes: int = 0
    flushes: int = 0
    last_flush_ns: int = 0
    scenes: int = 0
    bad_records: int = 0
    last_bad: str = ""
    error: str = ""


class TickRecorder(Protocol):
    """What the service calls: :class:`Recorder` writes a file, :class:`NullRecorder` nothing."""

    def start(self) -> None: ...

    def request_flush(self) -> bool: ...

    def record_tick(self, rec: TickRecord) -> bool: ...

    def record_datagram(
        self, topic: str, t_recv_ns: int, data: bytes, source: str = ""
    ) -> bool: ...

    def close(self) -> None: ...

    def stats(self) -> RecorderStats: ...


class NullRecorder:
    """Recording disabled: same interface, records nothing."""

    def __init__(self) -> None:
        self._closed = False

    def start(self) -> None:
        return None

    def request_flush(self) -> bool:
        return False

    def record_tick(self, rec: TickRecord) -> bool:
        return False

    def record_datagram(self, topic: str, t_recv_ns: int, data: bytes, source: str = "") -> bool:
        return False

    def close(self) -> None:
        self._closed = True

    def stats(self) -> RecorderStats:
        return RecorderStats(path="")


_STOP = object()
_FLUSH = object()


class _Channels:
    """The MCAP writer with its channels registered (writer thread only, after start)."""

    def __init__(self, writer: McapWriter) -> None:
        self.writer = writer
        tick_schema = register_schema(writer, pb.TickRecord)
        dgram_schema = register_schema(writer, pb.Datagram)
        scene_schema = register_schema(writer, SceneUpdate)
        enc = MessageEncoding.Protobuf
        self.ids: dict[str, int] = {
            TOPIC_TICK: writer.register_channel(TOPIC_TICK, enc, tick_schema),
            TOPIC_VISION: writer.register_channel(TOPIC_VISION, enc, dgram_schema),
            TOPIC_REFEREE: writer.register_channel(TOPIC_REFEREE, enc, dgram_schema),
            TOPIC_CONTROL: writer.register_channel(TOPIC_CONTROL, enc, dgram_schema),
            TOPIC_SCENE: writer.register_channel(TOPIC_SCENE, enc, scene_schema),
        }
        self.sequence: dict[str, int] = dict.fromkeys(self.ids, 0)

    def write(self, topic: str, t_ns: int, data: bytes) -> None:
        seq = self.sequence[topic]
        self.sequence[topic] = seq + 1
        self.writer.add_message(
            channel_id=self.ids[topic],
            log_time=t_ns,
            data=data,
            publish_time=t_ns,
            sequence=seq & 0xFFFFFFFF,
        )


class Recorder:
    """Writes one MCAP file at ``path`` (which must not exist yet).

    ``config`` (plain data, e.g. ``Config.to_dict()``) is stored as JSON in the metadata record
    ``susano-ai/config`` and as the attachment ``config.json``; ``susano-ai/run`` holds the version,
    start times and host name. ``clock`` (the service's injected clock) dates the attachment and
    is written as ``start_clock_ns`` so clock times can be related to wall time.
    ``block=True`` is for offline writers (replay): a full queue makes them wait for the writer
    thread instead of dropping; the live daemon never blocks.
    """

    def __init__(
        self,
        path: Path,
        settings: RecordingSettings,
        *,
        config: Mapping[str, Any] | None = None,
        clock: Clock | None = None,
        label: str = "",
        block: bool = False,
    ) -> None:
        self.path = Path(path)
        self._block = block
        self._put_timeout = 10.0 if block else None  # a dead writer thread must not hang us
        self._settings = settings
        self._config = dict(config) if config is not None else {}
        self._clock = clock
        self._label = label
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=settings.queue_size)
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._file: IO[bytes] | None = None
        self._channels: _Channels | None = None
        self._closed = False
        self._scene_period_ns = int(1e9 / settings.scene_hz) if settings.scene_hz > 0 else 0
        self._last_scene_ns: int | None = None
        # Counters: the drop counters are written by producers (under the lock), the rest only by
        # the writer thread; stats() reads them all.
        self._dropped_ticks = 0
        self._dropped_datagrams = 0
        self._written = 0
        self._flushed = 0
        self._bytes = 0
        self._flushes = 0
        self._last_flush_ns = 0
        self._scenes = 0
        self._bad_records = 0
        self._last_bad = ""
        self._error = ""

    # -- the loop's side ---------------------------------------------------------------------

    def start(self) -> None:
        """Create the file, write header, metadata and schemas, and start the writer thread.

        Raises OSError when the file cannot be created (e.g. it exists, or no permission)."""
        if self._thread is not None or self._closed:
            raise RuntimeError("a Recorder is started once")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "xb")  # noqa: SIM115 - closed by the writer thread
        try:
            writer = McapWriter(
                fh,
                chunk_size=CHUNK_SIZE,
                compression=_COMPRESSION[self._settings.compression],
            )
            writer.start(profile=PROFILE, library=f"susano-ai/{__version__}")
            self._write_header_records(writer)
            self._channels = _Channels(writer)
            writer.flush()  # type: ignore[no-untyped-call]
            fh.flush()
            os.fsync(fh.fileno())
            self._bytes = fh.tell()
        except BaseException:
            fh.close()
            raise
        self._file = fh
        self._thread = threading.Thread(target=self._run, name="mcap-writer", daemon=True)
        self._thread.start()
        _lower_priority(self._thread)

    @property
    def writer_thread_id(self) -> int | None:
        """The OS id of the writer thread while it runs (for priority and profiling tools)."""
        return self._thread.native_id if self._thread is not None else None

    def record_tick(self, rec: TickRecord) -> bool:
        """Queue one tick record; False (and counted) when it was dropped. Never blocks."""
        if self._closed:
            self._count_drop(tick=True)
            return False
        try:
            self._queue.put(rec, block=self._block, timeout=self._put_timeout)
        except queue.Full:
            self._count_drop(tick=True)
            return False
        return True

    def record_datagram(self, topic: str, t_recv_ns: int, data: bytes, source: str = "") -> bool:
        """Queue one raw datagram for ``topic`` (/vision/raw or /referee/raw). Never blocks."""
        if topic not in DATAGRAM_TOPICS:
            raise ValueError(f"not a datagram topic: {topic!r} (use one of {DATAGRAM_TOPICS})")
        if self._closed:
            self._count_drop(tick=False)
            return False
        try:
            self._queue.put((topic, t_recv_ns, data, source), self._block, self._put_timeout)
        except queue.Full:
            self._count_drop(tick=False)
            return False
        return True

    def request_flush(self) -> bool:
        """Ask the writer thread to end the current chunk and fsync now (e.g. at a game event).
        Never blocks; False when the queue is full or the recorder is closed."""
        if self._closed:
            return False
        try:
            self._queue.put_nowait(_FLUSH)
        except queue.Full:
            return False
        return True

    def close(self, timeout_s: float = 30.0) -> None:
        """Write everything queued, finish the file (summary and indexes), close it. Idempotent.

        Blocks the caller until the writer thread is done (at most ``timeout_s``)."""
        if self._closed:
            return
        self._closed = True
        thread = self._thread
        if thread is None:
            return  # never started: no file was created
        deadline = time.monotonic() + timeout_s
        while thread.is_alive():
            try:
                self._queue.put(_STOP, timeout=0.05)
                break
            except queue.Full:
                if time.monotonic() > deadline:
                    break
        thread.join(max(0.0, deadline - time.monotonic()))

    def stats(self) -> RecorderStats:
        with self._lock:
            dt, dd = self._dropped_ticks, self._dropped_datagrams
        return RecorderStats(
            path=str(self.path),
            written=self._written,
            flushed=self._flushed,
            dropped=dt + dd,
            dropped_ticks=dt,
            dropped_datagrams=dd,
            queued=self._queue.qsize(),
            bytes=self._bytes,
            flushes=self._flushes,
            last_flush_ns=self._last_flush_ns,
            scenes=self._scenes,
            bad_records=self._bad_records,
            last_bad=self._last_bad,
            error=self._error,
        )

    def _count_drop(self, tick: bool) -> None:
        with self._lock:
            if tick:
                self._dropped_ticks += 1
            else:
                self._dropped_datagrams += 1

    # -- the writer thread -------------------------------------------------------------------

    def _write_header_records(self, writer: McapWriter) -> None:
        now_unix = time.time_ns()
        clock_ns = self._clock.now_ns() if self._clock is not None else 0
        config_json = json.dumps(self._config, sort_keys=True, separators=(",", ":"), default=str)
        writer.add_metadata(METADATA_CONFIG, {"json": config_json})
        writer.add_metadata(
            METADATA_RUN,
            {
                "version": __version__,
                "start_unix_ns": str(now_unix),
                "start_time": datetime.fromtimestamp(now_unix / 1e9).astimezone().isoformat(),
                "start_clock_ns": str(clock_ns),
                "hostname": socket.gethostname(),
                "pid": str(os.getpid()),
                "label": self._label,
                "flush_s": str(self._settings.flush_s),
                "compression": self._settings.compression,
            },
        )
        writer.add_attachment(
            create_time=now_unix,
            log_time=clock_ns,
            name=ATTACHMENT_CONFIG,
            media_type="application/json",
            data=config_json.encode(),
        )

    def _run(self) -> None:
        flush_s = self._settings.flush_s
        deadline: float | None = None  # when the oldest unflushed message must be on disk
        while True:
            timeout = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                item = self._queue.get(timeout=timeout)
            except queue.Empty:
                item = None
            if item is _STOP:
                break
            if item is _FLUSH:
                self._flush()
                deadline = None
                continue
            if item is not None and self._write_item(item) and deadline is None:
                deadline = time.monotonic() + flush_s
            if deadline is not None and time.monotonic() >= deadline:
                self._flush()
                deadline = None
        self._finish()

    def _write_item(self, item: Any) -> bool:
        channels = self._channels
        if channels is None or self._error:
            return False  # a failed file: keep draining so producers never block
        try:  # encoding: a bad record is counted and skipped, the recording goes on
            if isinstance(item, TickRecord):
                topic, t_ns = TOPIC_TICK, item.t_ns
                data = tick_to_proto(item).SerializeToString()
            else:
                topic, t_ns, payload, source = item
                data = datagram_to_proto(t_ns, payload, source).SerializeToString()
        except Exception as exc:
            self._bad_records += 1
            self._last_bad = f"{type(exc).__name__}: {exc}"
            return False
        try:  # writing: a disk error ends the file (drained and counted from here on)
            channels.write(topic, t_ns, data)
            self._written += 1
            if isinstance(item, TickRecord):
                self._maybe_scene(channels, item)
        except Exception as exc:
            self._fail(exc)
            return False
        return True

    def _maybe_scene(self, channels: _Channels, rec: TickRecord) -> None:
        if self._scene_period_ns <= 0 or rec.world is None:
            return
        last = self._last_scene_ns
        if last is not None and rec.t_ns - last < self._scene_period_ns:
            return
        self._last_scene_ns = rec.t_ns
        try:
            scene = build_scene(rec).SerializeToString()
        except Exception as exc:  # a value the scene cannot show: skip this picture
            self._bad_records += 1
            self._last_bad = f"scene: {type(exc).__name__}: {exc}"
            return
        channels.write(TOPIC_SCENE, rec.t_ns, scene)
        self._written += 1
        self._scenes += 1

    def _flush(self) -> None:
        if self._channels is None or self._file is None or self._error:
            return
        try:
            self._channels.writer.flush()  # type: ignore[no-untyped-call]  # ends the chunk
            self._file.flush()
            os.fsync(self._file.fileno())
        except Exception as exc:
            self._fail(exc)
            return
        self._bytes = self._file.tell()
        self._flushed = self._written
        self._flushes += 1
        self._last_flush_ns = time.monotonic_ns()

    def _finish(self) -> None:
        fh, channels = self._file, self._channels
        self._channels = None
        self._file = None
        if fh is None:
            return
        try:
            if channels is not None and not self._error:
                channels.writer.finish()  # type: ignore[no-untyped-call]
                fh.flush()
                os.fsync(fh.fileno())
                self._bytes = fh.tell()
                self._flushed = self._written
                self._flushes += 1
                self._last_flush_ns = time.monotonic_ns()
        except Exception as exc:
            self._fail(exc)
        finally:
            try:
                fh.close()
            except OSError as exc:
                self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        if not self._error:
            self._error = f"{type(exc).__name__}: {exc}"


def open_recorder(
    settings: RecordingSettings,
    config: Mapping[str, Any] | None = None,
    *,
    label: str = "",
    now: datetime | None = None,
    clock: Clock | None = None,
    block: bool = False,
) -> Recorder | NullRecorder:
    """The recorder the settings ask for (not started): a :class:`NullRecorder` when recording is
    disabled, else a :class:`Recorder` on a fresh ``recording_path`` (``-2``, ``-3``... appended
    when a file of that name exists already)."""
    if not settings.enabled:
        return NullRecorder()
    when = now if now is not None else datetime.now()
    base = recording_path(settings, when, label)
    path, n = base, 2
    while path.exists():
        path = base.with_name(f"{base.stem}-{n}.mcap")
        n += 1
    return Recorder(path, settings, config=config, clock=clock, label=label, block=block)


WRITER_NICE = 10  # how much lower than the loop's the writer thread runs (Linux thread niceness)


def _lower_priority(thread: threading.Thread) -> None:
    """Let the tick loop win the CPU against the writer thread.

    When more threads want to run than there are CPUs (another process busy on the other core,
    say), the kernel shares the CPU fairly and the loop waits while the writer compresses a
    chunk. The writer has a queue and a second of slack; the loop has a deadline every 16 ms. On
    Linux each thread has its own niceness, and raising it needs no privilege."""
    tid = thread.native_id
    if tid is None or not hasattr(os, "setpriority"):
        return
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + WRITER_NICE)
