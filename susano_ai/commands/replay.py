"""``susano-ai replay``: run the team AI again on a recording's raw inputs."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from array import array
from collections import deque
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
    settings_removed,
)
from ..report import RobotRun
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
from .inspect import LOG_TYPES, REPLAY_LABEL, SPEED_WINDOW

# Topics replay reads, or knows it does not need (the scene is drawn from the ticks, gap markers
# are reported from the file).
_USED = {TOPIC_TICK, TOPIC_VISION, TOPIC_REFEREE, TOPIC_CONTROL}
_KNOWN = _USED | {TOPIC_SCENE, TOPIC_GAP}
PROGRESS_S = 0.25  # how often the progress line is redrawn (terminal only)
MOVING_SPEED = 0.05  # m/s: a robot commanded faster than this is told to move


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
        "a summary per robot (for a league log: what this AI would have commanded). --out is\n"
        "written only when the input could be read: as OUT.partial while running, renamed at the\n"
        "end; Ctrl-C leaves the finished part as OUT-partial.mcap. An existing OUT is refused\n"
        "unless --force (never the input itself).\n\n"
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
    if out is not None and out.exists() and out.samefile(path):
        return _fail(f"--out {out} is the input: not replacing it, even with --force")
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
    summary = _summary(path, league, result, packets, watch, report, cfg.tick.period_ms / 1e3)
    if not league and not args.config:
        summary["settings_not_recorded"] = settings_not_recorded(path, cfg)
        summary["settings_removed"] = settings_removed(path)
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
        self.robots = RobotSummary()
        self.first_ns: int | None = None
        self.last_ns = 0
        self.covered_ns = 0  # time ticked through (a skipped gap counts one tick)
        self.started = time.monotonic()
        self._shown = 0.0
        self._drawn = False
        # what the team AI commanded, per robot: top speed and ticks it was told to move
        self.commanded_top: dict[int, float] = {}
        self.commanded_moving: dict[int, int] = {}

    def on_tick(self, rec: TickRecord) -> None:
        self.ticks += 1
        self.robots.add(rec)
        for d in rec.decisions:
            if math.isfinite(d.speed):
                top = self.commanded_top.get(d.robot_id, 0.0)
                self.commanded_top[d.robot_id] = max(top, d.speed)
            moving = int(d.speed > MOVING_SPEED)
            self.commanded_moving[d.robot_id] = self.commanded_moving.get(d.robot_id, 0) + moving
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


class _Robot:
    """One own robot's part of :class:`RobotSummary`."""

    def __init__(self, rid: int) -> None:
        self.run = RobotRun(rid, (math.nan, math.nan))
        self.goal: tuple[float, float] | None = None  # its last decision's target
        self.last: tuple[float, float] | None = None
        self.path_mm = 0.0  # every tracked step so far
        self.window: deque[float] = deque(maxlen=SPEED_WINDOW)
        self.samples = 0
        self.top = 0.0  # top_speed() of the speeds so far
        self.low = math.inf  # their minimum, while fewer than SPEED_WINDOW
        self.sides: set[int] = set()
        # (s from the first tick, x, y, speed, path so far) of each tick since its target last
        # changed: where it may have reached the target it had at the end
        self.since: array[float] = array("d")

    def step(self, t_s: float, x: float, y: float, speed: float, clearance: float) -> None:
        if self.last is not None:
            self.path_mm += math.dist(self.last, (x, y))
        self.last = (x, y)
        self.run.min_clearance_mm = min(self.run.min_clearance_mm, clearance)
        self.samples += 1
        self.window.append(speed)
        if self.samples < SPEED_WINDOW:
            self.low = min(self.low, speed)
        else:
            self.top = max(self.top, min(self.window))
        if self.goal is not None:
            self.since.extend((t_s, x, y, speed, self.path_mm))

    def finish(self, tolerance_mm: float, speed_tol: float) -> RobotRun:
        run = self.run
        assert self.goal is not None
        run.target = self.goal
        run.path_mm = self.path_mm
        if self.samples:  # top_speed(): with fewer samples than the window, their minimum
            run.max_speed = self.top if self.samples >= SPEED_WINDOW else self.low
        if self.last is not None:
            run.final_error_mm = math.dist(self.last, self.goal)
        for k in range(0, len(self.since), 5):
            t, x, y, speed, path = self.since[k : k + 5]
            if math.dist((x, y), self.goal) <= tolerance_mm and speed < speed_tol:
                run.reached, run.time_s, run.path_mm = True, t, path
                break
        run.sides = frozenset(self.sides)
        return run


class RobotSummary:
    """The ``sim`` summary of each own robot that got a decision (:func:`summarize`, toward its
    last decision's target), built tick by tick: a replay of a long log does not keep its ticks.
    Only the ticks since a robot's target last changed are kept, as five numbers each."""

    def __init__(self, tolerance_mm: float = 20.0, speed_tol: float = 0.05) -> None:
        self.tolerance_mm = tolerance_mm
        self.speed_tol = speed_tol
        self.t0_ns: int | None = None
        self._robots: dict[int, _Robot] = {}

    def add(self, rec: TickRecord) -> None:
        if rec.world is None:
            return
        if self.t0_ns is None:
            self.t0_ns = rec.t_ns
        for d in rec.decisions:
            r = self._robots.setdefault(d.robot_id, _Robot(d.robot_id))
            goal = (d.target_x, d.target_y)
            if r.goal is None or math.dist(goal, r.goal) > 1.0:
                r.since = array("d")  # a new target: it has to be reached from here on
            r.goal = goal
            if d.side:
                r.sides.add(d.side)
            if math.isfinite(d.ttp_x):
                r.run.ttps += 1
        opponents = [(o.x, o.y) for o in rec.world.opponents]
        t_s = (rec.t_ns - self.t0_ns) / 1e9
        for robot in rec.world.own:
            r = self._robots.setdefault(robot.id, _Robot(robot.id))
            gaps = [math.hypot(x - robot.x, y - robot.y) for x, y in opponents]
            speed = math.hypot(robot.vx, robot.vy)
            r.step(t_s, robot.x, robot.y, speed, min(gaps, default=math.inf))

    def runs(self) -> list[RobotRun]:
        return [
            r.finish(self.tolerance_mm, self.speed_tol)
            for _rid, r in sorted(self._robots.items())
            if r.goal is not None and all(map(math.isfinite, r.goal))
        ]


def _summary(
    path: Path,
    league: bool,
    result: ReplayResult,
    packets: int,
    watch: Watch,
    report: Any,
    period_s: float,
) -> dict[str, Any]:
    runs = watch.robots.runs()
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
                "top_speed": round(run.max_speed, 3),
                "commanded_top_speed": round(watch.commanded_top.get(run.id, 0.0), 3),
                "commanded_moving_s": round(watch.commanded_moving.get(run.id, 0) * period_s, 3),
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
        older = s.get("settings_removed") or []
        if older:
            out.write(
                f"  note: the recording's config has {', '.join(older)}: removed since it was "
                "made, left out (a difference may be that)\n"
            )
        if not s["ticks"]:
            out.write("  nothing to replay: no tick record\n")
    for r in s["robots"]:
        if s["kind"] == "league_log":  # the log's robots moved by themselves: what we'd command
            out.write(
                f"robot {r['id']}: commanded up to {r['commanded_top_speed']:.2f} m/s, told to "
                f"move {r['commanded_moving_s']:.1f} s of {s['span_s']:.1f} s, last target "
                f"({r['target'][0]:.0f}, {r['target'][1]:.0f})\n"
            )
            continue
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
