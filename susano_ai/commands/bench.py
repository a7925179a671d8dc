"""``susano-ai bench NAME``: the benchmarks, one module each under ``susano_ai.bench``.

Each benchmark module exposes ``add_arguments(parser)`` and ``run(args) -> int``. Modules are
imported when the parser is built; one that is missing or broken still gets a parser, whose run
explains the problem, so ``--help`` and the other benchmarks keep working.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Any

from . import add_config_args

# NAME -> (module, one-line help)
BENCHMARKS: dict[str, tuple[str, str]] = {
    "planner": (
        "susano_ai.bench.planner",
        "closed-loop planner scenarios: time against the physical bound, clearance, compute time",
    ),
    "vision": ("susano_ai.bench.vision", "SSL-Vision decode and tracking throughput"),
    "radio": ("susano_ai.bench.radio", "radio payload and frame encoding, link latency"),
    "recording": ("susano_ai.bench.recording", "tick record conversion and MCAP writing"),
    "tick": ("susano_ai.bench.tick", "the whole tick, inputs to radio frames"),
    "sim": ("susano_ai.bench.sim", "embedded simulator real-time factor with 11 + 11 robots"),
    "soak": ("susano_ai.bench.soak", "simulator + daemon for a long run: memory, ticks, losses"),
    "match": ("susano_ai.bench.match", "whole simulated matches in stepped time: score, fouls"),
    "latency": (
        "susano_ai.bench.latency",
        "the daemon with loopback vision and an emulated XBee: vision-to-radio latency, lateness",
    ),
    "replay": ("susano_ai.bench.replay", "replay speed: ticks per second, times real time"),
    "all": ("susano_ai.bench.all", "every benchmark and the machine's description, one JSON file"),
}


def register(sub: Any) -> None:
    parser: argparse.ArgumentParser = sub.add_parser(
        "bench",
        help="run a benchmark (planner, vision, radio, ...)",
        description="Benchmarks, reported as medians and percentiles. `susano-ai bench NAME -h` "
        "lists a benchmark's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    names = parser.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name, (module_name, help_text) in BENCHMARKS.items():
        child: argparse.ArgumentParser = names.add_parser(
            name, help=help_text, description=help_text
        )
        add_config_args(child)
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:  # a missing or broken module must not break the others
            child.set_defaults(func=_missing(name, module_name, exc))
            continue
        module.add_arguments(child)
        child.set_defaults(func=module.run)


def _missing(name: str, module_name: str, exc: Exception) -> Any:
    def run(args: argparse.Namespace) -> int:
        print(
            f"susano-ai bench {name}: not available ({module_name} cannot be imported: {exc})",
            file=sys.stderr,
        )
        return 2

    return run
