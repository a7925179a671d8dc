"""The composition root: every edge built from the configuration, as plain code, injected into
the daemon, and the daemon run (used by ``run`` and ``sim``)."""

from __future__ import annotations

import asyncio
import sys
import time
from collections.abc import Callable

import structlog

from ..clock import MonotonicClock
from ..config import Config, ConfigError
from ..logs import configure_logging
from ..radio.backends import make_link
from ..recording.writer import Recorder, open_recorder
from ..scenario import find_scenario
from ..tick.record import TickRecord
from ..tick.script import ScenarioScript
from ..units import us_to_ns
from .control import default_socket_path
from .daemon import Daemon
from .edges import Edges, multicast_source
from .preflight import check_interfaces
from .scheduler import SpinWaiter

log = structlog.get_logger("app")

# The recorder's writer thread shares the GIL with the event loop. Python hands the GIL over
# every 5 ms by default, long enough to make a tick late; 0.5 ms keeps the loop's wait short.
SWITCH_INTERVAL_S = 0.0005
REFEREE_QUEUE = 64  # the game controller sends tens of packets a second; a tick drains them all


def build_edges(cfg: Config, label: str = "") -> Edges:
    """Every edge the daemon needs, from the configuration: the monotonic clock, the spinning
    waiter, the radio link ``radio.backend`` names, the recorder, the vision and referee
    multicast sources and the control socket's path. Nothing is opened yet."""
    clock = MonotonicClock()
    v, r = cfg.vision, cfg.referee
    return Edges(
        clock=clock,
        waiter=SpinWaiter(us_to_ns(cfg.tick.spin_us)),
        link=make_link(cfg.radio, cfg.team.color),
        recorder=open_recorder(cfg.recording, cfg.to_dict(), label=label, clock=clock),
        vision=multicast_source(
            "vision", v.group, v.port, v.interface, clock, v.queue_size, sources=v.sources
        ),
        referee=(
            multicast_source(
                "referee", r.group, r.port, r.interface, clock, REFEREE_QUEUE, sources=r.sources
            )
            if r.enabled
            else None
        ),
        control_path=default_socket_path(cfg.control.socket) if cfg.control.enabled else None,
    )


async def serve(
    cfg: Config,
    *,
    duration_s: float | None = None,
    label: str = "",
    scenario: str | None = None,
    on_tick: Callable[[TickRecord], None] | None = None,
    started: Callable[[Daemon, str], None] | None = None,
) -> int:
    """Run the daemon until SIGINT/SIGTERM or ``duration_s``; the recording is always finished."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    name = scenario or (cfg.goals.scenario if cfg.goals.source == "scenario" else "")
    if cfg.goals.source == "scenario" and not name:
        raise ConfigError("goals.source is 'scenario' but goals.scenario names no scenario")
    script = ScenarioScript(find_scenario(name)) if name else None
    check_interfaces(cfg)
    edges = build_edges(cfg, label)
    daemon = Daemon(cfg, edges, script=script, on_tick=on_tick)
    edges.recorder.start()  # the file is created only once everything else is in place
    where = str(getattr(edges.recorder, "path", "")) or "(recording disabled)"
    log.info("recording", path=where)
    if started is not None:
        started(daemon, where)
    loop = asyncio.get_running_loop()
    timer = loop.call_later(duration_s, daemon.request_stop) if duration_s else None
    t0 = time.monotonic()
    try:
        return await daemon.run()
    except Exception:
        if daemon.last_record is None and isinstance(edges.recorder, Recorder):
            edges.recorder.discard()  # the start failed before the first tick: no empty file
            where = "(none: the start failed)"
        raise
    finally:
        if timer is not None:
            timer.cancel()
        log.info("done", seconds=round(time.monotonic() - t0, 1), recording=where)


def run_daemon(
    cfg: Config,
    *,
    duration_s: float | None = None,
    label: str = "",
    scenario: str | None = None,
) -> int:
    configure_logging(cfg.log.level, cfg.log.format)
    try:
        return asyncio.run(serve(cfg, duration_s=duration_s, label=label, scenario=scenario))
    except ConfigError as exc:
        print(f"susano-ai: config error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. the control socket is taken, the recording dir is not writable
        print(f"susano-ai run: {exc}", file=sys.stderr)
        return 1
