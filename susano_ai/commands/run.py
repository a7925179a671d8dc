"""``susano-ai run``: the long-running match daemon."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..service.app import run_daemon
from . import config_from_args, subparser


def register(sub: Any) -> None:
    p = subparser(
        sub,
        "run",
        "run the match daemon (vision in, radio out, every tick recorded)",
        "Run the team AI: join SSL-Vision (and the game controller), plan every own robot each\n"
        "tick (16 ms by default), send one radio frame per tick, record every tick to MCAP under\n"
        "recording.dir. Stop with Ctrl-C or SIGTERM: robots get stop frames, the recording is\n"
        "finished, exit 0. Live commands: susano-ai goto / halt / resume / status.\n\n"
        "examples:\n"
        "  susano-ai run --config my-match.toml --set team.color=yellow\n"
        "  susano-ai run --config sim        (with `susano-ai simulator` running)",
    )
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--label", default="", help="added to the recording's file name")
    p.add_argument(
        "--scenario",
        metavar="NAME|PATH",
        help="take the robots' targets from a scenario (a shipped one by name, or a file)",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    if not args.config:
        print(
            "susano-ai run: say which profile to run with: --config match (or your copy of it)\n"
            "  at a match, --config sim against the embedded simulator",
            file=sys.stderr,
        )
        return 2
    if args.duration is not None and not args.duration > 0:
        print("susano-ai run: --duration must be a positive number of seconds", file=sys.stderr)
        return 2
    cfg = config_from_args(args)
    return run_daemon(cfg, duration_s=args.duration, label=args.label, scenario=args.scenario)
