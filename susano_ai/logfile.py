"""The league's own SSL log files (``SSL_LOG_FILE``, version 1): a safe reader and a writer.

Layout (PROTOCOLS.md): the 12 ASCII bytes ``SSL_LOG_FILE``, a big-endian int32 version (1), then
records of big-endian int64 receive time (ns, unix), int32 message type, int32 payload size and
the payload. A ``.gz`` file is one gzip stream over all of it (detected by its magic bytes, not
its name). An optional index record comes last (time 0, type 6, N int64 offsets, an int64 equal to
the index record's length, then ``INDEXED``); it is checked and not yielded as a record.

The reader never trusts a size: a payload above ``max_payload`` (16 MiB), a negative size or a
record cut short ends the iteration cleanly, with the reason in :attr:`LogReader.problem`.
A file that is not an SSL log at all raises :class:`LogFileError`.
"""

from __future__ import annotations

import gzip
import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

MAGIC = b"SSL_LOG_FILE"
VERSION = 1
HEADER = struct.Struct(">12si")
RECORD = struct.Struct(">qii")
MAX_PAYLOAD = 16 * 1024 * 1024
INDEX_MARK = b"INDEXED"

TYPE_BLANK = 0
TYPE_UNKNOWN = 1
TYPE_VISION_2010 = 2
TYPE_REFEREE_2013 = 3
TYPE_VISION_2014 = 4
TYPE_TRACKER_2020 = 5
TYPE_INDEX_2021 = 6


class LogFileError(ValueError):
    """The file is not a readable SSL log file (message names the file and the problem)."""


@dataclass(frozen=True, slots=True)
class LogRecord:
    t_ns: int
    type: int
    payload: bytes
    offset: int = 0


def _open(path: Path) -> io.BufferedIOBase:
    fh: io.BufferedIOBase = path.open("rb")
    magic = fh.read(2)
    fh.seek(0)
    if magic == b"\x1f\x8b":
        fh.close()
        return gzip.open(path, "rb")
    return fh


class LogReader:
    """Iterate the records of an SSL log file; :attr:`problem` says why reading stopped early.

    ``indexed`` is True when a valid index record ended the file; ``count`` counts the records
    yielded so far.
    """

    def __init__(self, path: str | Path, *, max_payload: int = MAX_PAYLOAD) -> None:
        self.path = Path(path)
        self.max_payload = max_payload
        self.problem: str | None = None
        self.indexed = False
        self.count = 0
        self.version = VERSION

    def __iter__(self) -> Iterator[LogRecord]:
        try:
            fh = _open(self.path)
        except OSError as exc:
            raise LogFileError(f"{self.path}: cannot open: {exc.strerror or exc}") from None
        with fh:
            try:
                head = fh.read(HEADER.size)
            except (OSError, EOFError, zlib.error) as exc:
                raise LogFileError(f"{self.path}: cannot read the header: {exc}") from None
            if len(head) < HEADER.size or not head.startswith(MAGIC):
                raise LogFileError(f"{self.path}: not an SSL log file (no SSL_LOG_FILE header)")
            _, version = HEADER.unpack(head)
            if version != VERSION:
                raise LogFileError(f"{self.path}: SSL log file version {version}, only 1 is known")
            yield from self._records(fh)

    def _records(self, fh: io.BufferedIOBase) -> Iterator[LogRecord]:
        offset = HEADER.size
        while True:
            try:
                head = fh.read(RECORD.size)
                if not head:
                    return
                if len(head) < RECORD.size:
                    self.problem = f"torn record header at byte {offset} (file cut short)"
                    return
                t_ns, kind, size = RECORD.unpack(head)
                if size < 0 or size > self.max_payload:
                    self.problem = f"corrupt record at byte {offset}: payload size {size}"
                    return
                payload = fh.read(size)
            except (OSError, EOFError, zlib.error) as exc:
                self.problem = f"unreadable data after byte {offset}: {exc}"
                return
            if len(payload) < size:
                self.problem = f"torn record at byte {offset}: {len(payload)} of {size} bytes"
                return
            if kind == TYPE_INDEX_2021 and t_ns == 0 and self._is_index(payload, size):
                self.indexed = True
                return
            self.count += 1
            yield LogRecord(t_ns=t_ns, type=kind, payload=payload, offset=offset)
            offset += RECORD.size + size

    @staticmethod
    def _is_index(payload: bytes, size: int) -> bool:
        tail = len(INDEX_MARK) + 8
        if size < tail or not payload.endswith(INDEX_MARK) or (size - tail) % 8:
            return False
        (length,) = struct.unpack(">q", payload[-tail : -len(INDEX_MARK)])
        return bool(length == RECORD.size + size)


def iter_log(path: str | Path, *, max_payload: int = MAX_PAYLOAD) -> Iterator[LogRecord]:
    """The records of ``path`` (use :class:`LogReader` to see why a torn file stopped)."""
    return iter(LogReader(path, max_payload=max_payload))


class LogWriter:
    """Write an SSL log file (optionally gzip-compressed, optionally with an index record)."""

    def __init__(self, path: str | Path, *, compress: bool = False, index: bool = False) -> None:
        self.path = Path(path)
        # Kept open until close() (the writer is itself a context manager).
        self._fh: io.BufferedIOBase = (
            gzip.open(self.path, "wb") if compress else self.path.open("wb")  # noqa: SIM115
        )
        self._fh.write(HEADER.pack(MAGIC, VERSION))
        self._offset = HEADER.size
        self._offsets: list[int] | None = [] if index else None

    def write(self, t_ns: int, kind: int, payload: bytes) -> None:
        if len(payload) > MAX_PAYLOAD:
            raise ValueError(f"payload of {len(payload)} bytes is above {MAX_PAYLOAD}")
        if self._offsets is not None:
            self._offsets.append(self._offset)
        self._fh.write(RECORD.pack(t_ns, kind, len(payload)))
        self._fh.write(payload)
        self._offset += RECORD.size + len(payload)

    def close(self) -> None:
        if self._fh.closed:
            return
        if self._offsets is not None:
            body = b"".join(struct.pack(">q", o) for o in self._offsets)
            size = len(body) + 8 + len(INDEX_MARK)
            body += struct.pack(">q", RECORD.size + size) + INDEX_MARK
            self._fh.write(RECORD.pack(0, TYPE_INDEX_2021, size))
            self._fh.write(body)
        self._fh.close()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
