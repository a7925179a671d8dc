"""``susano-ai bench replay``: how fast ``susano-ai replay`` runs, in ticks per second and times
real time, in one process.

Without a path the bench first writes its own recording: the tick bench's synthetic 11 v 11 scene
(four cameras at 60 Hz, packets built ahead of time, every own robot sent to a goto unless the goal
source is "play") run through the real tick on a 16 ms grid and written by the real recorder, as
the daemon would have recorded it. Then the whole replay is timed: reading the MCAP file, running
every tick again and comparing it with the recording. ``x_realtime`` is the recording's span
(first to last tick, plus one period) over the replay's wall time (``x_realtime_cpu``: over its
CPU time, steadier on a shared machine). The replay must find every tick identical;
``identical`` says whether it did.

``tick_cpu`` is the tick core's own cost on the same inputs, measured once more without the
reading, the comparison and the recorder: ``TickCore.step`` on the thread's CPU clock, the whole
step per tick (mean over every tick, ``step_us``) and each stage (mean over the ticks that planned
a robot, ``stage_us``; ``play``, the game layer, runs inside ``plan``). On a shared machine it is
the steadiest number for comparing two versions (or interpreted and compiled) on one recording.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from ..commands import config_from_args
from ..config import Config
from ..datagram import Datagram
from ..recording.reader import RecordingReader
from ..recording.records import proto_to_tick
from ..recording.writer import Recorder
from ..replay import _inputs_until, recorded_config, replay_recording
from ..tick.core import TickCore, TickInputs, run_tick
from ..tick.record import TOPIC_CONTROL, TOPIC_REFEREE, TOPIC_TICK, TOPIC_VISION, LinkStatus
from ..units import ms_to_ns
from .tick import _packets, live_gotos

BENCH_LINK = LinkStatus("none", "disabled", {})
T0_NS = 1_000_000_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "recording", nargs="?", default=None, help="an MCAP recording (default: make one)"
    )
    parser.add_argument("--seconds", type=float, default=10.0, help="length of the recording made")
    parser.add_argument("--runs", type=int, default=3, help="replays (median reported)")
    parser.add_argument(
        "--goals",
        metavar="SOURCE",
        default=None,
        help="goals.source of the recording made (default: the config's)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def make_recording(cfg: Config, seconds: float, path: Path) -> int:
    """Tick the synthetic 11 v 11 scene for ``seconds`` on the tick period and record it to
    ``path``; returns the number of ticks."""
    packets = _packets(seconds, cfg.geometry)
    period = ms_to_ns(cfg.tick.period_ms)
    core = TickCore(cfg)
    recorder = Recorder(path, cfg.recording, config=cfg.to_dict(), block=True)
    recorder.start()
    control = live_gotos(cfg)
    cursor = 0
    ticks = int(seconds * 1e9) // period
    try:
        for k in range(ticks):
            now = T0_NS + k * period
            due: list[Datagram] = []
            while cursor < len(packets) and T0_NS + packets[cursor][0] <= now:
                t = T0_NS + packets[cursor][0]
                due += [Datagram(t, p, "127.0.0.1:10006") for p in packets[cursor][1]]
                cursor += 1
            inputs = TickInputs(vision=due, control=control)
            control = []
            run_tick(
                core,
                k,
                now,
                inputs,
                scheduled_ns=now,
                lateness_ns=0,
                send=lambda _out: BENCH_LINK,
                sink=recorder,
            )
    finally:
        recorder.close()
    return ticks


def tick_cpu(path: Path, cfg: Config) -> dict[str, Any]:
    """The tick core's CPU time on the inputs of the recording at ``path`` (module docstring)."""
    ticks: list[tuple[int, int, bool]] = []
    raw: list[tuple[int, int, str, bytes, str]] = []
    topics = [TOPIC_TICK, TOPIC_VISION, TOPIC_REFEREE, TOPIC_CONTROL]
    for order, m in enumerate(RecordingReader(path).messages(topics)):
        if m.message is None:
            continue
        if m.topic == TOPIC_TICK:
            rec = proto_to_tick(m.message)
            ticks.append((rec.tick, rec.t_ns, rec.safety == "shutdown"))
        else:
            msg = m.message
            raw.append((msg.t_recv_ns, order, m.topic, bytes(msg.data), msg.source))
    raw.sort()
    inputs: list[TickInputs] = []
    cursor = 0
    for _tick, t_ns, _shutdown in ticks:
        got, cursor = _inputs_until(raw, cursor, t_ns)
        inputs.append(got)
    core = TickCore(cfg, perf_ns=time.thread_time_ns)
    sums: dict[str, int] = defaultdict(int)
    planned = 0
    t0 = time.thread_time_ns()
    for (tick, t_ns, shutdown), got in zip(ticks, inputs, strict=True):
        out, _ = run_tick(
            core,
            tick,
            t_ns,
            got,
            scheduled_ns=t_ns,
            lateness_ns=0,
            send=lambda _out: BENCH_LINK,
            sink=None,
            shutdown=shutdown,
        )
        if out.decisions:
            planned += 1
            for k, v in out.stage_ns.items():
                sums[k] += v
    total = time.thread_time_ns() - t0
    return {
        "ticks": len(ticks),
        "planned_ticks": planned,
        "step_us": total / max(len(ticks), 1) / 1e3,
        "stage_us": {k: v / max(planned, 1) / 1e3 for k, v in sorted(sums.items())},
    }


def _span_ns(path: Path, period_ns: int) -> int:
    """First to last tick of the recording, plus one period."""
    times = [m.log_time_ns for m in RecordingReader(path).messages([TOPIC_TICK])]
    return (max(times) - min(times) + period_ns) if times else 0


def measure(cfg: Config, path: Path | None, seconds: float, runs: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="susano-replay-") as tmp:
        made = path is None
        if path is None:
            path = Path(tmp) / "bench-replay.mcap"
            make_recording(cfg, seconds, path)
        replay_cfg = recorded_config(path)
        span = _span_ns(path, ms_to_ns(replay_cfg.tick.period_ms))
        walls: list[float] = []
        cpus: list[float] = []
        ticks = 0
        identical = True
        for _ in range(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            result = replay_recording(path, replay_cfg)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            ticks = result.ticks
            identical = identical and result.all_identical
        cpu_cost = tick_cpu(path, replay_cfg)
    walls.sort()
    wall = walls[len(walls) // 2]
    cpu = sorted(cpus)[len(cpus) // 2]
    return {
        "recording": "made by the bench" if made else str(path),
        "goals": replay_cfg.goals.source,
        "ticks": ticks,
        "span_s": span / 1e9,
        "wall_s": wall,
        "wall_s_range": [walls[0], walls[-1]],
        "ticks_per_s": ticks / wall if wall > 0 else 0.0,
        "x_realtime": span / 1e9 / wall if wall > 0 else 0.0,
        "cpu_s": cpu,
        "x_realtime_cpu": span / 1e9 / cpu if cpu > 0 else 0.0,
        "identical": identical,
        "runs": runs,
        "tick_cpu": cpu_cost,
    }


def run(args: argparse.Namespace) -> int:
    if args.seconds <= 0 or args.runs < 1:
        print("susano-ai bench replay: --seconds must be positive and --runs at least 1")
        return 2
    if args.goals is not None:
        args.overrides = [*args.overrides, f"goals.source={args.goals}"]
    cfg = config_from_args(args, default_profiles=("sim",))
    path = Path(args.recording) if args.recording else None
    if path is not None and not path.is_file():
        print(f"susano-ai bench replay: no such recording: {path}")
        return 2
    report = measure(cfg, path, args.seconds, args.runs)
    if args.json:
        print(json.dumps(report))
    else:
        lo, hi = report["wall_s_range"]
        print(
            f"replay of {report['recording']} ({report['ticks']} ticks, {report['span_s']:.1f} s, "
            f"goals: {report['goals']}), median of {report['runs']}:\n"
            f"  {report['ticks_per_s']:.0f} ticks/s, {report['x_realtime']:.1f} x real time "
            f"(wall {report['wall_s']:.2f} s, {lo:.2f}-{hi:.2f}; on CPU time "
            f"{report['x_realtime_cpu']:.1f} x); "
            f"every tick identical: {report['identical']}"
        )
        c = report["tick_cpu"]
        stages = "  ".join(f"{k} {v:.0f}" for k, v in c["stage_us"].items() if k != "send")
        print(
            f"  the tick core alone (CPU time): {c['step_us']:.0f} us a tick; over the "
            f"{c['planned_ticks']} ticks that planned, stage us: {stages}"
        )
    return 0 if report["identical"] else 1
