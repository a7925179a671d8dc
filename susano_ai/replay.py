"""Replay: run the same tick core on a recording's raw inputs, with the recording's clock.

An MCAP recording made by the daemon holds every raw vision and referee datagram with its receive
time, every live control command with the tick that applied it, every tick's time, and the config.
Replaying feeds each tick exactly the inputs it had and compares what it decides with what was
recorded (radio payload bytes and every planner decision, bit for bit). With ``--set`` overrides
the same inputs show what a changed planner would have done.

A league log file (``SSL_LOG_FILE``, ``.log`` or ``.log.gz``) has vision and referee packets with
receive times: replay ticks through it on a 16 ms grid, which shows what this team AI would have
commanded in that match.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .config import Config, config_from_dict
from .datagram import Datagram
from .logfile import LogReader
from .proto import susano_record_pb2 as pb
from .recording.reader import RecordingReader, read_config
from .recording.records import proto_to_tick, tick_to_proto
from .recording.writer import TickRecorder
from .tick.core import TickCore, TickInputs, TickOutput, run_tick
from .tick.goals import ControlCommand, ControlParseError, parse_control
from .tick.record import (
    TOPIC_CONTROL,
    TOPIC_REFEREE,
    TOPIC_TICK,
    TOPIC_VISION,
    LinkStatus,
    TickRecord,
)
from .units import ms_to_ns

LOG_VISION = 4
LOG_REFEREE = 3
REPLAY_LINK = LinkStatus("replay", "replay", {})


@dataclass
class ReplayResult:
    ticks: int = 0
    identical: int = 0
    differences: list[str] = field(default_factory=list)  # the first few, for the report
    complete_file: bool = True
    source_error: str = ""
    compared: bool = True  # False for league logs: there is no recorded decision to compare
    # League logs: records of a type replay does not use, by type; and the time gaps skipped
    # (start, end ns: no packet for longer than ``max_gap_ns``, so no tick was run in between).
    skipped_types: dict[int, int] = field(default_factory=dict)
    gaps: list[tuple[int, int]] = field(default_factory=list)

    @property
    def all_identical(self) -> bool:
        return self.compared and self.ticks > 0 and self.identical == self.ticks


def is_league_log(path: Path) -> bool:
    with path.open("rb") as fh:
        head = fh.read(12)
    return head == b"SSL_LOG_FILE" or head[:2] == b"\x1f\x8b"


def recorded_config(path: Path) -> Config:
    """The configuration stored in a recording, less any setting today's code no longer has
    (:func:`settings_removed`)."""
    known, _ = _known_settings(read_config(path))
    return config_from_dict(known, source=f"{path} (stored config)")


def settings_removed(path: Path) -> list[str]:
    """Settings (``section.key``) the recording's stored config has and today's code does not:
    removed since the recording was made, so replay leaves them out."""
    return sorted(_known_settings(read_config(path))[1])


def _known_settings(stored: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """``stored`` without the sections and keys :class:`Config` no longer has, and their names
    (the field geometry and the config's sources are kept as they are)."""
    hints = typing.get_type_hints(Config)
    kept: dict[str, Any] = {}
    gone: list[str] = []
    for section, values in stored.items():
        tp = hints.get(section)
        if section in ("geometry", "sources"):
            kept[section] = values
        elif tp is None:
            gone.append(section)
        elif dataclasses.is_dataclass(tp) and isinstance(values, dict):
            names = {f.name for f in dataclasses.fields(tp)}
            kept[section] = {k: v for k, v in values.items() if k in names}
            gone += [f"{section}.{k}" for k in values if k not in names]
        else:
            kept[section] = values
    return kept, gone


def settings_not_recorded(path: Path, cfg: Config) -> list[str]:
    """Settings (``section.key``) that today's code has (``cfg``, loaded from the recording) and
    the recording's stored config does not: added since the recording was made, so replay runs
    them at today's defaults."""
    stored = read_config(path)
    missing = []
    for section, values in cfg.to_dict().items():
        if not isinstance(values, dict):  # "sources": where the config came from, not a setting
            continue
        have = stored.get(section)
        if not isinstance(have, dict):
            missing.append(section)
            continue
        missing += [f"{section}.{key}" for key in values if key not in have]
    return missing


def replay_recording(
    path: Path,
    cfg: Config,
    recorder: TickRecorder | None = None,
    *,
    max_differences: int = 10,
    on_tick: Callable[[TickRecord], None] | None = None,
) -> ReplayResult:
    """Re-run every recorded tick of an MCAP recording and compare it with the recording.

    ``on_tick`` sees each replayed tick record (progress, a summary); it changes nothing."""
    reader = RecordingReader(path)
    topics = [TOPIC_TICK, TOPIC_VISION, TOPIC_REFEREE, TOPIC_CONTROL]
    # the tick records as their bytes in the file (a tenth of the decoded record), each decoded
    # when its turn comes: a long recording's ticks fit in memory
    ticks: list[bytes] = []
    raw: list[tuple[int, int, str, bytes, str]] = []  # (time, order, topic, data, source)
    for order, m in enumerate(reader.messages(topics)):
        if m.message is None:
            continue
        if m.topic == TOPIC_TICK:
            ticks.append(m.data)
        else:
            msg = m.message
            raw.append((msg.t_recv_ns, order, m.topic, bytes(msg.data), msg.source))
    raw.sort()
    result = ReplayResult(complete_file=reader.report.complete, source_error=reader.report.error)
    core = TickCore(cfg)
    cursor = 0
    for data in ticks:
        message = pb.TickRecord.FromString(data)
        rec = proto_to_tick(message)
        decisions = [d.SerializeToString() for d in message.decisions]
        inputs, cursor = _inputs_until(raw, cursor, rec.t_ns)
        out, mine = run_tick(
            core,
            rec.tick,
            rec.t_ns,
            inputs,
            scheduled_ns=rec.scheduled_ns,
            lateness_ns=rec.lateness_ns,
            send=_reports(rec.link),
            sink=recorder,
            shutdown=rec.safety == "shutdown",
        )
        result.ticks += 1
        if on_tick is not None:
            on_tick(mine)
        diff = _difference(rec, decisions, out, mine)
        if diff is None:
            result.identical += 1
        elif len(result.differences) < max_differences:
            result.differences.append(f"tick {rec.tick}: {diff}")
    return result


def _reports(link: LinkStatus) -> Callable[[TickOutput], LinkStatus]:
    """A replayed tick's radio: nothing is sent, the status is the one given."""
    return lambda _out: link


def _inputs_until(
    raw: Sequence[tuple[int, int, str, bytes, str]], cursor: int, t_ns: int
) -> tuple[TickInputs, int]:
    """The inputs of the tick at ``t_ns``: each datagram with its recorded source as the sender
    (a recording made before senders were recorded says ``vision`` or ``referee``)."""
    vision: list[Datagram] = []
    referee: list[Datagram] = []
    control: list[ControlCommand] = []
    while cursor < len(raw) and raw[cursor][0] <= t_ns:
        t, _, topic, data, source = raw[cursor]
        cursor += 1
        if topic == TOPIC_VISION:
            vision.append(Datagram(t, data, source))
        elif topic == TOPIC_REFEREE:
            referee.append(Datagram(t, data, source))
        else:
            try:
                control.append(parse_control(json.loads(data)))
            except (ValueError, ControlParseError):
                continue  # a damaged control record: the live daemon never applied it either
    return TickInputs(vision=vision, referee=referee, control=control), cursor


def _difference(
    rec: TickRecord, decisions: list[bytes], out: TickOutput, mine: TickRecord
) -> str | None:
    if rec.safety != out.safety:
        return f"safety {out.safety!r}, recorded {rec.safety!r}"
    if rec.radio_frames and rec.radio_frames != out.frames:
        return "radio frames differ"
    again = [d.SerializeToString() for d in tick_to_proto(mine).decisions]
    if again != decisions:
        ids = [d.robot_id for d in out.decisions]
        return f"planner decisions differ (robots {ids})"
    return None


def replay_league_log(
    path: Path,
    cfg: Config,
    recorder: TickRecorder | None = None,
    *,
    max_gap_ns: int | None = None,
    on_tick: Callable[[TickRecord], None] | None = None,
) -> tuple[ReplayResult, int]:
    """Tick through a league log file on the configured period; returns (result, packets).

    With ``max_gap_ns``, a stretch without packets longer than that is skipped (the grid
    resumes at the next packet, in phase) instead of ticked through, and listed in
    ``result.gaps``; None ticks through every gap. ``on_tick`` sees each tick record."""
    reader = LogReader(path)
    period = ms_to_ns(cfg.tick.period_ms)
    core = TickCore(cfg)
    result = ReplayResult(compared=False)
    packets = 0
    pending_v: list[Datagram] = []
    pending_r: list[Datagram] = []
    next_tick: int | None = None
    index = 0
    for t_ns, kind, data in _log_inputs(reader, result.skipped_types):
        if next_tick is None:
            next_tick = t_ns + period
        while t_ns > next_tick:
            inputs = TickInputs(vision=pending_v, referee=pending_r)
            _, mine = run_tick(
                core,
                index,
                next_tick,
                inputs,
                scheduled_ns=next_tick,
                lateness_ns=0,
                send=_reports(REPLAY_LINK),
                sink=recorder,
            )
            pending_v, pending_r = [], []
            result.ticks += 1
            index += 1
            next_tick += period
            if on_tick is not None:
                on_tick(mine)
            if max_gap_ns is not None and t_ns - next_tick > max_gap_ns:
                result.gaps.append((next_tick - period, t_ns))
                next_tick += -(-(t_ns - next_tick) // period) * period  # first grid time >= t_ns
        # A league log does not say who sent a packet: the sender is left empty.
        (pending_v if kind == LOG_VISION else pending_r).append(Datagram(t_ns, data, ""))
        packets += 1
    result.complete_file = not reader.problem
    result.source_error = reader.problem or ""
    return result, packets


def _log_inputs(reader: LogReader, skipped: dict[int, int]) -> Iterator[tuple[int, int, bytes]]:
    for record in reader:
        if record.type in (LOG_VISION, LOG_REFEREE):
            yield record.t_ns, record.type, record.payload
        else:
            skipped[record.type] = skipped.get(record.type, 0) + 1
