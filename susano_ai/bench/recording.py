"""``susano-ai bench recording``: what recording one tick costs, on the loop and off it.

Builds tick records for a full field (11 own robots with decisions, 11 opponents, a ball) and
times, per tick: ``tick_to_proto`` + ``SerializeToString`` (the conversion), ``build_scene`` (the
Foxglove picture, done at scene_hz only), the loop's side of ``Recorder.record_tick`` (a queue
put), and the writer thread's whole cost: a real :class:`Recorder` writing a temporary file with
4 vision datagrams per tick, flushing (chunk end + fsync) every ``flush_s``, timed from the first
record to the end of ``close()``. Reported as medians and 99th percentiles in µs.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path
from typing import Any

from ..field import FieldGeometry
from ..planner.types import BodyVelocity, Decision
from ..recording.records import tick_to_proto
from ..recording.scene import build_scene
from ..recording.writer import Recorder
from ..settings import RecordingSettings
from ..stats import median, percentile
from ..tick.record import TOPIC_VISION, LinkStatus, TickRecord
from ..world import BallState, RobotState, WorldState

_FIELD = FieldGeometry("div-a-2026", 12000.0, 9000.0, 1800.0, 180.0, 300.0, 600.0, 1800.0, 3600.0)
_PERIOD_NS = 16_000_000


def bench_tick(i: int, robots: int = 11) -> TickRecord:
    """A realistic full-field tick record (values vary with ``i`` so compression is honest)."""
    t = i * _PERIOD_NS
    s = math.sin(i / 37.0)
    own = tuple(
        RobotState(k, -4000.0 + 600 * k + 300 * s, -3000.0 + 500 * k, s, 1.1 * s, 0.3, 0.2, t - 9)
        for k in range(robots)
    )
    opp = tuple(
        RobotState(k, 4000.0 - 600 * k, 3000.0 - 500 * k - 200 * s, math.pi, -0.4, s, 0.0, t - 9)
        for k in range(robots)
    )
    world = WorldState(t, own, opp, BallState(100.0 * s, 50.0, 0.5, 0.1, t - 5), _FIELD)
    decisions = tuple(
        Decision(
            robot_id=k,
            target_x=1000.0 * k - 5000.0,
            target_y=200.0 * k,
            dist_to_target=2500.0 + 100 * s,
            blocker_id=k - 1,
            side=1 if k % 2 else -1,
            ttp_x=-500.0 + 10 * k if k % 3 else math.nan,
            ttp_y=300.0 * s if k % 3 else math.nan,
            inside_ecr=k % 4 == 0,
            cap_distance=2.9,
            cap_turning=math.inf if k % 2 else 2.2,
            cap_rule=3.0,
            sp_max=2.2,
            speed=1.7 + 0.01 * (i % 50),
            heading=0.7 * s,
            command=BodyVelocity(1.5 * s, 0.4, 0.3),
            settled=False,
        )
        for k in range(robots)
    )
    return TickRecord(
        tick=i,
        t_ns=t + 40_000,
        scheduled_ns=t,
        lateness_ns=40_000,
        predict_ns=t + _PERIOD_NS,
        vision_age_ns=7_000_000,
        safety="ok",
        referee_command="FORCE_START",
        world=world,
        decisions=decisions,
        radio_frames=(bytes(range(i % 7, i % 7 + 120)),),
        link=LinkStatus("xbee", "open", {"frames_sent": i, "bytes_sent": 130 * i, "errors": 0}),
        stage_ns={"ingest": 30_000, "predict": 40_000, "plan": 400_000, "encode": 20_000},
        counts={"late_ticks": i // 500, "overruns": 0, "vision_rejected_outside": 3},
    )


def _summary(values_ns: list[int]) -> dict[str, float]:
    return {
        "median": round(median(values_ns) / 1000.0, 2),
        "p99": round(percentile(values_ns, 99) / 1000.0, 2),
        "max": round(max(values_ns) / 1000.0, 2),
    }


def run_recording_bench(
    ticks: int = 2000, compression: str = "zstd", flush_s: float = 1.0
) -> dict[str, Any]:
    records = [bench_tick(i) for i in range(ticks)]
    timer = time.perf_counter_ns
    convert: list[int] = []
    size = 0
    for rec in records:
        start = timer()
        data = tick_to_proto(rec).SerializeToString()
        convert.append(timer() - start)
        size += len(data)
    scene: list[int] = []
    for rec in records[: max(1, ticks // 4)]:
        start = timer()
        build_scene(rec).SerializeToString()
        scene.append(timer() - start)
    settings = RecordingSettings(
        compression=compression,  # type: ignore[arg-type]
        flush_s=flush_s,
        queue_size=max(64, 6 * ticks),
        scene_hz=15.0,
    )
    enqueue: list[int] = []
    datagram = bytes(range(256)) * 2
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        recorder = Recorder(path, settings, config={"bench": "recording"})
        recorder.start()
        wall0 = timer()
        for rec in records:
            for cam in range(4):
                recorder.record_datagram(TOPIC_VISION, rec.t_ns - 1000 + cam, datagram)
            start = timer()
            recorder.record_tick(rec)
            enqueue.append(timer() - start)
        recorder.close()
        wall = timer() - wall0
        stats = recorder.stats()
        file_bytes = path.stat().st_size
    return {
        "bench": "recording",
        "ticks": ticks,
        "compression": compression,
        "convert_us": _summary(convert),
        "scene_us": _summary(scene),
        "record_tick_enqueue_us": _summary(enqueue),
        "writer_us_per_tick": round(wall / ticks / 1000.0, 2),
        "tick_bytes": round(size / ticks),
        "file_bytes_per_tick": round(file_bytes / ticks),
        "written": stats.written,
        "dropped": stats.dropped,
        "flushes": stats.flushes,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ticks", type=int, default=2000, metavar="N", help="tick records (2000)")
    parser.add_argument(
        "--compression", choices=("zstd", "lz4", "none"), default="zstd", help="chunk compression"
    )
    parser.add_argument("--flush-s", type=float, default=1.0, help="flush period (1.0 s)")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args: argparse.Namespace) -> int:
    if args.ticks < 1 or not 0.05 <= args.flush_s <= 60.0:
        print("susano-ai bench recording: --ticks >= 1 and 0.05 <= --flush-s <= 60")
        return 2
    result = run_recording_bench(args.ticks, args.compression, args.flush_s)
    if getattr(args, "json", False):
        print(json.dumps(result))
        return 0
    c, s, q = result["convert_us"], result["scene_us"], result["record_tick_enqueue_us"]
    print(
        f"recording: {result['ticks']} full-field ticks, {result['compression']}\n"
        f"  tick_to_proto + serialize: median {c['median']} µs, p99 {c['p99']} µs "
        f"({result['tick_bytes']} bytes)\n"
        f"  build_scene + serialize:   median {s['median']} µs, p99 {s['p99']} µs\n"
        f"  record_tick (loop side):   median {q['median']} µs, p99 {q['p99']} µs\n"
        f"  writer thread, all in:     {result['writer_us_per_tick']} µs per tick "
        f"(+4 datagrams), {result['file_bytes_per_tick']} file bytes per tick, "
        f"{result['dropped']} dropped, {result['flushes']} flushes"
    )
    return 0
