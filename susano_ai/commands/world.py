"""``susano-ai world``: join SSL-Vision, track the field, print the tracked world."""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TextIO

from ..clock import Clock, MonotonicClock
from ..config import Config
from ..signals import stop_on_signals
from ..tick.ingest import Ingest
from ..tracker import Tracker
from ..vision.camera import FrameBuilder, demo_scene
from ..vision.multicast import DatagramReceiver
from ..vision.publisher import VisionPublisher
from ..world import BallState, RobotState, WorldState
from . import config_from_args, subparser

DESCRIPTION = """\
Join SSL-Vision (vision.group, vision.port on vision.interface), decode every packet, track the
robots and the ball, and print the tracked world in the project frame (own goal at negative x,
own team = team.color): x, y in mm, theta in rad, vx, vy in m/s.

  --json     one JSON object per output tick:
             {"t": s, "own": [{"id", "x", "y", "theta", "vx", "vy"}, ...],
              "opponents": [...], "ball": {"x", "y", "vx", "vy"} or null}
  otherwise  a compact table (redrawn in place on a terminal)

--demo starts the embedded vision source inside this process: 4 cameras at 60 Hz on loopback
(vision.group:vision.port on 127.0.0.1) showing scripted robots moving, so the command shows
something with nothing else running. Without --config the profile is sim (shipped).
Rejected packets and robots are counted by reason and printed on stderr on exit.
Ctrl-C (or SIGTERM) ends it cleanly with exit code 0.
"""


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got '{text}'") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got '{text}'")
    return value


def register(sub: Any) -> None:
    parser = subparser(sub, "world", "print the tracked world from SSL-Vision", DESCRIPTION)
    parser.add_argument("--json", action="store_true", help="print JSON lines, one per tick")
    parser.add_argument(
        "--rate", type=_positive, default=10.0, metavar="HZ", help="output ticks per second (10)"
    )
    parser.add_argument(
        "--duration", type=_positive, default=None, metavar="S", help="stop after S seconds"
    )
    parser.add_argument(
        "--demo",
        action="store_true",
        help="run the embedded vision source (scripted moving robots) in-process on loopback",
    )
    parser.set_defaults(func=run)


@dataclass
class _Stats:
    ingest: Ingest
    received: int = 0
    dropped: int = 0
    kernel_dropped: int = 0
    rejected_sender: int = 0
    referee_received: int = 0

    def summary(self) -> str:
        d = self.ingest.decoder
        accepted = ", ".join(f"{k} {v}" for k, v in sorted(d.accepted.items())) or "nothing"
        rejected = ", ".join(f"{k} {v}" for k, v in sorted(d.rejections.items())) or "none"
        text = (
            f"vision: {self.received} packets received, {self.dropped} dropped (queue full), "
            f"{self.kernel_dropped} dropped by the kernel (receive buffer full), "
            f"{self.rejected_sender} from senders not in vision.sources; "
            f"accepted: {accepted}; rejected: {rejected}"
        )
        if self.referee_received:
            ref = ", ".join(
                f"{k} {v}" for k, v in sorted(self.ingest.referee_decoder.rejections.items())
            )
            text += f"\nreferee: {self.referee_received} packets; rejected: {ref or 'none'}"
        return text


def run(args: argparse.Namespace) -> int:
    cfg = config_from_args(args, default_profiles=("sim",))
    stats = _Stats(Ingest(cfg))
    code = 0
    try:
        code = asyncio.run(_main(args, cfg, stats, sys.stdout))
    except KeyboardInterrupt:
        code = 0
    except OSError as exc:
        print(f"susano-ai world: {exc}", file=sys.stderr)
        code = 1
    print(stats.summary(), file=sys.stderr)
    return code


async def _main(args: argparse.Namespace, cfg: Config, stats: _Stats, out: TextIO) -> int:
    stop = asyncio.Event()
    with stop_on_signals(stop.set):
        return await _watch(args, cfg, stats, out, stop)


async def _watch(
    args: argparse.Namespace, cfg: Config, stats: _Stats, out: TextIO, stop: asyncio.Event
) -> int:
    clock = MonotonicClock()
    ingest = stats.ingest
    vision = cfg.vision
    interface = "127.0.0.1" if args.demo else vision.interface
    receiver = await DatagramReceiver.open(
        vision.group, vision.port, interface, clock, vision.queue_size, sources=vision.sources
    )
    tasks: list[asyncio.Task[None]] = []
    try:
        tasks.append(asyncio.create_task(_vision(receiver, stats)))
        if cfg.referee.enabled and not args.demo:
            tasks.append(asyncio.create_task(_referee(cfg, clock, stats)))
        if args.demo:
            builder = FrameBuilder(
                cfg.geometry,
                cameras=cfg.sim.cameras,
                overlap_mm=cfg.sim.camera_overlap_mm,
                noise_mm=cfg.sim.noise_mm,
                noise_rad=cfg.sim.noise_rad,
                seed=cfg.sim.seed,
                geometry_period_s=cfg.sim.geometry_period_s,
            )
            publisher = VisionPublisher(
                builder,
                demo_scene,
                clock,
                group=vision.group,
                port=vision.port,
                interface="127.0.0.1",
                rate_hz=cfg.sim.camera_hz,
            )
            tasks.append(asyncio.create_task(publisher.run()))
        show = _json_writer(out) if args.json else _table_writer(out, cfg)
        tasks.append(asyncio.create_task(_output(clock, ingest.tracker, args.rate, show)))
        waiter = asyncio.create_task(stop.wait())
        done, _ = await asyncio.wait(
            [waiter, *tasks], timeout=args.duration, return_when="FIRST_COMPLETED"
        )
        waiter.cancel()
        for task in tasks:
            if task in done and not task.cancelled():
                error = task.exception()
                if error is not None:
                    raise error
        return 0
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        stats.received = receiver.received
        stats.dropped = receiver.dropped
        stats.kernel_dropped = receiver.stats.kernel_dropped
        stats.rejected_sender = receiver.stats.rejected_sender
        receiver.close()


async def _vision(receiver: DatagramReceiver, stats: _Stats) -> None:
    while True:
        t_recv, data, _sender = await receiver.get()
        stats.ingest.feed_vision(t_recv, data)
        stats.received = receiver.received


async def _referee(cfg: Config, clock: Clock, stats: _Stats) -> None:
    ref = cfg.referee
    try:
        receiver = await DatagramReceiver.open(
            ref.group, ref.port, ref.interface, clock, 64, sources=ref.sources
        )
    except OSError as exc:
        print(f"susano-ai world: referee not joined: {exc}", file=sys.stderr)
        return
    try:
        while True:
            t_recv, data, _sender = await receiver.get()
            stats.referee_received += 1
            stats.ingest.feed_referee(t_recv, data)
    finally:
        receiver.close()


async def _output(
    clock: Clock, tracker: Tracker, rate: float, show: Callable[[float, WorldState], None]
) -> None:
    period_ns = round(1e9 / rate)
    t0 = clock.now_ns()
    deadline = t0
    while True:
        deadline += period_ns
        await asyncio.sleep(max(0, deadline - clock.now_ns()) * 1e-9)
        now = clock.now_ns()
        show((now - t0) * 1e-9, tracker.predict(now))


def _robot_json(r: RobotState) -> dict[str, float]:
    return {
        "id": r.id,
        "x": round(r.x, 1),
        "y": round(r.y, 1),
        "theta": round(r.theta, 3),
        "vx": round(r.vx, 3),
        "vy": round(r.vy, 3),
    }


def _ball_json(b: BallState | None) -> dict[str, float] | None:
    if b is None:
        return None
    return {"x": round(b.x, 1), "y": round(b.y, 1), "vx": round(b.vx, 3), "vy": round(b.vy, 3)}


def world_json(t: float, world: WorldState) -> dict[str, Any]:
    """The ``--json`` object of one output tick."""
    return {
        "t": round(t, 3),
        "own": [_robot_json(r) for r in world.own],
        "opponents": [_robot_json(r) for r in world.opponents],
        "ball": _ball_json(world.ball),
    }


def _json_writer(out: TextIO) -> Callable[[float, WorldState], None]:
    def show(t: float, world: WorldState) -> None:
        out.write(json.dumps(world_json(t, world), separators=(",", ":")) + "\n")
        out.flush()

    return show


def world_table(t: float, world: WorldState, cfg: Config) -> str:
    """The compact table of one output tick."""
    ball = world.ball
    ball_text = (
        f"ball ({ball.x:7.0f} {ball.y:7.0f}) {math.hypot(ball.vx, ball.vy):4.2f} m/s"
        if ball is not None
        else "ball -"
    )
    lines = [
        f"t {t:7.2f} s   {cfg.team.color}, own goal at {cfg.team.side} x   field "
        f"{world.field.length:.0f}x{world.field.width:.0f}   {ball_text}",
        "team  id        x        y   theta     vx     vy",
    ]
    for label, robots in (("own", world.own), ("opp", world.opponents)):
        for r in robots:
            lines.append(
                f"{label:4} {r.id:3d} {r.x:8.0f} {r.y:8.0f} {r.theta:7.2f} {r.vx:6.2f} {r.vy:6.2f}"
            )
    if not world.own and not world.opponents:
        lines.append("(no robots seen)")
    return "\n".join(lines)


def _table_writer(out: TextIO, cfg: Config) -> Callable[[float, WorldState], None]:
    tty = out.isatty()

    def show(t: float, world: WorldState) -> None:
        text = world_table(t, world, cfg)
        out.write(("\x1b[H\x1b[J" + text + "\n") if tty else (text + "\n\n"))
        out.flush()

    return show
