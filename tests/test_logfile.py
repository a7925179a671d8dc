"""SSL log files: the grSim capture reads whole; torn, corrupt and hostile files stop cleanly."""

from __future__ import annotations

import gzip
import struct
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from susano_ai.logfile import (
    MAX_PAYLOAD,
    TYPE_REFEREE_2013,
    TYPE_VISION_2014,
    LogFileError,
    LogReader,
    LogWriter,
    iter_log,
)

CAPTURE = Path(__file__).resolve().parent / "data" / "grsim-divA-static-5s.log"
HEADER = b"SSL_LOG_FILE" + struct.pack(">i", 1)


def test_the_grsim_capture_reads_whole() -> None:
    reader = LogReader(CAPTURE)
    records = list(reader)
    assert len(records) == 1177 and reader.problem is None and not reader.indexed
    assert all(r.type == TYPE_VISION_2014 for r in records)
    times = [r.t_ns for r in records]
    assert times == sorted(times) and (times[-1] - times[0]) / 1e9 == pytest.approx(5.0, abs=0.1)


@pytest.mark.parametrize(
    ("compress", "index"), [(False, False), (True, False), (False, True), (True, True)]
)
def test_writer_round_trip(tmp_path: Path, compress: bool, index: bool) -> None:
    path = tmp_path / ("x.log.gz" if compress else "x.log")
    written = [
        (i * 1000, TYPE_VISION_2014 if i % 2 else TYPE_REFEREE_2013, bytes([i]) * i)
        for i in range(20)
    ]
    with LogWriter(path, compress=compress, index=index) as writer:
        for t, kind, payload in written:
            writer.write(t, kind, payload)
    reader = LogReader(path)
    got = [(r.t_ns, r.type, r.payload) for r in reader]
    assert got == written and reader.problem is None and reader.indexed == index
    assert (path.read_bytes()[:2] == b"\x1f\x8b") == compress


def test_a_torn_tail_stops_cleanly_with_a_reason(tmp_path: Path) -> None:
    data = CAPTURE.read_bytes()
    for cut in (len(data) - 1, len(data) - 200, 16 + 10):
        path = tmp_path / f"torn{cut}.log"
        path.write_bytes(data[:cut])
        reader = LogReader(path)
        records = list(reader)
        assert reader.problem is not None and "torn" in reader.problem
        assert len(records) < 1177


def test_a_torn_gzip_file_stops_cleanly(tmp_path: Path) -> None:
    packed = gzip.compress(CAPTURE.read_bytes())
    path = tmp_path / "torn.log.gz"
    path.write_bytes(packed[: len(packed) // 2])
    reader = LogReader(path)
    records = list(reader)
    assert 0 < len(records) < 1177 and reader.problem is not None


def test_a_giant_size_is_never_read(tmp_path: Path) -> None:
    path = tmp_path / "giant.log"
    path.write_bytes(HEADER + struct.pack(">qii", 1, 4, 0x7FFFFFFF) + b"x" * 100)
    reader = LogReader(path)
    assert list(reader) == [] and "payload size 2147483647" in (reader.problem or "")
    path.write_bytes(HEADER + struct.pack(">qii", 1, 4, -5))
    reader = LogReader(path)
    assert list(reader) == [] and reader.problem is not None
    assert MAX_PAYLOAD == 16 * 1024 * 1024


@pytest.mark.parametrize(
    "content", [b"", b"SSL_LOG_FIL", b"hello world, not a log", HEADER[:12] + struct.pack(">i", 2)]
)
def test_not_a_log_file_is_a_clear_error(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "bad.log"
    path.write_bytes(content)
    with pytest.raises(LogFileError, match=r"bad\.log"):
        list(iter_log(path))


def test_a_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(LogFileError, match="cannot open"):
        list(iter_log(tmp_path / "nope.log"))


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_after_the_header_never_raise(tmp_path: Path, tail: bytes) -> None:
    path = tmp_path / "fuzz.log"
    path.write_bytes(HEADER + tail)
    reader = LogReader(path)
    total = sum(16 + len(r.payload) for r in reader)
    assert total <= len(tail)
