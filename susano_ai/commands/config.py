"""``susano-ai config``: the effective configuration, or the reference of every key."""

from __future__ import annotations

import argparse
from typing import Any

from ..configdoc import render_doc, to_toml
from . import config_from_args, subparser


def register(sub: Any) -> None:
    p = subparser(
        sub,
        "config",
        "print the effective configuration (or, with --doc, the reference of every key)",
        "Load the profiles and overrides as any command would, check them, and print the\n"
        "result as TOML. With --doc, print the Markdown reference of every key instead\n"
        "(docs/configuration.md is this output).\n\n"
        "examples:\n"
        "  susano-ai config --config sim --set vision.port=10020\n"
        "  susano-ai config --doc > docs/configuration.md",
    )
    p.add_argument("--doc", action="store_true", help="print the reference of every key")
    p.set_defaults(func=_config)


def _config(args: argparse.Namespace) -> int:
    if args.doc:
        print(render_doc(), end="")
        return 0
    cfg = config_from_args(args, default_profiles=("sim",))
    print(to_toml(cfg), end="")
    return 0
