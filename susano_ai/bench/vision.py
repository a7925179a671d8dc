"""``susano-ai bench vision``: the cost of decoding and tracking one camera packet.

Replays an SSL log file (by default the grSim capture shipped in the package,
susano_ai/data/grsim-divA-static-5s.log: 1,177 packets from four cameras, 22 robots) through a
fresh VisionDecoder and Tracker, timing ``decode`` + ``Tracker.update`` per packet and
``Tracker.predict`` per packet, and reports medians and 99th percentiles in µs.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from importlib import resources
from pathlib import Path
from typing import Any

from ..commands import config_from_args
from ..config import Config, load_config
from ..logfile import TYPE_VISION_2014, LogReader
from ..stats import median, percentile
from ..tracker import Tracker
from ..vision.codec import VisionDecoder
from ..vision.frames import CameraFrame

# Shipped as package data (pyproject.toml); tests/data/ links to it.
CAPTURE = Path(str(resources.files("susano_ai") / "data" / "grsim-divA-static-5s.log"))


def run_vision_bench(
    path: str | Path | None = None, repeat: int = 5, cfg: Config | None = None
) -> dict[str, Any]:
    """Time decode+track and predict per camera packet over ``repeat`` passes of the capture,
    with the tracker and field of ``cfg`` (default: the shipped profile sim). ``path`` is an SSL
    log file (default: the shipped grSim capture)."""
    if cfg is None:
        cfg = load_config(["sim"])
    reader = LogReader(path or CAPTURE)
    packets = [(r.t_ns, r.payload) for r in reader if r.type == TYPE_VISION_2014]
    if not packets:
        raise ValueError(f"{reader.path}: no vision packets")
    track_us: list[float] = []
    predict_us: list[float] = []
    timer = time.perf_counter_ns
    rejected = 0
    for _ in range(max(1, repeat)):
        decoder = VisionDecoder(cfg.geometry)
        tracker = Tracker(cfg.team, cfg.tracker, cfg.geometry)
        for t_ns, payload in packets:
            start = timer()
            for frame in decoder.decode(payload, t_ns):
                if isinstance(frame, CameraFrame):
                    tracker.update(frame)
                else:
                    tracker.update_geometry(frame)
            middle = timer()
            tracker.predict(t_ns)
            end = timer()
            track_us.append((middle - start) / 1000.0)
            predict_us.append((end - middle) / 1000.0)
        rejected += sum(decoder.rejections.values())
    return {
        "bench": "vision",
        "file": str(reader.path),
        "packets": len(packets),
        "passes": max(1, repeat),
        "rejected": rejected,
        "decode_track_us": {
            "median": round(median(track_us), 2),
            "p99": round(percentile(track_us, 99), 2),
            "max": round(max(track_us), 2),
        },
        "predict_us": {
            "median": round(median(predict_us), 2),
            "p99": round(percentile(predict_us, 99), 2),
        },
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "capture",
        nargs="?",
        default=None,
        metavar="CAPTURE",
        help="an SSL log file, relative to the current folder (default: the shipped grSim capture)",
    )
    parser.add_argument(
        "--repeat", type=int, default=5, metavar="N", help="passes over the file (5)"
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args: argparse.Namespace) -> int:
    if args.repeat < 1:
        print("susano-ai bench vision: --repeat must be at least 1", file=sys.stderr)
        return 2
    cfg = config_from_args(args, default_profiles=("sim",))
    try:
        result = run_vision_bench(args.capture, args.repeat, cfg)
    except (OSError, ValueError) as exc:  # LogFileError is a ValueError
        print(f"susano-ai bench vision: {exc}", file=sys.stderr)
        return 1
    if getattr(args, "json", False):
        print(json.dumps(result))
        return 0
    dt, pr = result["decode_track_us"], result["predict_us"]
    print(
        f"vision: {result['packets']} packets x {result['passes']} passes, "
        f"{result['rejected']} rejected\n"
        f"  decode + track per camera packet: median {dt['median']} µs, p99 {dt['p99']} µs\n"
        f"  predict (22 robots + ball):       median {pr['median']} µs, p99 {pr['p99']} µs"
    )
    return 0
