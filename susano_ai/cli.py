"""The ``susano-ai`` command line: one subcommand per module in ``susano_ai.commands``.

Each command module defines ``register(subparsers)``, which adds its parser and sets
``func(args) -> int`` as the parser default. Every subcommand accepts ``--config`` and ``--set``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from . import __version__

# Command modules, in the order --help lists them.
COMMAND_MODULES = (
    "sim",
    "run",
    "live",
    "world",
    "simulator",
    "replay",
    "inspect",
    "plot",
    "bench",
    "config",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="susano-ai",
        description=(
            "Real-time team AI for the RoboCup Small Size League (after the MCT Susano Logics "
            "2019 TDP). Every subcommand takes --config PATH (repeatable) and --set KEY=VALUE."
        ),
    )
    parser.add_argument("--version", action="version", version=f"susano-ai {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"susano_ai.commands.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `susano-ai world --json | head`
        sys.stderr.close()
        return 0
    return code


if __name__ == "__main__":
    sys.exit(main())
