"""Reading recordings back: finished files through their index, torn files by streaming.

A finished file (footer and summary present) is read with mcap's seeking reader through its
chunk index. A file whose writer never finished (the daemon was SIGKILLed, the power went) has
no summary, and mcap's indexed reader gives up on it before yielding anything; for those this
module walks the records itself, front to back: each record is length-prefixed, so a record that
runs past the end of the file is the torn end, and reading stops there cleanly. Every complete
chunk before it is recovered (a chunk whose CRC or compression is damaged is skipped and
counted). Nothing here raises on a bad file except :class:`RecordingError` for a file that is
not an MCAP file at all; the :class:`ReadReport` says what was recovered and why reading stopped.
"""

from __future__ import annotations

import io
import json
import os
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    Footer,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import get_chunk_data_stream
from mcap_protobuf.decoder import DecoderFactory

from ..proto import susano_record_pb2 as pb
from ..tick.record import DATAGRAM_TOPICS, TOPIC_TICK, RawDatagram, TickRecord
from .records import RecordingGap, proto_to_datagram, proto_to_gap, proto_to_tick
from .writer import ATTACHMENT_CONFIG, METADATA_CONFIG, METADATA_RUN, TOPIC_GAP

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_FOOTER_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc

_KNOWN: dict[str, Callable[[bytes], Any]] = {
    "susano_ai.record.TickRecord": pb.TickRecord.FromString,
    "susano_ai.record.Datagram": pb.Datagram.FromString,
    "susano_ai.record.Gap": pb.Gap.FromString,
    "foxglove.SceneUpdate": SceneUpdate.FromString,
}


class RecordingError(ValueError):
    """The file cannot be read as a recording at all (missing, unreadable, not MCAP)."""


@dataclass(frozen=True, slots=True)
class RecordedMessage:
    """One message: its topic, times (ns) and the decoded protobuf (None if undecodable)."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    schema: str
    message: Any
    data: bytes = field(repr=False)


@dataclass
class ReadReport:
    """What a read found. ``complete``: the file has its footer (the writer finished it);
    ``indexed``: it was read through its summary and chunk index. ``messages`` recovered,
    ``chunks`` complete chunks, ``bad_chunks`` skipped, ``undecodable`` messages whose bytes did
    not parse; ``error`` says why reading stopped early ("" when it reached the end);
    ``valid_bytes`` is where the last complete record ended."""

    path: Path
    complete: bool = False
    indexed: bool = False
    messages: int = 0
    chunks: int = 0
    bad_chunks: int = 0
    undecodable: int = 0
    valid_bytes: int = 0
    file_bytes: int = 0
    error: str = ""
    topic_counts: dict[str, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict, repr=False)
    attachments: dict[str, bytes] = field(default_factory=dict, repr=False)


@dataclass
class Recording:
    """A whole recording in memory: every message (file order) and the read report."""

    report: ReadReport
    messages: list[RecordedMessage]

    @property
    def complete(self) -> bool:
        return self.report.complete

    def topic(self, name: str) -> list[RecordedMessage]:
        return [m for m in self.messages if m.topic == name]

    def ticks(self) -> list[TickRecord]:
        return [proto_to_tick(m.message) for m in self.messages if _is_tick(m)]

    def gaps(self) -> list[RecordingGap]:
        """The gap markers: what the recorder lost, and when (docs/recording.md)."""
        return [proto_to_gap(m.message) for m in self.messages if _is_gap(m)]


def _is_tick(m: RecordedMessage) -> bool:
    return m.topic == TOPIC_TICK and isinstance(m.message, pb.TickRecord)


def _is_gap(m: RecordedMessage) -> bool:
    return m.topic == TOPIC_GAP and isinstance(m.message, pb.Gap)


class _Decoders:
    def __init__(self) -> None:
        self._factory = DecoderFactory()
        self._cache: dict[int, Callable[[bytes], Any] | None] = {}

    def decode(self, schema: Schema | None, encoding: str, data: bytes) -> Any:
        if schema is None:
            return None
        fn = self._cache.get(schema.id, _MISSING)
        if fn is _MISSING:
            fn = _KNOWN.get(schema.name) if encoding == "protobuf" else None
            if fn is None:
                try:
                    fn = self._factory.decoder_for(encoding, schema)
                except Exception:
                    fn = None
            self._cache[schema.id] = fn
        if fn is None:
            return None
        return fn(data)


_MISSING: Any = object()


class RecordingReader:
    """Reads one recording. Iterate :meth:`messages`; :attr:`report` fills in as it goes."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.report = ReadReport(path=self.path)
        self._metadata_only = False

    def messages(
        self, topics: Iterable[str] | None = None, *, metadata_only: bool = False
    ) -> Iterator[RecordedMessage]:
        """Every message (of ``topics``, if given) in file order, decoded. ``metadata_only``
        reads just the metadata and attachments (written before the first chunk)."""
        wanted = set(topics) if topics is not None else None
        self._metadata_only = metadata_only
        self.report = ReadReport(path=self.path)
        try:
            fh = open(self.path, "rb")  # noqa: SIM115 - closed below
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot open: {exc.strerror}") from None
        with fh:
            size = os.fstat(fh.fileno()).st_size
            self.report.file_bytes = size
            head = fh.read(len(MAGIC))
            if head != MAGIC:
                raise RecordingError(f"{self.path}: not an MCAP file (bad magic)")
            if _has_footer(fh, size):
                indexed = self._indexed(fh, wanted)
                if indexed is not None:
                    yield from indexed
                    return
            fh.seek(len(MAGIC))
            yield from self._stream(fh, size, wanted)

    # -- a finished file, through its index --------------------------------------------------

    def _indexed(self, fh: IO[bytes], wanted: set[str] | None) -> Iterator[RecordedMessage] | None:
        try:
            fh.seek(0)
            reader = SeekingReader(fh, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None or not summary.chunk_indexes:
                return None
            for meta in reader.iter_metadata():
                self.report.metadata[meta.name] = dict(meta.metadata)
            for att in reader.iter_attachments():
                self.report.attachments[att.name] = bytes(att.data)
        except Exception:
            return None  # a damaged summary: fall back to streaming
        self.report.complete = True
        self.report.indexed = True
        self.report.chunks = len(summary.chunk_indexes)
        self.report.valid_bytes = self.report.file_bytes
        if self._metadata_only:
            return iter(())
        return self._iter_indexed(reader, wanted)

    def _iter_indexed(
        self, reader: SeekingReader, wanted: set[str] | None
    ) -> Iterator[RecordedMessage]:
        decoders = _Decoders()
        it = reader.iter_messages(topics=wanted, log_time_order=False)
        while True:
            try:
                schema, channel, message = next(it)
            except StopIteration:
                return
            except Exception as exc:
                self.report.error = f"{type(exc).__name__}: {exc}"
                return
            yield self._emit(decoders, schema, channel, message)

    # -- any file, front to back -------------------------------------------------------------

    def _stream(
        self, fh: IO[bytes], size: int, wanted: set[str] | None
    ) -> Iterator[RecordedMessage]:
        decoders = _Decoders()
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        pos = len(MAGIC)
        self.report.valid_bytes = pos
        while True:
            prefix = fh.read(9)
            if len(prefix) < 9:
                self.report.error = _torn(pos, size) if prefix else "no footer: file not finished"
                return
            opcode, length = struct.unpack("<BQ", prefix)
            if self._metadata_only and opcode == Opcode.CHUNK:
                return
            if length > size - pos - 9:
                self.report.error = _torn(pos, size)
                return
            body = fh.read(length)
            pos += 9 + length
            try:
                records = self._parse(opcode, body)
            except Exception as exc:
                if opcode == Opcode.CHUNK:
                    self.report.bad_chunks += 1
                    self.report.valid_bytes = pos
                    continue
                self.report.error = f"bad {_name(opcode)} record at byte {pos - 9 - length}: {exc}"
                return
            self.report.valid_bytes = pos
            for rec in records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None or (wanted is not None and ch.topic not in wanted):
                        continue
                    yield self._emit(decoders, schemas.get(ch.schema_id), ch, rec)
                elif isinstance(rec, Metadata):
                    self.report.metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Attachment):
                    self.report.attachments[rec.name] = bytes(rec.data)
                elif isinstance(rec, Footer):
                    if fh.read(len(MAGIC)) == MAGIC:
                        self.report.complete = True
                    else:
                        self.report.error = "footer without the closing magic"
                    return

    def _parse(self, opcode: int, body: bytes) -> list[Any]:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.CHUNK:
            chunk = Chunk.read(stream)
            out = _chunk_records(chunk)
            self.report.chunks += 1
            return out
        if opcode == Opcode.SCHEMA:
            return [Schema.read(stream)]
        if opcode == Opcode.CHANNEL:
            return [Channel.read(stream)]
        if opcode == Opcode.MESSAGE:
            return [Message.read(stream, len(body))]
        if opcode == Opcode.METADATA:
            return [Metadata.read(stream)]
        if opcode == Opcode.ATTACHMENT:
            return [Attachment.read(stream)]
        if opcode == Opcode.FOOTER:
            return [Footer.read(stream)]
        return []  # header, indexes, summary records, unknown opcodes: nothing to recover

    def _emit(
        self, decoders: _Decoders, schema: Schema | None, ch: Channel, rec: Message
    ) -> RecordedMessage:
        try:
            decoded = decoders.decode(schema, ch.message_encoding, rec.data)
        except Exception:
            decoded = None
        if decoded is None:
            self.report.undecodable += 1
        self.report.messages += 1
        self.report.topic_counts[ch.topic] = self.report.topic_counts.get(ch.topic, 0) + 1
        return RecordedMessage(
            topic=ch.topic,
            log_time_ns=rec.log_time,
            publish_time_ns=rec.publish_time,
            sequence=rec.sequence,
            schema=schema.name if schema is not None else "",
            message=decoded,
            data=bytes(rec.data),
        )


def _chunk_records(chunk: Chunk) -> list[Any]:
    """The records inside a chunk; raises on bad compression, a CRC mismatch or a bad record."""
    stream, length = get_chunk_data_stream(chunk, validate_crc=False)
    data = stream.read(length) if length else b""
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    inner = ReadDataStream(io.BytesIO(data))
    out: list[Any] = []
    while inner.count < length:
        opcode = inner.read1()
        rec_len = inner.read8()
        if rec_len > length - inner.count:
            raise ValueError("record runs past the end of its chunk")
        body = ReadDataStream(io.BytesIO(inner.read(rec_len)))
        if opcode == Opcode.SCHEMA:
            out.append(Schema.read(body))
        elif opcode == Opcode.CHANNEL:
            out.append(Channel.read(body))
        elif opcode == Opcode.MESSAGE:
            out.append(Message.read(body, rec_len))
    return out


def _has_footer(fh: IO[bytes], size: int) -> bool:
    if size < 2 * len(MAGIC) + _FOOTER_SIZE:
        return False
    fh.seek(size - len(MAGIC) - _FOOTER_SIZE)
    tail = fh.read(_FOOTER_SIZE + len(MAGIC))
    return tail[0] == Opcode.FOOTER and tail[-len(MAGIC) :] == MAGIC


def _torn(pos: int, size: int) -> str:
    return f"torn end: {size - pos} bytes at byte {pos} are not a complete record"


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"opcode 0x{opcode:02x}"


# ---------------------------------------------------------------------------------------------
# Helpers


def read_recording(path: str | Path, topics: Iterable[str] | None = None) -> Recording:
    """Every message of the recording (or of ``topics``) in memory, with the read report."""
    reader = RecordingReader(path)
    messages = list(reader.messages(topics))
    return Recording(report=reader.report, messages=messages)


def scan(path: str | Path) -> ReadReport:
    """Read the whole file and report what is in it (complete? how much was recovered?)."""
    reader = RecordingReader(path)
    for _ in reader.messages():
        pass
    return reader.report


def iter_messages(
    path: str | Path, topics: Iterable[str] | None = None
) -> Iterator[RecordedMessage]:
    return RecordingReader(path).messages(topics)


class TickFile:
    """The tick records of a recording, read afresh from the file each time it is iterated (for
    a long recording, where a list of every record would not fit in memory)."""

    def __init__(self, path: str | Path) -> None:
        self.path = path

    def __iter__(self) -> Iterator[TickRecord]:
        return iter_ticks(self.path)


def iter_ticks(path: str | Path) -> Iterator[TickRecord]:
    """Every tick record of the recording, as the project's dataclass."""
    for m in RecordingReader(path).messages([TOPIC_TICK]):
        if isinstance(m.message, pb.TickRecord):
            yield proto_to_tick(m.message)


def iter_gaps(path: str | Path) -> Iterator[RecordingGap]:
    """Every gap marker of the recording: what the recorder lost, and when."""
    for m in RecordingReader(path).messages([TOPIC_GAP]):
        if isinstance(m.message, pb.Gap):
            yield proto_to_gap(m.message)


def iter_datagrams(path: str | Path, topic: str) -> Iterator[RawDatagram]:
    """Every raw datagram of ``topic`` (/vision/raw or /referee/raw) with its receive time."""
    if topic not in DATAGRAM_TOPICS:
        raise ValueError(f"not a datagram topic: {topic!r} (use one of {DATAGRAM_TOPICS})")
    for m in RecordingReader(path).messages([topic]):
        if isinstance(m.message, pb.Datagram):
            yield proto_to_datagram(m.message)


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The file's metadata records by name (e.g. ``susano-ai/run``)."""
    reader = RecordingReader(path)
    for _ in reader.messages(metadata_only=True):
        pass
    return reader.report.metadata


def read_config(path: str | Path) -> dict[str, Any]:
    """The configuration the recording was made with (metadata, else the attachment)."""
    reader = RecordingReader(path)
    for _ in reader.messages(metadata_only=True):
        pass
    meta = reader.report.metadata.get(METADATA_CONFIG, {})
    text = meta.get("json")
    if text is None and ATTACHMENT_CONFIG in reader.report.attachments:
        text = reader.report.attachments[ATTACHMENT_CONFIG].decode("utf-8", "replace")
    if text is None:
        raise RecordingError(f"{path}: no stored configuration")
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise RecordingError(f"{path}: stored configuration is not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise RecordingError(f"{path}: stored configuration is not a JSON object")
    return value


__all__ = [
    "METADATA_RUN",
    "ReadReport",
    "RecordedMessage",
    "Recording",
    "RecordingError",
    "RecordingReader",
    "iter_datagrams",
    "iter_gaps",
    "iter_messages",
    "iter_ticks",
    "read_config",
    "read_metadata",
    "read_recording",
    "scan",
]
