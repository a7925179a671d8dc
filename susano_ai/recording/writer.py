"""The MCAP recorder: the tick loop hands it records, one writer thread puts them in the file.

``record_tick`` and ``record_datagram`` never block: they put the item in a bounded queue and,
when it is full, drop it and count the drop. Datagrams may fill only ``recording.datagram_share``
of the queue, so under a flood they are dropped first and the tick records still get in. One
writer thread (started by :meth:`Recorder.start`, never by the constructor) converts, compresses
and writes. At least every ``recording.flush_s`` the thread closes the current chunk
(``mcap.writer.Writer.flush``), writes it and ``fsync``s the file, so a crash or a power loss
loses at most about that much. A write that fails (a full disk) cuts the file back to its last
good flush and is tried again every ``flush_s``; meanwhile items are dropped and counted, and
when the file can be written again a gap marker (``/recording/gap``) says what was lost, as it
does after queue drops. :meth:`Recorder.close` drains the queue and ``finish()``es the writer,
so the file is valid and fully indexed (summary, statistics, chunk and message indexes).

Channels (docs/recording.md): ``/tick`` (susano_ai.record.TickRecord, one per tick),
``/vision/raw``, ``/referee/raw`` and ``/control/raw`` (susano_ai.record.Datagram, as received),
``/scene`` (foxglove.SceneUpdate at ``recording.scene_hz``), ``/recording/gap``
(susano_ai.record.Gap, one per gap). Every message's ``log_time`` and ``publish_time`` are set
explicitly to the record's own time, moved to Unix time (``log_time_offset_ns`` of the run
metadata: the Unix time minus the injected clock's, read together at start), so Foxglove shows
the real date; the injected clock's own times stay in the records (``t_ns``, ``t_recv_ns``).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import queue
import re
import socket
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import IO, Any, Protocol, cast

import structlog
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
from .records import RecordingGap, datagram_to_proto, gap_to_proto, tick_to_proto
from .scene import build_scene

log = structlog.get_logger("recording")

METADATA_CONFIG = "susano-ai/config"
METADATA_RUN = "susano-ai/run"
ATTACHMENT_CONFIG = "config.json"
PROFILE = "susano-ai"
# Gap markers: what the recorder lost (susano_ai.record.Gap), docs/recording.md.
TOPIC_GAP = "/recording/gap"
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
    """A snapshot of the recorder. ``written`` messages were handed to the MCAP writer;
    ``flushed`` of them were on disk (fsync'd) at the last flush; ``bytes`` is the file size at
    the last flush; ``last_flush_ns`` is ``time.monotonic_ns()`` at the last flush (0: none yet).

    Losses: ``dropped`` items (``dropped_ticks`` + ``dropped_datagrams``) never reached the
    file, for any reason: the queue was full (``queue_full``), the file could not be written
    (``write_failed``: discarded while it failed, or written but never flushed when it still
    failed at close), or the recorder was closed; ``dropped_bytes`` are the payload bytes of the
    dropped datagrams. ``bad_records`` could not be encoded (skipped; ``last_bad`` says why).
    ``write_errors`` counts failed writes (the first and every retry), ``failing`` is true while
    the file cannot be written, ``error`` is the first write error and ``last_error`` the latest.
    ``gaps`` gap markers were written to the file (channel /recording/gap)."""

    path: str
    written: int = 0
    flushed: int = 0
    dropped: int = 0
    dropped_ticks: int = 0
    dropped_datagrams: int = 0
    dropped_bytes: int = 0
    queue_full: int = 0
    write_failed: int = 0
    queued: int = 0
    bytes: int = 0
    flushes: int = 0
    last_flush_ns: int = 0
    scenes: int = 0
    bad_records: int = 0
    last_bad: str = ""
    write_errors: int = 0
    failing: bool = False
    error: str = ""
    last_error: str = ""
    gaps: int = 0

    def counts(self) -> dict[str, int]:
        """The loss counters as the tick record's ``counts`` carry them (``record_*``)."""
        return {
            "record_dropped": self.dropped,
            "record_dropped_ticks": self.dropped_ticks,
            "record_dropped_datagrams": self.dropped_datagrams,
            "record_dropped_bytes": self.dropped_bytes,
            "record_queue_full": self.queue_full,
            "record_write_failed": self.write_failed,
            "record_write_errors": self.write_errors,
            "record_bad_records": self.bad_records,
            "record_gaps": self.gaps,
        }

    def status(self) -> dict[str, Any]:
        """What ``susano-ai status`` shows of the recording."""
        return {
            "path": self.path,
            "written": self.written,
            "flushed": self.flushed,
            "queued": self.queued,
            "failing": self.failing,
            "error": self.error,
            "last_error": self.last_error,
            **{k.removeprefix("record_"): v for k, v in self.counts().items()},
        }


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


# ---------------------------------------------------------------------------------------------
# The queue's items and the loss accounting


_STOP = object()


class _Flush:
    """A flush request; ``done`` (if any) is set once the writer thread has flushed."""

    __slots__ = ("done",)

    def __init__(self, done: threading.Event | None = None) -> None:
        self.done = done


class _Tick:
    """A tick record, with the queue losses since the previous queued tick (the loop's side)."""

    __slots__ = ("gap", "rec")

    def __init__(self, rec: TickRecord, gap: RecordingGap | None) -> None:
        self.rec = rec
        self.gap = gap


_QUEUE_FULL = "queue_full"
_WRITE_FAILED = "write_failed"
_UNENCODABLE = "unencodable"
_CLOSED = "closed"


class _Losses:
    """Lost items since the last gap marker: counts, time span, first and last tick index."""

    __slots__ = (
        "datagram_bytes",
        "datagrams",
        "error",
        "first_tick",
        "last_tick",
        "queue_full",
        "t_first_ns",
        "t_last_ns",
        "ticks",
        "unencodable",
        "write_failed",
    )

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self.t_first_ns: int | None = None
        self.t_last_ns = 0
        self.ticks = 0
        self.datagrams = 0
        self.datagram_bytes = 0
        self.first_tick = -1
        self.last_tick = -1
        self.queue_full = 0
        self.write_failed = 0
        self.unencodable = 0
        self.error = ""

    def __bool__(self) -> bool:
        return self.t_first_ns is not None

    def add(self, cause: str, t_ns: int, tick: int | None = None, nbytes: int = 0) -> None:
        self.t_first_ns = t_ns if self.t_first_ns is None else min(self.t_first_ns, t_ns)
        self.t_last_ns = max(self.t_last_ns, t_ns) if self.ticks or self.datagrams else t_ns
        if tick is not None:
            self.ticks += 1
            self.first_tick = tick if self.first_tick < 0 else min(self.first_tick, tick)
            self.last_tick = max(self.last_tick, tick)
        else:
            self.datagrams += 1
            self.datagram_bytes += nbytes
        if cause == _QUEUE_FULL:
            self.queue_full += 1
        elif cause == _WRITE_FAILED:
            self.write_failed += 1
        elif cause == _UNENCODABLE:
            self.unencodable += 1

    def merge(self, gap: RecordingGap) -> None:
        if not gap.items:
            return
        first = gap.t_first_ns if self.t_first_ns is None else min(self.t_first_ns, gap.t_first_ns)
        self.t_last_ns = max(self.t_last_ns, gap.t_last_ns) if self else gap.t_last_ns
        self.t_first_ns = first
        if gap.ticks:
            self.first_tick = (
                gap.first_tick if self.first_tick < 0 else min(self.first_tick, gap.first_tick)
            )
            self.last_tick = max(self.last_tick, gap.last_tick)
        self.ticks += gap.ticks
        self.datagrams += gap.datagrams
        self.datagram_bytes += gap.datagram_bytes
        self.queue_full += gap.queue_full
        self.write_failed += gap.write_failed
        self.unencodable += gap.unencodable
        self.error = self.error or gap.error

    def take(self) -> RecordingGap | None:
        """The losses as a gap marker (None: nothing lost), and start again from nothing."""
        if self.t_first_ns is None:
            return None
        gap = RecordingGap(
            t_first_ns=self.t_first_ns,
            t_last_ns=self.t_last_ns,
            ticks=self.ticks,
            datagrams=self.datagrams,
            datagram_bytes=self.datagram_bytes,
            first_tick=self.first_tick,
            last_tick=self.last_tick,
            queue_full=self.queue_full,
            write_failed=self.write_failed,
            unencodable=self.unencodable,
            error=self.error if self.write_failed else "",
        )
        self.clear()
        return gap


def _item_facts(item: Any) -> tuple[int, int | None, int]:
    """(time, tick index or None for a datagram, payload bytes) of a queued record."""
    if isinstance(item, _Tick):
        return item.rec.t_ns, item.rec.tick, 0
    _, t_ns, data, _ = item
    return t_ns, None, len(data) if isinstance(data, bytes | bytearray) else 0


# ---------------------------------------------------------------------------------------------
# The file


COMMIT_BYTES = 1 << 20  # between flushes, MCAP output is written to the file once this much waits


class _FileSink:
    """The MCAP writer's output: bytes wait in memory and reach the file in whole pieces.

    ``mcap.writer.Writer`` writes whole records; :meth:`commit` appends everything written since
    the last commit to the file (and ``fsync``s it when asked). When that fails (a full disk, an
    I/O error), the file is cut back to where the last good commit ended, so it always ends on a
    record boundary and stays readable up to there, and the bytes are kept for the next try: the
    MCAP writer never sees the error, its offsets stay right, and when the disk has room again
    the same bytes land where they belong. Only the writer thread uses it."""

    def __init__(self, fh: IO[bytes]) -> None:
        self._fh = fh
        self._pending = bytearray()
        self._pos = fh.tell()  # the MCAP writer's position: committed plus pending
        self.committed = self._pos  # the file's good length
        self.broken = False  # the file could not even be cut back: never written again

    # -- what mcap.writer.Writer calls -------------------------------------------------------

    def write(self, data: bytes | bytearray | memoryview) -> int:
        self._pending += data
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        return None  # the recorder commits (and fsyncs) when it decides

    # -- the recorder's side -----------------------------------------------------------------

    @property
    def pending(self) -> int:
        return len(self._pending)

    def commit(self, sync: bool) -> None:
        """Append the pending bytes and ``fsync`` if ``sync``; raises OSError when it fails (the
        file is then back at its last good length, the bytes still pending)."""
        if self.broken:
            raise OSError("the recording file could not be cut back after a failed write")
        view = memoryview(self._pending)
        done = 0
        try:
            while done < len(view):
                n = self._fh.write(view[done:])
                if not n:
                    raise OSError(errno.ENOSPC, "the file took no more bytes")
                done += n
            if sync:
                os.fsync(self._fh.fileno())
        except OSError:
            view.release()
            self._cut_back()
            raise
        view.release()
        self.committed += done
        del self._pending[:done]

    def _cut_back(self) -> None:
        try:
            self._fh.truncate(self.committed)
            self._fh.seek(self.committed)
        except OSError:
            self.broken = True

    def close(self) -> None:
        self._fh.close()


def _open_exclusive(path: Path) -> IO[bytes]:
    return open(path, "xb", buffering=0)


FileOpener = Callable[[Path], IO[bytes]]


class _Channels:
    """The MCAP writer with its channels registered (writer thread only, after start)."""

    def __init__(self, writer: McapWriter, offset_ns: int = 0) -> None:
        self.writer = writer
        self.offset_ns = offset_ns  # added to every time: the injected clock -> Unix time
        tick_schema = register_schema(writer, pb.TickRecord)
        dgram_schema = register_schema(writer, pb.Datagram)
        scene_schema = register_schema(writer, SceneUpdate)
        gap_schema = register_schema(writer, pb.Gap)
        enc = MessageEncoding.Protobuf
        self.ids: dict[str, int] = {
            TOPIC_TICK: writer.register_channel(TOPIC_TICK, enc, tick_schema),
            TOPIC_VISION: writer.register_channel(TOPIC_VISION, enc, dgram_schema),
            TOPIC_REFEREE: writer.register_channel(TOPIC_REFEREE, enc, dgram_schema),
            TOPIC_CONTROL: writer.register_channel(TOPIC_CONTROL, enc, dgram_schema),
            TOPIC_SCENE: writer.register_channel(TOPIC_SCENE, enc, scene_schema),
            TOPIC_GAP: writer.register_channel(TOPIC_GAP, enc, gap_schema),
        }
        self.sequence: dict[str, int] = dict.fromkeys(self.ids, 0)

    def write(self, topic: str, t_ns: int, data: bytes) -> None:
        seq = self.sequence[topic]
        self.sequence[topic] = seq + 1
        self.writer.add_message(
            channel_id=self.ids[topic],
            log_time=t_ns + self.offset_ns,
            data=data,
            publish_time=t_ns + self.offset_ns,
            sequence=seq & 0xFFFFFFFF,
        )


# ---------------------------------------------------------------------------------------------
# The recorder


class Recorder:
    """Writes one MCAP file at ``path`` (which must not exist yet).

    ``config`` (plain data, e.g. ``Config.to_dict()``) is stored as JSON in the metadata record
    ``susano-ai/config`` and as the attachment ``config.json``; ``susano-ai/run`` holds the version,
    start times and host name. ``clock`` (the service's injected clock) dates the attachment and
    is written as ``start_clock_ns`` so clock times can be related to wall time.
    ``log_time_offset_ns`` turns the records' times into the messages' Unix ``log_time``: by
    default, the Unix time minus ``clock``'s, read together at start (0 without a clock: the
    times are Unix already, or unknown); replay passes the offset of the recording it replays.
    ``block=True`` is for offline writers (replay): a full queue makes them wait for the writer
    thread instead of dropping; the live daemon never blocks. ``open_file`` creates the file
    (default: ``open(path, "xb", buffering=0)``); a test may hand in a file that fails.

    The queue holds ``recording.queue_size`` items; datagrams may fill only
    ``recording.datagram_share`` of it, so a flood of datagrams is dropped (and counted) first
    and the rest stays free for the tick records.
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
        open_file: FileOpener = _open_exclusive,
        log_time_offset_ns: int | None = None,
    ) -> None:
        self.path = Path(path)
        self._offset_ns = log_time_offset_ns
        self._block = block
        self._put_timeout = 10.0 if block else None  # a dead writer thread must not hang us
        self._settings = settings
        self._config = dict(config) if config is not None else {}
        self._clock = clock
        self._label = label
        self._open_file = open_file
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=settings.queue_size)
        self._datagram_limit = max(1, int(settings.queue_size * settings.datagram_share))
        # Datagrams queued = in - out; each counter is written by one thread only (no lock).
        self._datagrams_in = 0
        self._datagrams_out = 0
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._sink: _FileSink | None = None
        self._channels: _Channels | None = None
        self._closed = False
        self._scene_period_ns = int(1e9 / settings.scene_hz) if settings.scene_hz > 0 else 0
        self._next_scene_ns: int | None = None  # when the next picture is due
        # The loop's side: queue losses since the last queued tick (only the producer touches
        # it, under the lock so that a tick takes it atomically).
        self._queue_losses = _Losses()
        # The writer thread's side: write failures and unencodable items since the last marker.
        self._write_losses = _Losses()
        # Loss totals (both sides, under the lock); the rest only by the writer thread.
        self._dropped_ticks = 0
        self._dropped_datagrams = 0
        self._dropped_bytes = 0
        self._queue_full = 0
        self._write_failed = 0
        self._losing = False  # a loss episode is going on (warned once, ended at a clean flush)
        self._dropped_at_flush = 0
        self._written = 0
        self._flushed = 0
        self._bytes = 0
        self._flushes = 0
        self._last_flush_ns = 0
        self._scenes = 0
        self._gaps = 0
        self._bad_records = 0
        self._last_bad = ""
        self._write_errors = 0
        self._failing = False
        self._error = ""
        self._last_error = ""
        # Messages handed to the MCAP writer since the last good commit (lost if it never lands).
        self._uncommitted_ticks = 0
        self._uncommitted_datagrams = 0

    # -- the loop's side ---------------------------------------------------------------------

    def start(self) -> None:
        """Create the file, write header, metadata and schemas, and start the writer thread.

        Raises OSError when the file cannot be created or its header not written (e.g. it
        exists, no permission, a full disk); a file it created is removed again then."""
        if self._thread is not None or self._closed:
            raise RuntimeError("a Recorder is started once")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = self._open_file(self.path)
        try:
            sink = _FileSink(fh)
            writer = McapWriter(
                cast(IO[Any], sink),
                chunk_size=CHUNK_SIZE,
                compression=_COMPRESSION[self._settings.compression],
            )
            writer.start(profile=PROFILE, library=f"susano-ai/{__version__}")
            offset = self._write_header_records(writer)
            self._channels = _Channels(writer, offset)
            writer.flush()  # type: ignore[no-untyped-call]
            sink.commit(sync=True)
            self._bytes = sink.committed
        except BaseException:
            self._channels = None
            fh.close()
            with contextlib.suppress(OSError):
                self.path.unlink()
            raise
        self._sink = sink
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
            self._count_drop(_CLOSED, rec.t_ns, rec.tick)
            return False
        with self._lock:
            gap = self._queue_losses.take()
        try:
            self._queue.put(_Tick(rec, gap), block=self._block, timeout=self._put_timeout)
        except queue.Full:
            with self._lock:
                if gap is not None:
                    self._queue_losses.merge(gap)
            self._count_drop(_QUEUE_FULL, rec.t_ns, rec.tick)
            return False
        return True

    def record_datagram(self, topic: str, t_recv_ns: int, data: bytes, source: str = "") -> bool:
        """Queue one raw datagram for ``topic`` (/vision/raw, /referee/raw, /control/raw); False
        (and counted) when it was dropped: the datagrams' share of the queue is full. Never
        blocks."""
        if topic not in DATAGRAM_TOPICS:
            raise ValueError(f"not a datagram topic: {topic!r} (use one of {DATAGRAM_TOPICS})")
        nbytes = len(data) if isinstance(data, bytes | bytearray) else 0
        if self._closed:
            self._count_drop(_CLOSED, t_recv_ns, None, nbytes)
            return False
        queued = self._datagrams_in - self._datagrams_out
        if not self._block and queued >= self._datagram_limit:
            self._count_drop(_QUEUE_FULL, t_recv_ns, None, nbytes)
            return False
        try:
            self._queue.put((topic, t_recv_ns, data, source), self._block, self._put_timeout)
        except queue.Full:
            self._count_drop(_QUEUE_FULL, t_recv_ns, None, nbytes)
            return False
        self._datagrams_in += 1
        return True

    def request_flush(self) -> bool:
        """Ask the writer thread to end the current chunk and fsync now (e.g. at a game event).
        Never blocks; False when the queue is full or the recorder is closed."""
        if self._closed:
            return False
        try:
            self._queue.put_nowait(_Flush())
        except queue.Full:
            return False
        return True

    def sync(self, timeout_s: float = 30.0) -> bool:
        """Flush everything queued so far and wait until the writer thread has done it (blocks:
        for tests and offline tools, never the tick loop). True when the file was written."""
        if self._closed or self._thread is None:
            return False
        done = threading.Event()
        try:
            self._queue.put(_Flush(done), timeout=timeout_s)
        except queue.Full:
            return False
        return done.wait(timeout_s) and not self._failing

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

    def discard(self) -> None:
        """Close and delete the file this recorder created: for a start that failed before its
        first tick, so that no empty recording is left behind."""
        self.close()
        if self._thread is not None:
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()

    def stats(self) -> RecorderStats:
        with self._lock:
            dt, dd, db = self._dropped_ticks, self._dropped_datagrams, self._dropped_bytes
            qf, wf = self._queue_full, self._write_failed
        return RecorderStats(
            path=str(self.path),
            written=self._written,
            flushed=self._flushed,
            dropped=dt + dd,
            dropped_ticks=dt,
            dropped_datagrams=dd,
            dropped_bytes=db,
            queue_full=qf,
            write_failed=wf,
            queued=self._queue.qsize(),
            bytes=self._bytes,
            flushes=self._flushes,
            last_flush_ns=self._last_flush_ns,
            scenes=self._scenes,
            bad_records=self._bad_records,
            last_bad=self._last_bad,
            write_errors=self._write_errors,
            failing=self._failing,
            error=self._error,
            last_error=self._last_error,
            gaps=self._gaps,
        )

    def _count_drop(self, cause: str, t_ns: int, tick: int | None, nbytes: int = 0) -> None:
        """A drop on the loop's side (queue full, closed): counted, and remembered for the next
        gap marker (a queue-full one; after close nothing more is written)."""
        with self._lock:
            if cause == _QUEUE_FULL:
                self._queue_losses.add(cause, t_ns, tick, nbytes)
            first = self._add_drop(cause, tick is not None, nbytes)
        if first:
            _warn_losses(self, cause)

    def _add_drop(self, cause: str, tick: bool, nbytes: int) -> bool:
        """Count one dropped item (caller holds the lock); True when a loss episode begins."""
        if tick:
            self._dropped_ticks += 1
        else:
            self._dropped_datagrams += 1
            self._dropped_bytes += nbytes
        if cause == _QUEUE_FULL:
            self._queue_full += 1
        elif cause == _WRITE_FAILED:
            self._write_failed += 1
        first = not self._losing
        self._losing = True
        return first

    # -- the writer thread -------------------------------------------------------------------

    def _write_header_records(self, writer: McapWriter) -> int:
        """Metadata and attachment; returns the offset from record times to Unix time."""
        now_unix = time.time_ns()
        clock_ns = self._clock.now_ns() if self._clock is not None else 0
        offset = self._offset_ns
        if offset is None:
            offset = now_unix - clock_ns if self._clock is not None else 0
        config_json = json.dumps(self._config, sort_keys=True, separators=(",", ":"), default=str)
        writer.add_metadata(METADATA_CONFIG, {"json": config_json})
        writer.add_metadata(
            METADATA_RUN,
            {
                "version": __version__,
                "start_unix_ns": str(now_unix),
                "start_time": datetime.fromtimestamp(now_unix / 1e9).astimezone().isoformat(),
                "start_clock_ns": str(clock_ns),
                "log_time_offset_ns": str(offset),
                "hostname": socket.gethostname(),
                "pid": str(os.getpid()),
                "label": self._label,
                "flush_s": str(self._settings.flush_s),
                "compression": self._settings.compression,
            },
        )
        writer.add_attachment(
            create_time=now_unix,
            log_time=clock_ns + offset,
            name=ATTACHMENT_CONFIG,
            media_type="application/json",
            data=config_json.encode(),
        )
        return offset

    def _run(self) -> None:
        flush_s = self._settings.flush_s
        deadline: float | None = None  # when the oldest unflushed message must be on disk
        while True:
            if deadline is None and self._failing:
                deadline = time.monotonic() + flush_s  # the next try at a failed file
            timeout = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                item = self._queue.get(timeout=timeout)
            except queue.Empty:
                item = None
            if item is _STOP:
                break
            if isinstance(item, tuple):
                self._datagrams_out += 1
            if isinstance(item, _Flush):
                self._flush()
                deadline = None
                if item.done is not None:
                    item.done.set()
                continue
            if item is not None and self._write_item(item) and deadline is None:
                deadline = time.monotonic() + flush_s
            if deadline is not None and time.monotonic() >= deadline:
                self._flush()
                deadline = None
        self._finish()

    def _write_item(self, item: Any) -> bool:
        """Encode and write one queued item; False when nothing was written."""
        channels = self._channels
        if channels is None or self._failing:
            self._lose(item, _WRITE_FAILED)  # a failed file: drain, count, retry at the flush
            return False
        is_tick = isinstance(item, _Tick)
        try:  # encoding: a bad record is counted and skipped, the recording goes on
            if isinstance(item, _Tick):
                topic, t_ns = TOPIC_TICK, item.rec.t_ns
                data = tick_to_proto(item.rec).SerializeToString()
            else:
                topic, t_ns, payload, source = item
                data = datagram_to_proto(t_ns, payload, source).SerializeToString()
        except Exception as exc:
            self._bad_records += 1
            self._last_bad = f"{type(exc).__name__}: {exc}"
            self._lose(item, _UNENCODABLE)
            return False
        if isinstance(item, _Tick) and item.gap is not None:
            self._write_losses.merge(item.gap)
        self._write_gap(channels)  # the losses before this tick, just before it
        channels.write(topic, t_ns, data)
        self._written += 1
        if is_tick:
            self._uncommitted_ticks += 1
            assert isinstance(item, _Tick)
            self._maybe_scene(channels, item.rec)
        else:
            self._uncommitted_datagrams += 1
        sink = self._sink
        if sink is not None and sink.pending >= COMMIT_BYTES:
            self._commit(sync=False)
        return True

    def _lose(self, item: Any, cause: str) -> None:
        t_ns, tick, nbytes = _item_facts(item)
        if isinstance(item, _Tick) and item.gap is not None:
            self._write_losses.merge(item.gap)
        self._write_losses.add(cause, t_ns, tick, nbytes)
        if cause == _WRITE_FAILED:
            self._write_losses.error = self._write_losses.error or self._last_error
            with self._lock:
                self._add_drop(cause, tick is not None, nbytes)

    def _write_gap(self, channels: _Channels) -> None:
        gap = self._write_losses.take()
        if gap is None:
            return
        channels.write(TOPIC_GAP, gap.t_first_ns, gap_to_proto(gap).SerializeToString())
        self._written += 1
        self._gaps += 1

    def _maybe_scene(self, channels: _Channels, rec: TickRecord) -> None:
        if self._scene_period_ns <= 0 or rec.world is None:
            return
        # Due times on a fixed grid (not "a period after the last picture"): with 16 ms ticks
        # that waited for 80 ms between pictures, 12.5 Hz instead of 15.
        due = self._next_scene_ns
        period = self._scene_period_ns
        if due is not None and rec.t_ns < due:
            return
        # The first picture, or one after a pause: the grid restarts here.
        self._next_scene_ns = (
            rec.t_ns + period if due is None or rec.t_ns - due >= period else due + period
        )
        try:
            scene = build_scene(
                rec,
                stamp_offset_ns=channels.offset_ns,
                lifetime_ns=SCENE_LIFETIME_PERIODS * period,
            ).SerializeToString()
        except Exception as exc:  # a value the scene cannot show: skip this picture
            self._bad_records += 1
            self._last_bad = f"scene: {type(exc).__name__}: {exc}"
            return
        channels.write(TOPIC_SCENE, rec.t_ns, scene)
        self._written += 1
        self._scenes += 1

    def _commit(self, sync: bool) -> bool:
        """Put the MCAP writer's output in the file (see :class:`_FileSink`); a failure is
        counted and turns the recorder to failing, a success after failures turns it back."""
        sink = self._sink
        if sink is None:
            return False
        try:
            sink.commit(sync)
        except OSError as exc:
            self._write_errors += 1
            self._last_error = f"{type(exc).__name__}: {exc}"
            self._error = self._error or self._last_error
            if not self._failing:
                self._failing = True
                log.warning(
                    "recording: the file cannot be written; dropping (counted) until it can",
                    path=str(self.path),
                    error=self._last_error,
                )
            return False
        self._bytes = sink.committed
        self._uncommitted_ticks = self._uncommitted_datagrams = 0
        if self._failing:
            self._failing = False
            log.info("recording: writing again", path=str(self.path), **self._loss_totals())
        return True

    def _flush(self) -> None:
        """End the chunk, write and fsync; while the file fails, this is the next try. The gap
        marker of what was lost meanwhile is the first thing written after it works again."""
        channels = self._channels
        if channels is None:
            return
        channels.writer.flush()  # type: ignore[no-untyped-call]  # ends the chunk
        if not self._commit(sync=True):
            return
        if self._write_losses:
            self._write_gap(channels)
            channels.writer.flush()  # type: ignore[no-untyped-call]
            if not self._commit(sync=True):
                return
        self._flushed = self._written
        self._flushes += 1
        self._last_flush_ns = time.monotonic_ns()
        self._end_loss_episode()

    def _end_loss_episode(self) -> None:
        with self._lock:
            dropped = self._dropped_ticks + self._dropped_datagrams
            ended = self._losing and dropped == self._dropped_at_flush
            if ended:
                self._losing = False
            self._dropped_at_flush = dropped
        if ended:
            log.info("recording: no more losses", path=str(self.path), **self._loss_totals())

    def _loss_totals(self) -> dict[str, int]:
        return self.stats().counts()

    def _finish(self) -> None:
        sink, channels = self._sink, self._channels
        self._channels = None
        if sink is None or channels is None:
            return
        try:
            with self._lock:
                queue_gap = self._queue_losses.take()  # datagrams dropped after the last tick
            if queue_gap is not None:
                self._write_losses.merge(queue_gap)
            if self._failing:  # one last try: the disk may have room again
                channels.writer.flush()  # type: ignore[no-untyped-call]
                self._commit(sync=True)
            if not self._failing:
                self._write_gap(channels)
                channels.writer.finish()  # type: ignore[no-untyped-call]
                if self._commit(sync=True):
                    self._flushed = self._written
                    self._flushes += 1
                    self._last_flush_ns = time.monotonic_ns()
            if self._failing:  # handed to the MCAP writer, never in the file: lost as well
                with self._lock:
                    self._dropped_ticks += self._uncommitted_ticks
                    self._dropped_datagrams += self._uncommitted_datagrams
                    self._write_failed += self._uncommitted_ticks + self._uncommitted_datagrams
                self._uncommitted_ticks = self._uncommitted_datagrams = 0
        finally:
            self._sink = None
            try:
                sink.close()
            except OSError as exc:
                self._write_errors += 1
                self._last_error = f"{type(exc).__name__}: {exc}"
                self._error = self._error or self._last_error


def _warn_losses(recorder: Recorder, cause: str) -> None:
    """The first loss of an episode (the loop's side): one warning, never one per item."""
    log.warning(
        "recording: dropping items (counted: record_dropped)",
        path=str(recorder.path),
        cause=cause,
    )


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


# A scene entity lives this many scene periods unless replaced: a robot that leaves the field
# disappears from Foxglove instead of staying as a ghost.
SCENE_LIFETIME_PERIODS = 3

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
