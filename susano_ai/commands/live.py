"""``susano-ai goto``, ``halt`` and ``resume``: live commands to a running daemon.

They talk to the daemon's control socket (a Unix socket, owner-only; see ``control.socket``), and
only to one that is the user's, in a directory no other user can write
(:func:`~susano_ai.service.control.check_socket`): anything else is refused, exit status 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from ..service.control import default_socket_path, send_control
from . import config_from_args, subparser


def register(sub: Any) -> None:
    p = subparser(
        sub,
        "goto",
        "send one robot to a position (running daemon)",
        "Send robot ROBOT to (X, Y) in the own frame (mm; our goal at negative x), with an\n"
        "optional final heading THETA (rad). The goal holds until another goto, `release`, or\n"
        "halt. --kick / --chip arm the kicker (m/s) and --dribbler runs the dribbler (0..1) on\n"
        "the way: the robot kicks when the ball touches its mouth (where the rules allow it).\n\n"
        "examples:\n"
        "  susano-ai goto 3 -1500 200 --config sim\n"
        "  susano-ai goto 1 200 0 0 --kick 3 --config sim",
    )
    p.add_argument("robot", type=int, help="robot id, 0-15")
    p.add_argument("x", type=float, help="target x, mm (own frame)")
    p.add_argument("y", type=float, help="target y, mm (own frame)")
    p.add_argument("theta", type=float, nargs="?", help="final heading, rad (optional)")
    p.add_argument("--kick", type=float, metavar="M/S", help="arm a straight kick, 0-10 m/s")
    p.add_argument("--chip", type=float, metavar="M/S", help="arm a chip kick, 0-10 m/s")
    p.add_argument("--dribbler", type=float, metavar="LEVEL", help="run the dribbler, 0-1")
    p.set_defaults(func=_goto)
    p = subparser(
        sub,
        "release",
        "drop one robot's live goal (running daemon)",
        "Drop the goal a goto gave ROBOT: it goes back to its formation spot or scenario target.",
    )
    p.add_argument("robot", type=int, help="robot id, 0-15")
    p.set_defaults(func=_release)
    for verb, help_text, description in _PLAIN:
        p = subparser(sub, verb, help_text, description)
        p.set_defaults(func=lambda args, verb=verb: _send(args, {"cmd": verb}))


# Commands without arguments: (verb, one-line help, description).
_PLAIN = (
    (
        "halt",
        "stop every robot now (running daemon)",
        "Command every robot of a running daemon to stop, until `susano-ai resume` (a goto sent\n"
        "meanwhile is kept for when it resumes).",
    ),
    (
        "resume",
        "lift a halt (running daemon)",
        "Let a halted daemon's robots go back to their goals.",
    ),
    (
        "status",
        "print a running daemon's status as JSON",
        "Ask a running daemon for its status (ticks, lateness, safety state, robots, edges).",
    ),
)


def _goto(args: argparse.Namespace) -> int:
    if not 0 <= args.robot <= 15:
        print("susano-ai goto: ROBOT must be an id from 0 to 15", file=sys.stderr)
        return 2
    values = [args.x, args.y] + ([args.theta] if args.theta is not None else [])
    if not all(math.isfinite(v) for v in values):
        print("susano-ai goto: X, Y and THETA must be finite numbers", file=sys.stderr)
        return 2
    req: dict[str, Any] = {"cmd": "goto", "robot": args.robot, "x": args.x, "y": args.y}
    if args.theta is not None:
        req["theta"] = args.theta
    for name, top in (("kick", 10.0), ("chip", 10.0), ("dribbler", 1.0)):
        value = getattr(args, name)
        if value is None:
            continue
        if not (math.isfinite(value) and 0.0 <= value <= top):
            print(f"susano-ai goto: --{name} must be from 0 to {top:g}", file=sys.stderr)
            return 2
        req[name] = value
    return _send(args, req)


def _release(args: argparse.Namespace) -> int:
    if not 0 <= args.robot <= 15:
        print("susano-ai release: ROBOT must be an id from 0 to 15", file=sys.stderr)
        return 2
    return _send(args, {"cmd": "release", "robot": args.robot})


def _send(args: argparse.Namespace, request: dict[str, Any]) -> int:
    cfg = config_from_args(args, default_profiles=("sim",))
    path = default_socket_path(cfg.control.socket)
    try:
        answer = send_control(path, request)
    except (ConnectionError, OSError) as exc:
        print(f"susano-ai {args.command}: {exc}", file=sys.stderr)
        return 1
    if not answer.get("ok"):
        print(f"susano-ai {args.command}: refused: {answer.get('error')}", file=sys.stderr)
        return 1
    if "status" in answer:
        print(json.dumps(answer["status"], indent=2))
    return 0
