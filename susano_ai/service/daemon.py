"""The match daemon: the tick loop between injected edges.

The edges (vision and referee sources, the radio link, the recorder, the clock and the waiter)
come in as :class:`~susano_ai.service.edges.Edges`, built by the composition root
(:func:`susano_ai.service.app.build_edges`) or by a test. Everything runs in one
``asyncio.TaskGroup``: the sources, the radio link, the control socket and the tick loop. Each
edge is supervised: when it fails it is restarted after a delay, its state, error and restart
count show in every tick record, and the tick keeps running. The tick itself (``TickCore``) is
pure; this module only moves bytes and timestamps between it and the edges.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Any

import structlog

from ..config import Config
from ..datagram import Datagram
from ..signals import stop_on_signals
from ..stats import percentile
from ..tick.core import TickCore, TickInputs, TickOutput, run_tick
from ..tick.goals import ControlCommand
from ..tick.record import LinkStatus, TickRecord
from ..tick.script import ScenarioScript
from ..units import ms_to_ns
from .control import ControlServer
from .edges import SOURCE_COUNTERS, DatagramSource, Edges, SourceOpener
from .gcpace import GcPacer
from .scheduler import TickScheduler, TickTiming

log = structlog.get_logger("daemon")


@dataclass
class EdgeState:
    """How one supervised edge is doing; copied into every tick record."""

    state: str = "starting"
    restarts: int = 0
    last_error: str = ""


@dataclass
class DaemonStats:
    ticks: int = 0
    stop_ticks_sent: int = 0
    edges: dict[str, EdgeState] = field(default_factory=dict)


class Daemon:
    """The match daemon. ``run`` returns when ``stop`` is set and the stop frames are sent."""

    def __init__(
        self,
        cfg: Config,
        edges: Edges,
        *,
        script: ScenarioScript | None = None,
        on_tick: Callable[[TickRecord], None] | None = None,
    ) -> None:
        self.cfg = cfg
        self.edges = edges
        self._link = edges.link
        self._recorder = edges.recorder
        self._on_tick_hook = on_tick
        self.core = TickCore(cfg, perf_ns=time.perf_counter_ns)
        self.gc = GcPacer(cfg.tick.gc_between_ticks)
        self.scheduler = TickScheduler(
            ms_to_ns(cfg.tick.period_ms), edges.clock, edges.waiter, between_ticks=self.gc.collect
        )
        self._sources: dict[str, DatagramSource | None] = {"vision": None, "referee": None}
        self._source_counts: dict[str, dict[str, int]] = {}  # each source's last counters
        # A scenario's targets enter as goto commands (the first at the first tick, the rest as
        # the script advances), so they are recorded on the control channel and a replay
        # applies them exactly as the run did.
        self._script = script
        self._control: list[ControlCommand] = script.start() if script is not None else []
        self._t_first_ns: int | None = None
        self._stop = asyncio.Event()
        self._stopping_ticks = 0
        self._last_status_ns = 0
        self.stats = DaemonStats()
        self.last_record: TickRecord | None = None
        self.control: ControlServer | None = None  # the control socket server, once started

    # -----------------------------------------------------------------------------------------

    def request_stop(self) -> None:
        self._stop.set()

    def submit(self, command: ControlCommand) -> None:
        """A live command, applied at the start of the next tick."""
        self._control.append(command)

    async def run(self) -> int:
        """Run until a stop is requested (SIGINT, SIGTERM, or ``request_stop``)."""
        with stop_on_signals(self.request_stop):
            try:
                control = None
                if self.edges.control_path is not None:
                    control = self.control = ControlServer(
                        self.edges.control_path, self.submit, self.status, self.cfg.control
                    )
                    await control.start()
                    log.info("control socket", path=str(self.edges.control_path))
                try:
                    await self._run_edges_and_ticks()
                finally:
                    if control is not None:
                        await control.close()
            finally:
                await self._link.close()
                self._recorder.close()  # finishes the file: blocks, but the ticks are over
        log.info(
            "stopped",
            ticks=self.stats.ticks,
            late=self.scheduler.stats.late,
            missed=self.scheduler.stats.missed,
            stop_frames=self.stats.stop_ticks_sent,
        )
        return 0

    async def _run_edges_and_ticks(self) -> None:
        async with asyncio.TaskGroup() as tg:
            openers = {"vision": self.edges.vision, "referee": self.edges.referee}
            edges = [
                tg.create_task(self._supervise(name, self._source_edge(name, opener)))
                for name, opener in openers.items()
                if opener is not None
            ]
            edges.append(tg.create_task(self._supervise("radio", self._link.run)))
            try:
                with self.gc:
                    await self.scheduler.run(self._tick)
            finally:
                for task in edges:
                    task.cancel()

    def status(self) -> dict[str, Any]:
        rec = self.last_record
        s = self.scheduler.stats
        return {
            "ticks": self.stats.ticks,
            "late": s.late,
            "missed": s.missed,
            "lateness_p99_us": percentile(s.lateness_ns[-1000:], 99) / 1e3,
            "safety": rec.safety if rec else "starting",
            "robots": [r.id for r in rec.world.own] if rec and rec.world else [],
            "edges": {k: v.state for k, v in self.stats.edges.items()},
            "halted": self.core.goals.halted,
            "control": self.control.stats.to_dict() if self.control is not None else {},
            "recording": self._recorder.stats().status(),
            "sources": self._source_counters(),
            "game_state": rec.game_state if rec else "",
        }

    # -----------------------------------------------------------------------------------------

    async def _tick(self, timing: TickTiming) -> bool:
        now = timing.start_ns
        stopping = self._stop.is_set()
        vision, referee = (self._drain(name, now) for name in ("vision", "referee"))
        control, self._control = self._control, []
        inputs = TickInputs(vision=vision, referee=referee, control=control)
        out, record = run_tick(
            self.core,
            timing.index,
            now,
            inputs,
            scheduled_ns=timing.deadline_ns,
            lateness_ns=timing.lateness_ns,
            send=self._send,
            sink=self._recorder,
            shutdown=stopping,
            counts=self._counts(),
            errors=[
                f"{k}: {v.last_error}" for k, v in self.stats.edges.items() if v.state == "failed"
            ],
        )
        if self._script is not None:
            self._t_first_ns = now if self._t_first_ns is None else self._t_first_ns
            elapsed_s = (now - self._t_first_ns) / 1e9
            self._control.extend(self._script.step(elapsed_s, out.decisions))
        self.last_record = record
        if self._on_tick_hook is not None:
            self._on_tick_hook(record)
        for error in out.new_errors:
            log.error("tick error", error=error, tick=timing.index)
        for event in out.events:  # each safety condition's start and end, once
            robot = {"robot": event.robot} if event.robot >= 0 else {}
            if event.entered:  # a shutdown is asked for: not a warning
                level = log.info if event.condition == "shutdown" else log.warning
                level("safety on", condition=event.condition, tick=timing.index, **robot)
            else:
                log.info("safety off", condition=event.condition, tick=timing.index, **robot)
        self.stats.ticks += 1
        if now - self._last_status_ns >= 1_000_000_000:
            self._last_status_ns = now
            self._log_status(record)
        if stopping:
            self.stats.stop_ticks_sent += 1
            self._stopping_ticks += 1
            return self._stopping_ticks < self.cfg.safety.stop_ticks_on_exit
        return True

    def _drain(self, name: str, now: int) -> list[Datagram]:
        source = self._sources[name]
        return source.drain(now) if source is not None else []

    def _send(self, out: TickOutput) -> LinkStatus:
        self._link.send(out.commands, out.frames, out.t_ns)
        return self._link.status()

    def _counts(self) -> dict[str, int]:
        sched = self.scheduler.stats
        return {
            **{f"edge.{k}.restarts": v.restarts for k, v in self.stats.edges.items()},
            **self._source_counters(),
            "late_ticks": sched.late,
            "missed_ticks": sched.missed,
            "overruns": sched.overruns,
            "squeezed_ticks": sched.squeezed,
            "gc_collections": sum(self.gc.stats.collections),
            "gc_pause_max_us": self.gc.stats.pause_ns_max // 1000,
            **(self.control.counts() if self.control is not None else {}),
            **self._recorder.stats().counts(),  # record_dropped, record_write_errors...
        }

    def _source_counters(self) -> dict[str, int]:
        """``vision.received``, ``vision.kernel_dropped``, ``referee.queue_dropped``...: each
        configured source's running counters; while a source is down, its last ones."""
        out: dict[str, int] = {}
        openers = {"vision": self.edges.vision, "referee": self.edges.referee}
        for name, opener in openers.items():
            if opener is None:
                continue
            source = self._sources[name]
            if source is not None:
                self._source_counts[name] = dict(source.counters())
            last = self._source_counts.get(name) or dict.fromkeys(SOURCE_COUNTERS, 0)
            out.update({f"{name}.{key}": value for key, value in last.items()})
        return out

    def _log_status(self, rec: TickRecord) -> None:
        s = self.scheduler.stats
        r = self._recorder.stats()
        recent = s.lateness_ns[-63:]
        log.info(
            "tick",
            tick=rec.tick,
            safety=rec.safety,
            robots=len(rec.world.own) if rec.world else 0,
            opponents=len(rec.world.opponents) if rec.world else 0,
            lateness_p99_us=round(percentile(recent, 99) / 1e3, 1),
            late=s.late,
            link=rec.link.state,
            vision_age_ms=round(rec.vision_age_ns / 1e6, 1) if rec.vision_age_ns >= 0 else None,
            recorded=r.flushed,
            flushes=r.flushes,
            record_dropped=r.dropped,
            record_error=r.error or None,
        )
        for d in rec.decisions:
            log.debug(
                "robot",
                id=d.robot_id,
                speed=round(d.speed, 3),
                dist=round(d.dist_to_target, 1),
                side=d.side,
                settled=d.settled,
            )

    # -----------------------------------------------------------------------------------------

    async def _supervise(self, name: str, body: Callable[[], Awaitable[None]]) -> None:
        state = self.stats.edges.setdefault(name, EdgeState())
        while True:
            try:
                state.state = "running"
                await body()
                state.state = "ended"
                return
            except asyncio.CancelledError:
                state.state = "stopped"
                raise
            except Exception as exc:
                state.state = "failed"
                state.restarts += 1
                state.last_error = f"{type(exc).__name__}: {exc}"
                log.warning(
                    "edge failed; restarting",
                    edge=name,
                    error=state.last_error,
                    restarts=state.restarts,
                    delay_s=self.edges.restart_delay_s,
                )
                await asyncio.sleep(self.edges.restart_delay_s)

    def _source_edge(self, name: str, opener: SourceOpener) -> Callable[[], Awaitable[None]]:
        """The supervised body of one datagram source: open it, serve until it ends or fails."""

        async def body() -> None:
            source = await opener()
            self._sources[name] = source
            try:
                await source.run()
            finally:
                self._sources[name] = None
                source.close()

        return body
