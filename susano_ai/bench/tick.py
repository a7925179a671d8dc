"""``susano-ai bench tick``: tick lateness and per-stage cost of the real tick loop.

The real scheduler and the real tick core run on the real clock with a full field (11 own robots
planned among 11 opponents, four cameras at 60 Hz, packets built ahead of time so building them is
not counted) and, with ``--record``, the real MCAP recorder writing to a temporary file.
``--load`` keeps the other core busy with a spinning process; ``--compare`` also runs a plain
``asyncio.sleep`` waiter (no spin) to show what spinning buys. Reported per run and as the median
over runs: lateness p50 / p99 / max, late ticks, each stage's p50 / p99, and CPU use.

``--goals SOURCE`` picks the goal source (``goals.source``, default the config's): with "play" the
game layer chooses every robot's goal; with any other source the bench sends each robot a live
goto, so that all 11 are planned. ``--profile`` adds one more run with cProfile switched on around
each tick only (not the waiting) and prints the functions with the most own time; its timings are
not mixed with the measured runs. ``--json`` prints one object: ``ticks``, ``p50_ms``, ``p99_ms``,
``max_ms`` of the whole tick (median over runs of each run's percentile; max over runs),
``cpu_p50_ms`` / ``cpu_p99_ms`` (the tick's thread CPU time: on a shared machine the wall time
also holds the waits for a CPU), ``stage_p50_us``, each run and the summary.

Stalls (ticks over 1 ms late) are set against what the program cannot control: first a bare
clock-reading loop measures the machine's own gaps (the floor), then each stall is checked
against the run-queue wait and host steal Linux reports for it, and the garbage collector's
passes (run between ticks, :mod:`susano_ai.service.gcpace`) are counted and timed.
"""

from __future__ import annotations

import argparse
import asyncio
import cProfile
import importlib.machinery
import json
import math
import multiprocessing
import os
import pstats
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import susano_ai

from ..clock import MonotonicClock
from ..commands import config_from_args
from ..config import Config
from ..datagram import Datagram
from ..recording.writer import NullRecorder, Recorder, TickRecorder
from ..service.app import SWITCH_INTERVAL_S
from ..service.gcpace import GcPacer
from ..service.scheduler import SpinWaiter, TickScheduler, TickTiming
from ..stats import median, percentile
from ..tick.core import TickCore, TickInputs, run_tick
from ..tick.goals import ControlCommand
from ..tick.record import LinkStatus
from ..units import ms_to_ns, s_to_ns, us_to_ns
from ..vision.camera import FrameBuilder, Scene

NO_LINK = LinkStatus("none", "disabled", {})


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=5.0, help="length of one run (s)")
    parser.add_argument("--runs", type=int, default=3, help="runs per waiter (median reported)")
    parser.add_argument("--load", action="store_true", help="keep the other core busy")
    parser.add_argument("--record", action="store_true", help="write an MCAP file while ticking")
    parser.add_argument(
        "--compare", action="store_true", help="also run plain asyncio.sleep (no spin)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--goals",
        metavar="SOURCE",
        default=None,
        help="goals.source for the run (default: the config's); play: the game layer's goals",
    )
    parser.add_argument(
        "--profile",
        action="store_true",
        help="one more run under cProfile: the functions with the most own time",
    )
    parser.add_argument("--top", type=int, default=25, help="functions listed by --profile")


STALL_NS = 1_000_000  # a tick this late counts as a stall and gets explained, or not


class _OsWaits:
    """What Linux says this process lost, in ns: time runnable but waiting for a CPU of the
    guest (``/proc/self/schedstat``, the loop's thread) and time the host took from the whole
    virtual machine (steal, ``/proc/stat``, all CPUs, in 10 ms steps). No waiter can hide
    either, so each stall is set against them. ``sample()`` is None where they are not told."""

    def __init__(self) -> None:
        self._tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        try:
            self._sched = open("/proc/self/schedstat", "rb")  # noqa: SIM115 - kept open, seeked
            self._stat = open("/proc/stat", "rb")  # noqa: SIM115
        except OSError:
            self._sched = self._stat = None  # type: ignore[assignment]

    def sample(self) -> tuple[int, int] | None:
        if self._sched is None:
            return None
        try:
            self._sched.seek(0)
            self._stat.seek(0)
            runqueue = int(self._sched.read().split()[1])
            steal = int(self._stat.readline().split()[8]) * 1_000_000_000 // self._tick
        except (OSError, ValueError, IndexError):
            return None
        return runqueue, steal

    def close(self) -> None:
        for f in (self._sched, self._stat):
            if f is not None:
                f.close()


def _machine_gaps(seconds: float) -> dict[str, float]:
    """The machine's own floor: a bare loop reading the clock, with no Python work to speak of,
    no allocation and no waiting. Every gap in it is time the OS or the host took; a tick loop
    cannot be steadier than this."""
    gaps: list[int] = []
    now = time.monotonic_ns
    prev = now()
    end = prev + s_to_ns(seconds)
    while prev < end:
        t = now()
        if t - prev > STALL_NS // 2:
            gaps.append(t - prev)
        prev = t
    return {
        "seconds": seconds,
        "gaps_over_1ms": sum(1 for g in gaps if g > STALL_NS),
        "max_gap_us": max(gaps, default=0) / 1e3,
    }


def compiled_modules() -> list[str]:
    """The package's modules that are extension modules (compiled, e.g. by mypyc into the copy
    of the package that ``tools/compile_core.py`` builds), by dotted name; [] when interpreted."""
    root = Path(susano_ai.__file__).parent
    suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
    return sorted(
        ".".join(("susano_ai", *p.relative_to(root).with_suffix("").parts)).split(".cpython")[0]
        for p in root.rglob("*")
        if p.name.endswith(suffixes)
    )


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


def live_gotos(cfg: Config) -> list[ControlCommand]:
    """The bench's goals: a live goto for each of the 11 robots, unless the game layer (goals
    source "play") chooses them."""
    if cfg.goals.source == "play":
        return []
    return [
        ControlCommand("goto", robot=i, x=3000.0 - 500.0 * i, y=-3000.0 + 500.0 * i)
        for i in range(11)
    ]


async def _one_run(
    cfg: Config,
    seconds: float,
    spin_us: float,
    record: bool,
    tmp: Path,
    profiler: cProfile.Profile | None = None,
) -> dict[str, Any]:
    sys.setswitchinterval(SWITCH_INTERVAL_S)  # as the daemon does (service/app.py)
    core = TickCore(cfg, perf_ns=time.perf_counter_ns)
    clock = MonotonicClock()
    waiter = SpinWaiter(us_to_ns(spin_us))
    pacer = GcPacer(cfg.tick.gc_between_ticks)
    sched = TickScheduler(ms_to_ns(cfg.tick.period_ms), clock, waiter, between_ticks=pacer.collect)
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
    end = warm_ns + s_to_ns(seconds)
    lat: list[int] = []
    mark = [0.0, 0.0, 0.0]  # process time, wall time and spin total when counting starts
    probe = _OsWaits()
    last: list[tuple[int, int] | None] = [probe.sample()]
    lost = {"runqueue_ns": 0, "steal_ns": 0, "explained": 0}
    cursor = 0
    goals = live_gotos(cfg)

    async def on_tick(timing: TickTiming) -> bool:
        nonlocal cursor, goals
        now = timing.start_ns
        t0 = time.perf_counter_ns()
        c0 = time.thread_time_ns()
        sample = probe.sample()
        if sample is not None and last[0] is not None and now >= warm_ns:
            runqueue, steal = (a - b for a, b in zip(sample, last[0], strict=True))
            lost["runqueue_ns"] += runqueue
            lost["steal_ns"] += steal
            if timing.lateness_ns > STALL_NS:
                lost["explained"] += 2 * (runqueue + steal) >= timing.lateness_ns
        last[0] = sample
        due: list[Datagram] = []
        while cursor < len(packets) and t_start + packets[cursor][0] <= now:
            due += [Datagram(t_start + packets[cursor][0], p, "") for p in packets[cursor][1]]
            cursor += 1
        inputs = TickInputs(vision=due, control=goals)
        goals = []
        if profiler is not None and now >= warm_ns:
            profiler.enable()
        out, _ = run_tick(
            core,
            timing.index,
            now,
            inputs,
            scheduled_ns=timing.deadline_ns,
            lateness_ns=timing.lateness_ns,
            send=lambda _out: NO_LINK,
            sink=recorder,
        )
        if profiler is not None:
            profiler.disable()
        planned_counts.append(tuple(d.robot_id for d in out.decisions))
        if now >= warm_ns:
            if not lat:
                mark[:] = [time.process_time(), time.monotonic(), float(waiter.spin_ns_total)]
            lat.append(timing.lateness_ns)
            for k, v in out.stage_ns.items():
                stages[k].append(v)
            stages["tick"].append(time.perf_counter_ns() - t0)
            stages["tick_cpu"].append(time.thread_time_ns() - c0)
        return now < end

    with pacer:
        await sched.run(on_tick, start_ns=t_start)
    cpu, wall = time.process_time() - mark[0], time.monotonic() - mark[1]
    os_told = last[0] is not None
    probe.close()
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
            k: {
                "p50": percentile(v, 50) / 1e3,
                "p99": percentile(v, 99) / 1e3,
                "max": max(v, default=0) / 1e3,
            }
            for k, v in sorted(stages.items())
        },
        "cpu_percent": 100.0 * cpu / wall,
        "spin_percent": 100.0 * (waiter.spin_ns_total - mark[2]) / 1e9 / wall,
        "margin_us": waiter.margin_ns / 1e3,
        "stalls_over_1ms": sum(1 for x in lat if x > STALL_NS),
        "gc_between_ticks": (
            {
                "collections": list(pacer.stats.collections),
                "pause_max_us": pacer.stats.pause_ns_max / 1e3,
            }
            if pacer.enabled
            else None
        ),
        "os_waits": (
            {
                "runqueue_ms": lost["runqueue_ns"] / 1e6,
                "steal_ms": lost["steal_ns"] / 1e6,
                "stalls_explained": lost["explained"],
            }
            if os_told
            else None
        ),
        "robots_planned": max((len(d) for d in planned_counts), default=0),
    }


def run(args: argparse.Namespace) -> int:
    if args.seconds <= 0 or args.runs < 1:
        print("susano-ai bench tick: --seconds must be positive and --runs at least 1")
        return 2
    if args.goals is not None:
        args.overrides = [*args.overrides, f"goals.source={args.goals}"]
    cfg = config_from_args(args, default_profiles=("sim",))
    report = measure(cfg, args, quiet=args.json)
    if args.json:
        print(json.dumps(report))
    return 0


def measure(cfg: Config, args: argparse.Namespace, *, quiet: bool = False) -> dict[str, Any]:
    """The runs ``args`` asks for (``seconds``, ``runs``, ``load``, ``record``, ``compare``,
    ``profile``, ``top``), printed as they go unless ``quiet``; returns the one JSON object."""
    say = (lambda _text: None) if quiet else print
    waiters = [cfg.tick.spin_us] + ([0.0] if args.compare else [])
    load = None
    if args.load:
        load = multiprocessing.get_context("spawn").Process(target=_spin_forever, daemon=True)
        load.start()
    results: dict[float, list[dict[str, Any]]] = {w: [] for w in waiters}
    profile: list[dict[str, Any]] = []
    try:
        floor = _machine_gaps(min(args.seconds, 5.0))
        compiled = compiled_modules()
        say(
            f"goals: {cfg.goals.source}; "
            + (f"compiled: {len(compiled)} modules (mypyc)" if compiled else "interpreted")
            + "\n"
            f"machine floor: a bare clock-reading loop for {floor['seconds']:.0f} s saw "
            f"{floor['gaps_over_1ms']} gaps over 1 ms, the longest {floor['max_gap_us']:.0f} us"
        )
        with tempfile.TemporaryDirectory() as tmp:
            for spin in waiters:
                for _ in range(args.runs):
                    res = asyncio.run(_one_run(cfg, args.seconds, spin, args.record, Path(tmp)))
                    res["load"] = bool(args.load)
                    res["record"] = bool(args.record)
                    results[spin].append(res)
                    if not quiet:
                        _print_run(res)
            if getattr(args, "profile", False):
                profiler = cProfile.Profile()
                spin = waiters[0]
                res = asyncio.run(
                    _one_run(cfg, args.seconds, spin, args.record, Path(tmp), profiler)
                )
                profile = top_functions(profiler, args.top, res["ticks"])
                if not quiet:
                    _print_profile(profile, res["ticks"])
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
            "stalls_over_1ms": sum(r["stalls_over_1ms"] for r in results[w]),
            "stalls_explained": _explained(results[w]),
        }
        for w in waiters
    }
    main = results[waiters[0]]
    tick = [r["stages_us"]["tick"] for r in main]
    stage_names = sorted({k for r in main for k in r["stages_us"]})
    report = {
        "goals": cfg.goals.source,
        "compiled": compiled_modules(),
        "ticks": sum(r["ticks"] for r in main),
        "p50_ms": median([t["p50"] for t in tick]) / 1e3,
        "p99_ms": median([t["p99"] for t in tick]) / 1e3,
        "max_ms": max(t["max"] for t in tick) / 1e3,
        "cpu_p50_ms": median([r["stages_us"]["tick_cpu"]["p50"] for r in main]) / 1e3,
        "cpu_p99_ms": median([r["stages_us"]["tick_cpu"]["p99"] for r in main]) / 1e3,
        "p50_ms_range": [min(t["p50"] for t in tick) / 1e3, max(t["p50"] for t in tick) / 1e3],
        "p99_ms_range": [min(t["p99"] for t in tick) / 1e3, max(t["p99"] for t in tick) / 1e3],
        "stage_p50_us": {
            k: median([r["stages_us"][k]["p50"] for r in main if k in r["stages_us"]])
            for k in stage_names
        },
        "stage_p99_us": {
            k: median([r["stages_us"][k]["p99"] for r in main if k in r["stages_us"]])
            for k in stage_names
        },
        "load": bool(args.load),
        "record": bool(args.record),
        "machine": floor,
        "runs": [r for w in waiters for r in results[w]],
        "summary": summary,
        "profile": profile,
    }
    if not quiet:
        print(f"\nmedian over runs (load: {bool(args.load)}, record: {bool(args.record)}):")
        for name, s in summary.items():
            print(
                f"  {name:>14}: lateness p50 {s['lateness_p50_us']:7.1f} us  "
                f"p99 {s['lateness_p99_us']:7.1f} us  max {s['lateness_max_us']:7.1f} us  "
                f"tick p99 {s['tick_p99_us']:7.1f} us  cpu {s['cpu_percent']:5.1f} %  "
                f"\n{'':>18}stalls over 1 ms: {s['stalls_over_1ms']} in all, "
                f"{_fmt(s['stalls_explained'])} of them at least half OS waits"
            )
        lo50, hi50 = report["p50_ms_range"]
        lo99, hi99 = report["p99_ms_range"]
        print(
            f"  whole tick: p50 {report['p50_ms']:.3f} ms ({lo50:.3f}-{hi50:.3f}), "
            f"p99 {report['p99_ms']:.3f} ms ({lo99:.3f}-{hi99:.3f}), "
            f"max {report['max_ms']:.3f} ms over {report['ticks']} ticks; its CPU time "
            f"(the thread's, without the waits for a CPU): p50 {report['cpu_p50_ms']:.3f} ms, "
            f"p99 {report['cpu_p99_ms']:.3f} ms"
        )
    return report


def top_functions(profiler: cProfile.Profile, top: int, ticks: int) -> list[dict[str, Any]]:
    """The ``top`` functions by own time (cProfile's tottime), per tick in microseconds."""
    stats = pstats.Stats(profiler)
    rows = []
    for (path, line, name), (_cc, calls, own, cum, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        rows.append(
            {
                "function": f"{_short(path)}:{line}({name})",
                "calls_per_tick": calls / max(ticks, 1),
                "own_us_per_tick": own * 1e6 / max(ticks, 1),
                "cum_us_per_tick": cum * 1e6 / max(ticks, 1),
            }
        )
    rows.sort(key=lambda r: -float(r["own_us_per_tick"]))
    return rows[:top]


def _short(path: str) -> str:
    marker = f"{os.sep}susano_ai{os.sep}"
    return "susano_ai/" + path.split(marker, 1)[1] if marker in path else path


def _print_profile(rows: list[dict[str, Any]], ticks: int) -> None:
    total = sum(float(r["own_us_per_tick"]) for r in rows)
    print(
        f"\nprofile (cProfile, {ticks} ticks; its overhead inflates the times, compare them "
        f"with each other): top {len(rows)} by own time, {total:.0f} us a tick in all"
    )
    print(f"  {'own us/tick':>11} {'cum us/tick':>11} {'calls/tick':>10}  function")
    for r in rows:
        print(
            f"  {r['own_us_per_tick']:11.1f} {r['cum_us_per_tick']:11.1f} "
            f"{r['calls_per_tick']:10.1f}  {r['function']}"
        )


def _print_run(res: dict[str, Any]) -> None:
    lat = res["lateness_us"]
    stages = "  ".join(f"{k} {v['p50']:.0f}/{v['p99']:.0f}" for k, v in res["stages_us"].items())
    print(
        f"{res['waiter']:>14}: {res['ticks']} ticks, lateness p50 {lat['p50']:.1f} "
        f"p99 {lat['p99']:.1f} max {lat['max']:.1f} us, late {res['late']}, "
        f"missed {res['missed']}, cpu {res['cpu_percent']:.1f} % "
        f"(spinning {res['spin_percent']:.1f} %, margin {res['margin_us']:.0f} us)\n"
        f"{'':>16}stalls over 1 ms: {res['stalls_over_1ms']}{_fmt_waits(res['os_waits'])}\n"
        f"{'':>16}garbage collector: {_fmt_gc(res['gc_between_ticks'])}\n"
        f"{'':>16}stage p50/p99 us: {stages}"
    )


def _fmt(value: object) -> str:
    return "n/a" if value is None else str(value)


def _fmt_waits(waits: dict[str, float] | None) -> str:
    if waits is None:
        return " (the OS does not tell its waits here)"
    return (
        f", {waits['stalls_explained']} of them at least half OS waits; waited "
        f"{waits['runqueue_ms']:.1f} ms for a CPU, host steal {waits['steal_ms']:.0f} ms"
    )


def _fmt_gc(gc_stats: dict[str, Any] | None) -> str:
    if gc_stats is None:
        return "automatic (tick.gc_between_ticks = false)"
    n = gc_stats["collections"]
    return (
        f"between ticks, {n[0]}/{n[1]}/{n[2]} passes of generation 0/1/2, "
        f"longest {gc_stats['pause_max_us']:.0f} us"
    )


def _explained(runs: list[dict[str, Any]]) -> int | None:
    waits = [r["os_waits"] for r in runs]
    return None if any(w is None for w in waits) else sum(int(w["stalls_explained"]) for w in waits)
