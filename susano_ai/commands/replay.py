"""``susano-ai replay``: run the team AI again on a recording's raw inputs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..config import Config, ConfigError, with_overrides
from ..logfile import LogFileError
from ..recording.reader import RecordingError
from ..recording.writer import Recorder
from ..replay import (
    is_league_log,
    recorded_config,
    replay_league_log,
    replay_recording,
    settings_not_recorded,
)
from . import config_from_args, subparser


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
        "--config for the team and writes --out.\n\n"
        "examples:\n"
        "  susano-ai replay recordings/susano-20261213-101500.mcap\n"
        "  susano-ai replay recordings/X.mcap --set planner.e_cr=350 --out recordings/tuned.mcap\n"
        "  susano-ai replay match.log.gz --config my-match.toml --set team.color=yellow \\\n"
        "      --out recordings/match-replay.mcap",
    )
    p.add_argument("recording", type=Path, help="an MCAP recording or an SSL league log file")
    p.add_argument("--out", type=Path, help="write the replayed ticks to this new MCAP file")
    p.add_argument(
        "--check", action="store_true", help="exit 1 unless every tick replays identically"
    )
    p.set_defaults(func=_replay)


def _replay(args: argparse.Namespace) -> int:
    path: Path = args.recording
    if not path.is_file():
        print(f"susano-ai replay: {path}: no such file", file=sys.stderr)
        return 2
    try:
        league = is_league_log(path)
        cfg = _config(args, path, league)
    except (ConfigError, RecordingError, OSError) as exc:
        print(f"susano-ai replay: {exc}", file=sys.stderr)
        return 2
    recorder = None
    if args.out is not None:
        if args.out.exists():
            print(f"susano-ai replay: {args.out} exists; not overwriting it", file=sys.stderr)
            return 2
        recorder = Recorder(args.out, cfg.recording, config=cfg.to_dict(), block=True)
        recorder.start()
    try:
        if league:
            result, packets = replay_league_log(path, cfg, recorder)
            print(f"{path}: {packets} vision/referee packets, {result.ticks} ticks run")
        else:
            result = replay_recording(path, cfg, recorder)
            newer = [] if args.config else settings_not_recorded(path, cfg)
            print(
                f"{path}: {result.ticks} ticks replayed, {result.identical} identical to the "
                f"recording" + ("" if result.complete_file else " (the file was not finished)")
            )
            for line in result.differences:
                print(f"  differs: {line}")
            if newer:
                print(
                    f"  note: the recording's config has no {', '.join(newer)}: added since it "
                    "was made, replayed at today's defaults (a difference may be that)"
                )
    except (RecordingError, LogFileError) as exc:
        print(f"susano-ai replay: {exc}", file=sys.stderr)
        return 2
    finally:
        if recorder is not None:
            recorder.close()
            print(f"wrote {args.out}")
    if result.source_error:
        print(f"  note: reading stopped early: {result.source_error}")
    if args.check and not result.all_identical:
        return 1
    return 0


def _config(args: argparse.Namespace, path: Path, league: bool) -> Config:
    if league:
        if not args.config:
            raise ConfigError("a league log carries no config: give --config (and the team)")
        return config_from_args(args)
    if args.config:
        return config_from_args(args)
    return with_overrides(recorded_config(path), list(args.overrides))
