"""``susano-ai bench all --json FILE``: the benchmarks of the tick's cost, one after the other, with
the machine's description, into one JSON file (and a table on stdout, the one in
docs/performance.md).

Run: ``bench tick`` (``--runs`` runs of ``--seconds``), ``bench latency`` idle and with one core
busy (``--load``), ``bench replay`` on a recording it makes. The machine: CPU model, cores, Python
version and implementation, whether the package's modules are compiled (any of them an extension
module, e.g. built by mypyc) or interpreted.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from ..commands import config_from_args
from ..logs import configure_logging
from . import latency, replay, tick
from .tick import compiled_modules


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="FILE", required=True, help="where to write the results")
    parser.add_argument("--seconds", type=float, default=5.0, help="length of each run (s)")
    parser.add_argument("--runs", type=int, default=3, help="runs of bench tick (median)")
    parser.add_argument("--goals", metavar="SOURCE", default=None, help="goals.source for all")
    parser.add_argument(
        "--replay-seconds", type=float, default=10.0, help="length of the recording replayed (s)"
    )


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "platform": platform.platform(),
        "compiled": compiled_modules(),  # [] when interpreted (tools/compile_core.py)
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def run(args: argparse.Namespace) -> int:
    if args.seconds <= 0 or args.runs < 1 or args.replay_seconds <= 0:
        print("susano-ai bench all: the lengths must be positive and --runs at least 1")
        return 2
    if args.goals is not None:
        args.overrides = [*args.overrides, f"goals.source={args.goals}"]
    cfg = config_from_args(args, default_profiles=("sim",))
    configure_logging("warning", cfg.log.format)  # the daemon's info lines would fill the screen
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    print(f"bench tick: {args.runs} runs of {args.seconds:g} s ...", file=sys.stderr)
    tick_args = argparse.Namespace(
        seconds=args.seconds,
        runs=args.runs,
        load=False,
        record=False,
        compare=False,
        profile=False,
        top=0,
    )
    results: dict[str, Any] = {"tick": tick.measure(cfg, tick_args, quiet=True)}
    for name, load in (("latency", False), ("latency_load", True)):
        print(f"bench latency{' --load' if load else ''}: {args.seconds:g} s ...", file=sys.stderr)
        results[name] = latency.measure(cfg, args.seconds, load)
    print("bench replay ...", file=sys.stderr)
    results["replay"] = replay.measure(cfg, None, args.replay_seconds, 3)
    report = {
        "command": f"susano-ai bench all --json {args.json} --seconds {args.seconds:g} "
        f"--runs {args.runs} --replay-seconds {args.replay_seconds:g}"
        + (f" --goals {args.goals}" if args.goals else ""),
        "started": started,
        "machine": machine(),
        "goals": cfg.goals.source,
        **results,
    }
    Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    print(table(report))
    return 0


def table(report: dict[str, Any]) -> str:
    """The results as the Markdown table of docs/performance.md."""
    m, t = report["machine"], report["tick"]
    lat, load, rep = report["latency"], report["latency_load"], report["replay"]
    st = t["stage_p50_us"]
    order = ("ingest", "predict", "play", "plan", "encode")  # the tick's order; others after
    stages = [k for k in order if k in st] + sorted(
        k for k in st if k not in order and k not in ("tick", "tick_cpu")
    )
    lo50, hi50 = t["p50_ms_range"]
    lo99, hi99 = t["p99_ms_range"]
    rows = [
        f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
        f"{_mode(m['compiled'])}; "
        f"goals: {report['goals']}; {report['started']}; load average "
        f"{_load(m['load_average'])} at the start",
        "",
        "| benchmark | result |",
        "|---|---|",
        f"| whole tick p50 / p99 / max (median of {len(t['runs'])} runs; range) | "
        f"{t['p50_ms']:.3f} ({lo50:.3f}-{hi50:.3f}) / {t['p99_ms']:.3f} ({lo99:.3f}-{hi99:.3f}) "
        f"/ {t['max_ms']:.2f} ms |",
        f"| whole tick CPU time p50 / p99 (the thread's; no waits for a CPU) | "
        f"{t['cpu_p50_ms']:.3f} / {t['cpu_p99_ms']:.3f} ms |",
        f"| stage p50: {' / '.join(stages)} | {' / '.join(f'{st[k]:.0f}' for k in stages)} us |",
    ]
    for name, r in (("idle", lat), ("one core busy", load)):
        rows += [
            f"| vision to radio p50 / p99, {name} | {r['vision_to_radio_p50_ms']:.2f} / "
            f"{r['vision_to_radio_p99_ms']:.2f} ms |",
            f"| tick lateness p50 / p99 / max, {name} | {r['lateness_p50_ms']:.3f} / "
            f"{r['lateness_p99_ms']:.3f} / {r['lateness_max_ms']:.2f} ms |",
            f"| daemon CPU, {name} | {r['cpu_percent']:.0f} % |",
        ]
    rows.append(
        f"| replay ({rep['ticks']} ticks, 11 v 11, 4 cameras) | {rep['ticks_per_s']:.0f} ticks/s, "
        f"{rep['x_realtime']:.1f} x real time ({rep['x_realtime_cpu']:.1f} x on CPU time) |"
    )
    return "\n".join(rows)


def _mode(compiled: list[str]) -> str:
    if not compiled:
        return "interpreted"
    return f"compiled ({len(compiled)} modules, mypyc: tools/compile_core.py)"


def _load(values: list[float] | None) -> str:
    return "n/a" if values is None else " / ".join(f"{v:.1f}" for v in values)
