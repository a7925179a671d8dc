"""``susano-ai bench sim``: the simulator core's speed against real time with 11 + 11 robots.

Every own robot is driven by radio payloads every 16 ms (circles of 1 m radius at 1 m/s, so
that the firmware, the motor model, collisions and vision capture all work); opponents stand
still. The real-time factor is simulated time over wall time, per simulated second; reported as
the median and the worst second, with the per-step cost (median, p99).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

from ..commands import config_from_args
from ..radio.payload import encode_frame
from ..radio.types import RobotCommand
from ..sim.core import SimulatorCore
from ..stats import median, percentile

TICK_NS = 16_000_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--seconds", type=float, default=5.0, help="simulated seconds to run (default 5)"
    )
    parser.add_argument(
        "--robots", type=int, default=11, help="robots per team, 1..11 (default 11)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.robots <= 11 or not 0.1 <= args.seconds <= 3600.0:
        print("susano-ai bench sim: --robots 1..11 and --seconds 0.1..3600", flush=True)
        return 2
    config = config_from_args(args, default_profiles=("sim",))
    config = replace(config, sim=replace(config.sim, robots_per_team=args.robots))
    core = SimulatorCore(config)
    cmds = [RobotCommand(i, forward=1.0, angular=1.0) for i in range(args.robots)]
    seq = 0
    step_s: list[float] = []
    rtf: list[float] = []
    end = round(args.seconds * 1e9)
    second_start = time.perf_counter()
    next_second = 1_000_000_000
    while core.t_ns < end:
        if core.t_ns % TICK_NS == 0:
            core.receive_radio(encode_frame(seq & 0xFFFF, cmds))
            seq += 1
        t0 = time.perf_counter()
        core.step()
        step_s.append(time.perf_counter() - t0)
        core.due_packets()
        if core.t_ns >= next_second:
            now = time.perf_counter()
            rtf.append(1.0 / (now - second_start))
            second_start = now
            next_second += 1_000_000_000
    result = {
        "robots": 2 * args.robots,
        "physics_dt_ms": config.sim.physics_dt_ms,
        "sim_seconds": round(core.t_ns * 1e-9, 3),
        "rtf_median": round(median(rtf), 2) if rtf else None,
        "rtf_worst": round(min(rtf), 2) if rtf else None,
        "step_us_median": round(median(step_s) * 1e6, 1),
        "step_us_p99": round(percentile(step_s, 99) * 1e6, 1),
        "contacts": len(core.contacts),
        "vision_packets": core.counters.vision_packets,
    }
    if args.json:
        print(json.dumps(result), flush=True)
    else:
        print(
            f"simulator, {result['robots']} robots, {config.sim.physics_dt_ms:g} ms steps, "
            f"{result['sim_seconds']} s simulated",
            flush=True,
        )
        print(
            f"  real-time factor: median {result['rtf_median']}x, worst second "
            f"{result['rtf_worst']}x",
            flush=True,
        )
        print(
            f"  one step: median {result['step_us_median']} us, p99 {result['step_us_p99']} us",
            flush=True,
        )
        print(
            f"  contacts {result['contacts']}, vision packets {result['vision_packets']}",
            flush=True,
        )
    return 0
