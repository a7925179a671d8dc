"""``susano-ai bench tick``: tick lateness and per-stage cost of the real tick loop.

The real scheduler and the real tick core run on the real clock with a full field (11 own robots
planned among 11 opponents, four cameras at 60 Hz, packets built ahead of time so building them is
not counted) and, with ``--record``, the real MCAP recorder writing to a temporary file.
``--load`` keeps the other core busy with a spinning process; ``--compare`` also runs a plain
``asyncio.sleep`` waiter (no spin) to show what spinning buys. Reported per run and as the median
over runs: lateness p50 / p99 / max, late ticks, each stage's p50 / p99, and CPU use.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import multiprocessing
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from ..clock import MonotonicClock
from ..commands import config_from_args
from ..config import Config
from ..recording.records import LinkStatus
from ..recording.writer import NullRecorder, Recorder, TickRecorder
from ..service.app import SWITCH_INTERVAL_S
from ..service.goals import ControlCommand
from ..service.scheduler import SpinWaiter, TickScheduler, TickTiming
from ..service.tick import TickCore, TickInputs, record_inputs
from ..stats import median, percentile
from ..vision.publisher import FrameBuilder, Scene

NO_LINK = LinkStatus("none", "disabled", {})


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=5.0, help="length of one run (s)")
    parser.add_argument("--runs", type=int, default=3, help="runs per waiter (median reported)")
    parser.add_argument("--load", action="store_true", help="keep the other core busy")
    parser.add_argument("--record", action="store_true", help="write an MCAP file while ticking")
    parser.add_argument(
        "--compare", action="store_true", help="also run plain asyncio.sleep (no spin)"
    )
    parser.add_argument("--json", action="store_true", help="one JSON line per run + summary")


def _spin_forever() -> None:  # the --load process
    while True:
        pass


def _scene(t: float) -> Scene:
    blue = tuple(
        (i, -4500.0 + 800.0 * i + 300.0 * math.sin(t + i), -2000.0 + 400.0 * i, 0.3 * i)
        for i in range(11)
    )
    yellow = tuple(
        (i, 4000.0 - 700.0 * i, 2500.0 - 500.0 * i + 300.0 * math.cos(t + i), math.pi)
        for i in range(11)
    )
    return Scene(blue=blue, yellow=yellow, ball=(500.0 * math.sin(t), 0.0))


def _packets(seconds: float, field: Any) -> list[tuple[int, list[bytes]]]:
    """Camera packets at 60 Hz for the whole run, relative time in ns."""
    builder = FrameBuilder(field, seed=1)
    out = []
    n = int(seconds * 60) + 120
    for k in range(n):
        t = round(k * 1e9 / 60)
        out.append((t, builder.build(t, _scene(t / 1e9))))
    return out


async def _one_run(
    cfg: Config, seconds: float, spin_us: float, record: bool, tmp: Path
) -> dict[str, Any]:
    sys.setswitchinterval(SWITCH_INTERVAL_S)  # as the daemon does (service/app.py)
    core = TickCore(cfg, perf_ns=time.perf_counter_ns)
    clock = MonotonicClock()
    waiter = SpinWaiter(round(spin_us * 1e3))
    sched = TickScheduler(round(cfg.tick.period_ms * 1e6), clock, waiter)
    packets = _packets(seconds, cfg.geometry)
    recorder: TickRecorder = (
        Recorder(tmp / f"bench-{time.monotonic_ns()}.mcap", cfg.recording, config=cfg.to_dict())
        if record
        else NullRecorder()
    )
    recorder.start()
    stages: dict[str, list[int]] = defaultdict(list)
    planned_counts: list[tuple[int, ...]] = []
    t_start = clock.now_ns() + 20_000_000
    warm_ns = t_start + 1_000_000_000  # the first second warms caches up and is not counted
    end = warm_ns + round(seconds * 1e9)
    lat: list[int] = []
    mark = [0.0, 0.0, 0.0]  # process time, wall time and spin total when counting starts
    cursor = 0
    goals = [
        ControlCommand("goto", robot=i, x=3000.0 - 500.0 * i, y=-3000.0 + 500.0 * i)
        for i in range(11)
    ]

    async def on_tick(timing: TickTiming) -> bool:
        nonlocal cursor, goals
        now = timing.start_ns
        t0 = time.perf_counter_ns()
        due: list[tuple[int, bytes]] = []
        while cursor < len(packets) and t_start + packets[cursor][0] <= now:
            due += [(t_start + packets[cursor][0], p) for p in packets[cursor][1]]
            cursor += 1
        inputs = TickInputs(vision=due, control=goals)
        goals = []
        out = core.step(timing.index, now, inputs)
        record_inputs(recorder, inputs, now)
        recorder.record_tick(out.record(timing.deadline_ns, timing.lateness_ns, NO_LINK))
        planned_counts.append(tuple(d.robot_id for d in out.decisions))
        if now >= warm_ns:
            if not lat:
                mark[:] = [time.process_time(), time.monotonic(), float(waiter.spin_ns_total)]
            lat.append(timing.lateness_ns)
            for k, v in out.stage_ns.items():
                stages[k].append(v)
            stages["tick"].append(time.perf_counter_ns() - t0)
        return now < end

    await sched.run(on_tick, start_ns=t_start)
    cpu, wall = time.process_time() - mark[0], time.monotonic() - mark[1]
    await asyncio.to_thread(recorder.close)
    return {
        "waiter": "adaptive spin" if spin_us > 0 else "asyncio.sleep",
        "ticks": len(lat),
        "lateness_us": {
            "p50": percentile(lat, 50) / 1e3,
            "p99": percentile(lat, 99) / 1e3,
            "max": max(lat) / 1e3,
        },
        "late": sched.stats.late,
        "missed": sched.stats.missed,
        "stages_us": {
            k: {"p50": percentile(v, 50) / 1e3, "p99": percentile(v, 99) / 1e3}
            for k, v in sorted(stages.items())
        },
        "cpu_percent": 100.0 * cpu / wall,
        "spin_percent": 100.0 * (waiter.spin_ns_total - mark[2]) / 1e9 / wall,
        "margin_us": waiter.margin_ns / 1e3,
        "robots_planned": max((len(d) for d in planned_counts), default=0),
    }


def run(args: argparse.Namespace) -> int:
    if args.seconds <= 0 or args.runs < 1:
        print("susano-ai bench tick: --seconds must be positive and --runs at least 1")
        return 2
    cfg = config_from_args(args, default_profiles=("config/sim.toml",))
    waiters = [cfg.tick.spin_us] + ([0.0] if args.compare else [])
    load = None
    if args.load:
        load = multiprocessing.get_context("spawn").Process(target=_spin_forever, daemon=True)
        load.start()
    results: dict[float, list[dict[str, Any]]] = {w: [] for w in waiters}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for spin in waiters:
                for _ in range(args.runs):
                    res = asyncio.run(_one_run(cfg, args.seconds, spin, args.record, Path(tmp)))
                    res["load"] = bool(args.load)
                    res["record"] = bool(args.record)
                    results[spin].append(res)
                    if args.json:
                        print(json.dumps(res))
                    else:
                        _print_run(res)
    finally:
        if load is not None:
            load.terminate()
            load.join()
    summary = {
        results[w][0]["waiter"]: {
            "lateness_p50_us": median([r["lateness_us"]["p50"] for r in results[w]]),
            "lateness_p99_us": median([r["lateness_us"]["p99"] for r in results[w]]),
            "lateness_max_us": max(r["lateness_us"]["max"] for r in results[w]),
            "tick_p99_us": median([r["stages_us"]["tick"]["p99"] for r in results[w]]),
            "cpu_percent": median([r["cpu_percent"] for r in results[w]]),
        }
        for w in waiters
    }
    if args.json:
        print(json.dumps({"summary": summary}))
    else:
        print(f"\nmedian over runs (load: {bool(args.load)}, record: {bool(args.record)}):")
        for name, s in summary.items():
            print(
                f"  {name:>14}: lateness p50 {s['lateness_p50_us']:7.1f} us  "
                f"p99 {s['lateness_p99_us']:7.1f} us  max {s['lateness_max_us']:7.1f} us  "
                f"tick p99 {s['tick_p99_us']:7.1f} us  cpu {s['cpu_percent']:5.1f} %"
            )
    return 0


def _print_run(res: dict[str, Any]) -> None:
    lat = res["lateness_us"]
    stages = "  ".join(f"{k} {v['p50']:.0f}/{v['p99']:.0f}" for k, v in res["stages_us"].items())
    print(
        f"{res['waiter']:>14}: {res['ticks']} ticks, lateness p50 {lat['p50']:.1f} "
        f"p99 {lat['p99']:.1f} max {lat['max']:.1f} us, late {res['late']}, "
        f"missed {res['missed']}, cpu {res['cpu_percent']:.1f} % "
        f"(spinning {res['spin_percent']:.1f} %, margin {res['margin_us']:.0f} us)\n"
        f"{'':>16}stage p50/p99 us: {stages}"
    )
