"""``susano-ai bench latency``: from a camera datagram's arrival to the radio frame that used it.

The real daemon (the composition root's edges, :func:`susano_ai.service.app.build_edges`, the
real tick loop, the real XBee link and recorder) runs in this process; a second process (so
that it does not share this one's event loop or GIL) plays the outside world: four cameras of
the tick bench's 11 v 11 scene at 60 Hz on loopback multicast
(:class:`~susano_ai.vision.publisher.VisionPublisher`) and an emulated XBee on a pseudo-terminal
(:class:`~susano_ai.radio.emulator.XBeeEmulator`) that the daemon's link opens. ``--load`` adds a
third process that keeps one core busy.

How "the frame that first used it" is found: two thin wrappers around the daemon's own edges
watch what passes through them, without changing it. The recorder's wrapper sees each tick's
raw vision datagrams, with the receive times the multicast source stamped on them (the kernel's
arrival time, ``SO_TIMESTAMPNS``, on the daemon's clock) just before that tick's record, so it
knows which tick drained which datagram: the first tick that could use it, since a datagram is
drained exactly once. The link's wrapper reads the daemon's clock as soon as the XBee link's
``send`` returns: the link writes the frames to the port inside ``send``, unless the port is
still busy with earlier bytes; then it keeps them as the one pending frame, written when the
port drains, or replaced (and counted, ``replaced``) by the next tick's. A replaced frame never
left: its datagrams are carried to the next frame that did. A datagram's latency is the write
time of the first frame that left after it was drained, minus its receive time. It spans the
wait for the next tick (up to a period; cameras at 60 Hz and ticks at 62.5 Hz beat, so arrivals
fall evenly over the period), the tick's work, and the write. (A pending frame that was written
later, when the port drained, is timed when it was handed over: the wrapper cannot see that
wait; it is rare and shows as ``replaced`` > 0 nearby.)

Also reported: tick lateness (the tick records' ``lateness_ns``) p50 / p99 / max, and the
daemon's CPU use (this process's CPU time over the measured wall time: the loop, the recorder's
thread and the wrappers' few list appends; the world process is not counted). The first second
after the link opens and vision arrives warms up and is not counted.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import multiprocessing
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..clock import Clock, MonotonicClock
from ..commands import config_from_args
from ..config import Config
from ..field import FieldGeometry
from ..logs import configure_logging
from ..radio.base import RadioLink
from ..radio.emulator import XBeeEmulator
from ..radio.types import LinkStatus, RobotCommand
from ..recording.writer import RecorderStats, TickRecorder
from ..service.app import SWITCH_INTERVAL_S, build_edges
from ..service.daemon import Daemon
from ..stats import percentile
from ..tick.record import TOPIC_VISION, TickRecord
from ..vision.camera import FrameBuilder
from ..vision.multicast import free_udp_port
from ..vision.publisher import VisionPublisher
from .tick import _scene, _spin_forever, live_gotos

WARM_NS = 1_000_000_000
START_TIMEOUT_S = 30.0  # the link must open and vision arrive within this (never reached)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=10.0, help="measured time (s)")
    parser.add_argument("--load", action="store_true", help="keep one core busy")
    parser.add_argument(
        "--goals",
        metavar="SOURCE",
        default=None,
        help="goals.source (default: the config's); other than play, each robot gets a goto",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")


# -- the outside world, in its own process -----------------------------------------------------


def _world(
    port_file: str, group: str, port: int, geometry: FieldGeometry, api_mode: int, ready: Any
) -> None:
    """The cameras and the XBee module (a spawned process; ended by ``terminate``); ``ready``
    (an event) is set once the module's port is published."""
    asyncio.run(_serve_world(Path(port_file), group, port, geometry, api_mode, ready))


async def _serve_world(
    port_file: Path, group: str, port: int, geometry: FieldGeometry, api_mode: int, ready: Any
) -> None:
    emulator = XBeeEmulator(api_mode=api_mode, port_file=port_file)
    await emulator.start()
    ready.set()
    publisher = VisionPublisher(
        FrameBuilder(geometry, seed=1), _scene, MonotonicClock(), group=group, port=port
    )
    try:
        await publisher.run()
    finally:
        await emulator.stop()


# -- thin wrappers around the daemon's edges ---------------------------------------------------


class _TimedLink:
    """The daemon's link, with the clock read as soon as each ``send`` returns."""

    def __init__(self, inner: RadioLink, clock: Clock) -> None:
        self.inner = inner
        self.backend = str(getattr(inner, "backend", ""))
        self._clock = clock
        self.sent_at: dict[int, int] = {}  # tick time -> write time (ns)

    def send(self, commands: Sequence[RobotCommand], frames: Sequence[bytes], now_ns: int) -> None:
        self.inner.send(commands, frames, now_ns)
        self.sent_at[now_ns] = self._clock.now_ns()

    def status(self) -> LinkStatus:
        return self.inner.status()

    async def run(self) -> None:
        await self.inner.run()

    async def close(self) -> None:
        await self.inner.close()


class _TappedRecorder:
    """The daemon's recorder, noting which vision datagrams each tick drained."""

    def __init__(self, inner: TickRecorder) -> None:
        self.inner = inner
        self._pending: list[int] = []
        self.drained: dict[int, list[int]] = {}  # tick time -> receive times (ns)

    def start(self) -> None:
        self.inner.start()

    def request_flush(self) -> bool:
        return self.inner.request_flush()

    def record_datagram(self, topic: str, t_recv_ns: int, data: bytes, source: str = "") -> bool:
        if topic == TOPIC_VISION:
            self._pending.append(t_recv_ns)
        return self.inner.record_datagram(topic, t_recv_ns, data, source)

    def record_tick(self, rec: TickRecord) -> bool:
        self.drained[rec.t_ns] = self._pending
        self._pending = []
        return self.inner.record_tick(rec)

    def close(self) -> None:
        self.inner.close()

    def stats(self) -> RecorderStats:
        return self.inner.stats()


@dataclass
class _Watch:
    """What the measurement keeps of each tick, from the on_tick hook."""

    seconds: float
    start_ns: int | None = None  # the first tick with an open link and a world, + warm-up
    records: list[TickRecord] = field(default_factory=list)
    marks: list[tuple[float, float]] = field(default_factory=list)  # (cpu s, wall s)
    done: asyncio.Event = field(default_factory=asyncio.Event)

    def on_tick(self, rec: TickRecord) -> None:
        if self.start_ns is None:
            if rec.link.state == "open" and rec.world is not None:
                self.start_ns = rec.t_ns + WARM_NS
            return
        if rec.t_ns < self.start_ns or self.done.is_set():  # warming up, or over (stopping)
            return
        if not self.marks:
            self.marks.append((time.process_time(), time.monotonic()))
        self.records.append(rec)
        if rec.t_ns - self.start_ns >= self.seconds * 1e9:
            self.marks.append((time.process_time(), time.monotonic()))
            self.done.set()


async def _measure(cfg: Config, seconds: float) -> dict[str, Any]:
    sys.setswitchinterval(SWITCH_INTERVAL_S)  # as serve() does
    edges = build_edges(cfg, "bench-latency")
    link = _TimedLink(edges.link, edges.clock)
    recorder = _TappedRecorder(edges.recorder)
    watch = _Watch(seconds)
    daemon = Daemon(cfg, replace(edges, link=link, recorder=recorder), on_tick=watch.on_tick)
    for command in live_gotos(cfg):
        daemon.submit(command)
    recorder.start()
    run = asyncio.create_task(daemon.run())
    try:
        async with asyncio.timeout(START_TIMEOUT_S + seconds * 2):
            done = asyncio.create_task(watch.done.wait())
            await asyncio.wait((run, done), return_when=asyncio.FIRST_COMPLETED)
            done.cancel()
            if run.done():
                run.result()  # the daemon ended early: its error, if any
                raise RuntimeError("the daemon stopped before the measurement ended")
    finally:
        daemon.request_stop()
        with contextlib.suppress(asyncio.CancelledError):
            await run
    return _report(watch, link, recorder, cfg)


def _report(
    watch: _Watch, link: _TimedLink, recorder: _TappedRecorder, cfg: Config
) -> dict[str, Any]:
    latencies: list[int] = []
    ticks_sent = 0
    waiting: list[int] = []  # receive times of datagrams no frame that left has used yet
    records = watch.records
    for k, rec in enumerate(records):
        waiting += recorder.drained.get(rec.t_ns, ())
        if k == 0 or rec.t_ns not in link.sent_at:
            continue
        sent = _count(rec, "sent") > _count(records[k - 1], "sent")
        # the next send replaced this frame while it waited for the port: it never left
        replaced = k + 1 < len(records) and _count(records[k + 1], "replaced") > _count(
            rec, "replaced"
        )
        if sent and not replaced:
            ticks_sent += 1
            written = link.sent_at[rec.t_ns]
            latencies += [written - t for t in waiting]
            waiting = []
    lateness = [rec.lateness_ns for rec in watch.records]
    (cpu0, wall0), (cpu1, wall1) = watch.marks[0], watch.marks[-1]
    last = watch.records[-1] if watch.records else None
    return {
        "goals": cfg.goals.source,
        "ticks": len(watch.records),
        "ticks_sent": ticks_sent,
        "datagrams": len(latencies),
        "vision_to_radio_p50_ms": percentile(latencies, 50) / 1e6,
        "vision_to_radio_p99_ms": percentile(latencies, 99) / 1e6,
        "vision_to_radio_max_ms": max(latencies, default=0) / 1e6,
        "lateness_p50_ms": percentile(lateness, 50) / 1e6,
        "lateness_p99_ms": percentile(lateness, 99) / 1e6,
        "lateness_max_ms": max(lateness, default=0) / 1e6,
        "cpu_percent": 100.0 * (cpu1 - cpu0) / max(wall1 - wall0, 1e-9),
        "period_ms": cfg.tick.period_ms,
        "replaced": _count(last, "replaced") - _count(records[0], "replaced") if last else 0,
        "robots": len(last.world.own) if last and last.world else 0,
    }


def _count(rec: TickRecord, name: str) -> int:
    return int(rec.link.counters.get(name, 0))


def measure(cfg: Config, seconds: float, load: bool) -> dict[str, Any]:
    """One measurement: the world process (and the load) started, the daemon run here."""
    ctx = multiprocessing.get_context("spawn")
    with tempfile.TemporaryDirectory(prefix="susano-latency-") as tmp:
        port = free_udp_port()
        port_file = Path(tmp) / "xbee-port"
        cfg = _bench_config(cfg, port, port_file, Path(tmp))
        ready = ctx.Event()
        world = ctx.Process(
            target=_world,
            args=(str(port_file), cfg.vision.group, port, cfg.geometry, cfg.radio.api_mode, ready),
            daemon=True,
        )
        spinner = ctx.Process(target=_spin_forever, daemon=True) if load else None
        world.start()
        if spinner is not None:
            spinner.start()
        try:
            if not ready.wait(START_TIMEOUT_S):
                raise RuntimeError("the camera and XBee process did not start")
            report = asyncio.run(_measure(cfg, seconds))
        finally:
            for proc in (world, spinner):
                if proc is not None:
                    proc.terminate()
                    proc.join()
    report["load"] = load
    return report


def _bench_config(cfg: Config, port: int, port_file: Path, tmp: Path) -> Config:
    """The daemon's configuration for the bench: vision on ``port``, the XBee whose port is in
    ``port_file``, recording into ``tmp``, no control socket."""
    return replace(
        cfg,
        vision=replace(cfg.vision, port=port),
        radio=replace(cfg.radio, backend="xbee", port_file=str(port_file)),
        recording=replace(cfg.recording, dir=tmp),
        control=replace(cfg.control, enabled=False),
    )


def run(args: argparse.Namespace) -> int:
    if args.seconds <= 0:
        print("susano-ai bench latency: --seconds must be positive")
        return 2
    if args.goals is not None:
        args.overrides = [*args.overrides, f"goals.source={args.goals}"]
    cfg = config_from_args(args, default_profiles=("sim",))
    configure_logging("warning", cfg.log.format)  # the daemon's info lines would fill the screen
    report = measure(cfg, args.seconds, bool(args.load))
    if args.json:
        print(json.dumps(report))
        return 0
    print(
        f"daemon with loopback vision (4 cameras, 60 Hz) and an emulated XBee, "
        f"{report['ticks']} ticks, load: {report['load']}, goals: {report['goals']}\n"
        f"  vision to radio: p50 {report['vision_to_radio_p50_ms']:.2f} ms  "
        f"p99 {report['vision_to_radio_p99_ms']:.2f} ms  "
        f"max {report['vision_to_radio_max_ms']:.2f} ms  "
        f"({report['datagrams']} datagrams, {report['ticks_sent']} ticks sent, "
        f"{report['replaced']} frames replaced before they left)\n"
        f"  tick lateness:   p50 {report['lateness_p50_ms']:.3f} ms  "
        f"p99 {report['lateness_p99_ms']:.3f} ms  max {report['lateness_max_ms']:.3f} ms\n"
        f"  daemon CPU: {report['cpu_percent']:.1f} %"
    )
    return 0
