"""Subcommands of the ``susano-ai`` command line, and what they share."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..config import REPO_ROOT, Config, ConfigError, load_config


def add_config_args(parser: argparse.ArgumentParser) -> None:
    """The options every subcommand takes."""
    group = parser.add_argument_group("configuration")
    group.add_argument(
        "--config",
        metavar="PATH",
        action="append",
        default=[],
        help="a TOML profile (repeatable; later files override earlier ones), e.g. config/sim.toml",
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

    Without ``--config``, ``default_profiles`` are used (relative paths that do not exist from the
    current folder are looked up in the repository, so ``config/sim.toml`` works from anywhere).
    """
    paths = list(args.config) or [_resolve(p) for p in default_profiles]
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


def _resolve(path: str) -> str:
    p = Path(path)
    if p.is_absolute() or p.exists():
        return path
    return str(REPO_ROOT / p)
