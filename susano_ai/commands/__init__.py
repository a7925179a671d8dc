"""Subcommands of the ``susano-ai`` command line, and what they share."""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import sys
from typing import Any

from ..config import Config, ConfigError, load_config, profile_names


def add_config_args(parser: argparse.ArgumentParser) -> None:
    """The options every subcommand takes."""
    group = parser.add_argument_group("configuration")
    shipped = ", ".join(name for name in profile_names() if name != "default")
    group.add_argument(
        "--config",
        metavar="NAME|PATH",
        action="append",
        default=[],
        help=f"a shipped profile by name ({shipped}) or a TOML file (repeatable; later ones "
        "override earlier ones), e.g. --config sim",
    )
    group.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        dest="overrides",
        help="override one setting, applied after every file, e.g. --set vision.port=10020",
    )


def config_from_args(args: argparse.Namespace, default_profiles: tuple[str, ...] = ()) -> Config:
    """Load the configuration named on the command line; on a problem print one line, exit 2.

    Without ``--config``, ``default_profiles`` are used. Each is a shipped profile by name
    (found in the installed package, from any folder) or a path relative to the current folder.
    """
    paths = list(args.config) or list(default_profiles)
    try:
        return load_config(paths, args.overrides)
    except ConfigError as exc:
        print(f"susano-ai: config error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def subparser(sub: Any, name: str, help_text: str, description: str) -> argparse.ArgumentParser:
    parser: argparse.ArgumentParser = sub.add_parser(
        name,
        help=help_text,
        description=description,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_config_args(parser)
    return parser


# Set by ./dev for the commands it runs: hints then name the command as the user typed it.
DEV_ENV = "SUSANO_AI_DEV"


def invocation(command: str) -> str:
    """How the user runs ``command``: ``./dev run COMMAND`` under the dev script (which sets
    ``SUSANO_AI_DEV``), ``susano-ai COMMAND`` when that is the program on PATH, else the program
    as it was started (``.venv/bin/susano-ai``, ``python -m susano_ai``)."""
    prefix = os.environ.get(DEV_ENV) or _program()
    return f"{prefix} {command}"


def _program() -> str:
    argv0 = sys.argv[0] if sys.argv else ""
    if os.path.basename(argv0) == "__main__.py":  # python -m susano_ai
        return f"{shlex.quote(sys.executable)} -m susano_ai"
    on_path = shutil.which("susano-ai")
    if not argv0 or (on_path is not None and _same_file(on_path, argv0)):
        return "susano-ai"
    return shlex.quote(argv0)


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False
