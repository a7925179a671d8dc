"""``susano-ai replay``: run the team AI again on a recording's raw inputs."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from ..config import Config, ConfigError, with_overrides
from ..logfile import LogFileError
from ..recording.reader import RecordingError, read_metadata, scan
from ..recording.writer import TOPIC_GAP, Recorder
from ..replay import (
    ReplayResult,
    is_league_log,
    recorded_config,
    replay_league_log,
    replay_recording,
    settings_not_recorded,
)
from ..report import RobotRun, summarize
from ..tick.record import (
    TOPIC_CONTROL,
    TOPIC_REFEREE,
    TOPIC_SCENE,
    TOPIC_TICK,
    TOPIC_VISION,
    TickRecord,
)
from ..units import s_to_ns
from . import config_from_args, invocation, subparser
from .inspect import LOG_TYPES, top_speed
from .plot import REPLAY_LABEL

# Topics replay reads, or knows it does not need (the scene is drawn from the ticks, gap markers
# are reported from the file).
_USED = {TOPIC_TICK, TOPIC_VISION, TOPIC_REFEREE, TOPIC_CONTROL}
_KNOWN = _USED | {TOPIC_SCENE, TOPIC_GAP}
PROGRESS_S = 0.25  # how often the progress line is redrawn (terminal only)


def register(sub: Any) -> None:
    p = subparser(
        sub,
        "replay",
        "re-run the tick on a recording (MCAP) or a league log, and compare",
        "Replay an MCAP recording made by `susano-ai run` or `sim`: every tick is run again on\n"
        "the raw vision, referee and control inputs it had, with the recording's clock and its\n"
        "stored config, and compared with what was recorded (radio payload and planner\n"
        "decisions, bit for bit). --set changes the stored config (e.g. --set planner.e_cr=350)\n"
        "to see what a tuned planner would have done; --out writes the replayed ticks as a new\n"
        "recording.\n\n"
        "A league log (SSL_LOG_FILE, .log or .log.gz) is ticked through on a 16 ms grid; it needs\n"
        "--config for the team. A stretch without packets longer than --max-gap is skipped, not\n"
        "ticked through; records of other types (e.g. 2: old vision, 5: tracker) are counted.\n\n"
        "On a terminal a progress line shows the ticks and how many times real time; at the end\n"
        "a summary per robot. --out is written only when the input could be read: as OUT.partial\n"
        "while running, renamed at the end; Ctrl-C leaves the finished part as\n"
        "OUT-partial.mcap. An existing OUT is refused unless --force.\n\n"
        "Exit status: 0; 1 with --check when a tick differs, or a league log with nothing to\n"
        "replay; 2 the input or the config cannot be read; 130 interrupted.\n\n"
        "examples:\n"
        "  susano-ai replay recordings/susano-20261213-101500.mcap\n"
        "  susano-ai replay recordings/X.mcap --set planner.e_cr=350 --out recordings/tuned.mcap\n"
        "  susano-ai replay match.log.gz --config my-match.toml --set team.color=yellow \\\n"
        "      --out recordings/match-replay.mcap",
    )
    p.add_argument("recording", type=Path, help="an MCAP recording or an SSL league log file")
    p.add_argument("--out", type=Path, help="write the replayed ticks to this new MCAP file")
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.add_argument(
        "--check", action="store_true", help="exit 1 unless every tick replays identically"
    )
    p.add_argument("--json", action="store_true", help="the summary as one JSON object on stdout")
    p.add_argument(
        "--max-gap",
        type=float,
        default=1.0,
        metavar="S",
        help="league logs: skip a stretch of more than S seconds without packets (default 1)",
    )
    p.set_defaults(func=_replay)


def _fail(message: str) -> int:
    print(f"susano-ai replay: {message}", file=sys.stderr)
    return 2


def _replay(args: argparse.Namespace) -> int:
    path: Path = args.recording
    if not path.is_file():
        return _fail(f"{path}: no such file")
    if not args.max_gap > 0:
        return _fail("--max-gap must be a positive number of seconds")
    try:
        league = is_league_log(path)
        if not league and path.suffix in (".log", ".gz"):
            with path.open("rb") as fh:
                if fh.read(8) != b"\x89MCAP0\r\n":
                    return _fail(
                        f"{path}: neither an SSL log file (no SSL_LOG_FILE header) nor MCAP"
                    )
        cfg = _config(args, path, league)
        report = None if league else scan(path)
    except (ConfigError, RecordingError, OSError) as exc:
        return _fail(str(exc))
    out: Path | None = args.out
    if out is not None and out.exists() and not args.force:
        return _fail(f"{out} exists; not overwriting it (--force replaces it)")
    partial = out.with_name(out.name + ".partial") if out is not None else None
    if partial is not None:
        with contextlib.suppress(FileNotFoundError):
            partial.unlink()  # left by a run that was killed
    recorder = None
    if partial is not None:
        offset = 0 if league else _unix_offset(path)
        recorder = Recorder(
            partial,
            cfg.recording,
            config=cfg.to_dict(),
            label=REPLAY_LABEL,
            block=True,
            log_time_offset_ns=offset,
        )
        try:
            recorder.start()
        except OSError as exc:
            return _fail(f"{out}: {exc}")
    watch = Watch(sys.stderr)
    packets = 0
    try:
        if league:
            result, packets = replay_league_log(
                path, cfg, recorder, max_gap_ns=s_to_ns(args.max_gap), on_tick=watch.on_tick
            )
        else:
            result = replay_recording(path, cfg, recorder, on_tick=watch.on_tick)
    except (RecordingError, LogFileError) as exc:
        watch.finish()
        if recorder is not None and partial is not None:
            recorder.discard()
            with contextlib.suppress(FileNotFoundError):
                partial.unlink()
        return _fail(str(exc))
    except KeyboardInterrupt:
        watch.finish()
        if recorder is not None and partial is not None and out is not None:
            recorder.close()
            kept = out.with_name(f"{out.stem}-partial{out.suffix or '.mcap'}")
            os.replace(partial, kept)
            print(f"interrupted after {watch.ticks} ticks; partial output: {kept}", file=sys.stderr)
        else:
            print(f"interrupted after {watch.ticks} ticks", file=sys.stderr)
        return 130
    watch.finish()
    nothing = result.ticks == 0 if not league else packets == 0
    if recorder is not None and partial is not None and out is not None:
        if nothing:  # an input with nothing to replay: no output either
            recorder.discard()
            with contextlib.suppress(FileNotFoundError):
                partial.unlink()
            out = None
        else:
            recorder.close()
            os.replace(partial, out)
    summary = _summary(path, league, result, packets, watch, report)
    if not league and not args.config:
        summary["settings_not_recorded"] = settings_not_recorded(path, cfg)
    if out is not None:
        summary["out"] = str(out)
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        _print(summary, result, sys.stdout)
    if nothing and league:
        return 1  # a league log with nothing to replay: say so by the exit status too
    if args.check and not result.all_identical:
        return 1
    return 0


def _unix_offset(path: Path) -> int:
    """The replayed recording's offset from its clock to Unix time, so the new file's log_time is
    the original's (older recordings: from its start times)."""
    run = read_metadata(path).get("susano-ai/run", {})
    with contextlib.suppress(KeyError, ValueError):
        return int(run["log_time_offset_ns"])
    with contextlib.suppress(KeyError, ValueError):
        return int(run["start_unix_ns"]) - int(run["start_clock_ns"])
    return 0


class Watch:
    """Sees each replayed tick: a progress line on a terminal (never in a pipe), and the data
    for the closing per-robot summary."""

    def __init__(self, out: TextIO) -> None:
        self.out = out
        self.tty = out.isatty()
        self.ticks = 0
        self.records: list[TickRecord] = []
        self.first_ns: int | None = None
        self.last_ns = 0
        self.covered_ns = 0  # time ticked through (a skipped gap counts one tick)
        self.started = time.monotonic()
        self._shown = 0.0
        self._drawn = False

    def on_tick(self, rec: TickRecord) -> None:
        self.ticks += 1
        self.records.append(rec)
        if self.first_ns is None:
            self.first_ns = rec.t_ns
        elif rec.t_ns > self.last_ns:
            self.covered_ns += min(rec.t_ns - self.last_ns, 100_000_000)
        self.last_ns = rec.t_ns
        if not self.tty:
            return
        now = time.monotonic()
        if self._drawn and now - self._shown < PROGRESS_S:
            return
        self._shown = now
        self._drawn = True
        self.out.write(f"\rreplay: {self.ticks} ticks, {self.speed():.1f} x real time   ")
        self.out.flush()

    def speed(self) -> float:
        wall = time.monotonic() - self.started
        return self.covered_ns / 1e9 / wall if wall > 0 else 0.0

    def finish(self) -> None:
        if self._drawn:
            self.out.write("\n")
            self.out.flush()
            self._drawn = False


def _robots(records: list[TickRecord]) -> list[RobotRun]:
    """Per own robot that got a decision: the sim summary, toward its last decision's target."""
    targets: dict[int, tuple[float, float]] = {}
    for rec in records:
        for d in rec.decisions:
            if math.isfinite(d.target_x) and math.isfinite(d.target_y):
                targets[d.robot_id] = (d.target_x, d.target_y)
    return summarize(records, targets)


def _summary(
    path: Path,
    league: bool,
    result: ReplayResult,
    packets: int,
    watch: Watch,
    report: Any,
) -> dict[str, Any]:
    runs = _robots(watch.records)
    speeds: dict[int, list[float]] = {}
    for rec in watch.records:
        for r in rec.world.own if rec.world is not None else ():
            speeds.setdefault(r.id, []).append(math.hypot(r.vx, r.vy))
    s: dict[str, Any] = {
        "file": str(path),
        "kind": "league_log" if league else "mcap",
        "ticks": result.ticks,
        "span_s": round(((watch.last_ns - (watch.first_ns or 0)) / 1e9), 3),
        "times_real_time": round(watch.speed(), 1),
        "complete_file": result.complete_file,
        "source_error": result.source_error,
        "robots": [
            {
                "id": run.id,
                "target": list(run.target),
                "reached": run.reached,
                "time_s": None if math.isnan(run.time_s) else round(run.time_s, 3),
                "final_error_mm": None
                if math.isnan(run.final_error_mm)
                else round(run.final_error_mm, 1),
                "path_m": round(run.path_mm / 1000, 3),
                "top_speed": round(top_speed(speeds.get(run.id, [])), 3),
            }
            for run in runs
        ],
    }
    if league:
        s["packets"] = packets
        s["skipped_types"] = {
            LOG_TYPES.get(k, f"type_{k}"): n for k, n in sorted(result.skipped_types.items())
        }
        t0 = watch.first_ns or 0  # the gaps' start and end, s from the first tick
        s["gaps_s"] = [[round((b - t0) / 1e9, 3), round((a - t0) / 1e9, 3)] for b, a in result.gaps]
    else:
        s["identical"] = result.identical
        s["differences"] = list(result.differences)
        counts = report.topic_counts if report is not None else {}
        s["skipped_topics"] = {t: n for t, n in sorted(counts.items()) if t not in _KNOWN}
        s["recording_gaps"] = counts.get(TOPIC_GAP, 0)
    return s


def _print(s: dict[str, Any], result: ReplayResult, out: TextIO) -> None:
    path = s["file"]
    speed = f" ({s['times_real_time']:.1f} x real time)" if s["ticks"] else ""
    if s["kind"] == "league_log":
        out.write(f"{path}: {s['packets']} vision/referee packets, {s['ticks']} ticks run{speed}\n")
        for name, n in s["skipped_types"].items():
            out.write(f"  skipped: {n} records of type {name} (replay uses vision_2014, referee)\n")
        for start, end in s["gaps_s"]:
            out.write(
                f"  gap: no packet for {end - start:.1f} s (from {start:.1f} s to {end:.1f} s): "
                "skipped, not ticked through\n"
            )
        if not s["packets"]:
            out.write("  nothing to replay: no vision or referee record\n")
    else:
        unfinished = "" if s["complete_file"] else " (the file was not finished)"
        out.write(
            f"{path}: {s['ticks']} ticks replayed, {s['identical']} identical to the "
            f"recording{unfinished}{speed}\n"
        )
        for line in s["differences"]:
            out.write(f"  differs: {line}\n")
        for topic, n in s["skipped_topics"].items():
            out.write(f"  skipped: {n} messages on {topic} (not used by replay)\n")
        if s["recording_gaps"]:
            out.write(f"  the recorder lost data {s['recording_gaps']} times (/recording/gap)\n")
        newer = s.get("settings_not_recorded") or []
        if newer:
            out.write(
                f"  note: the recording's config has no {', '.join(newer)}: added since it "
                "was made, replayed at today's defaults (a difference may be that)\n"
            )
        if not s["ticks"]:
            out.write("  nothing to replay: no tick record\n")
    for r in s["robots"]:
        state = f"reached in {r['time_s']:4.1f} s" if r["reached"] else "not settled"
        err = "-" if r["final_error_mm"] is None else f"{r['final_error_mm']:.1f} mm"
        out.write(
            f"robot {r['id']}: {state} at ({r['target'][0]:.0f}, {r['target'][1]:.0f}), final "
            f"error {err}, path {r['path_m']:.2f} m, top speed {r['top_speed']:.2f} m/s\n"
        )
    if result.source_error:
        out.write(f"  note: reading stopped early: {result.source_error}\n")
    if "out" in s:
        out.write(f"wrote {s['out']}\nplot it: {invocation('plot')} {s['out']}\n")
    out.flush()


def _config(args: argparse.Namespace, path: Path, league: bool) -> Config:
    if league:
        if not args.config:
            raise ConfigError("a league log carries no config: give --config (and the team)")
        return config_from_args(args)
    if args.config:
        return config_from_args(args)
    return with_overrides(recorded_config(path), list(args.overrides))
