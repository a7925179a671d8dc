"""Building and running the daemon from a configuration (used by ``run`` and ``sim``)."""

from __future__ import annotations

import asyncio
import sys
import time
from collections.abc import Callable

import structlog

from ..clock import MonotonicClock
from ..config import Config, ConfigError
from ..logs import configure_logging
from ..radio.link import make_link
from ..recording.writer import open_recorder
from ..scenario import find_scenario
from ..tick.record import TickRecord
from ..tick.script import ScenarioScript
from .daemon import Daemon
from .scheduler import SpinWaiter

log = structlog.get_logger("app")

# The recorder's writer thread shares the GIL with the event loop. Python hands the GIL over
# every 5 ms by default, long enough to make a tick late; 0.5 ms keeps the loop's wait short.
SWITCH_INTERVAL_S = 0.0005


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
    clock = MonotonicClock()
    link = make_link(cfg.radio, cfg.team.color)
    recorder = open_recorder(cfg.recording, cfg.to_dict(), label=label, clock=clock)
    recorder.start()
    where = str(getattr(recorder, "path", "")) or "(recording disabled)"
    log.info("recording", path=where)
    daemon = Daemon(
        cfg,
        clock,
        SpinWaiter(round(cfg.tick.spin_us * 1e3)),
        link,
        recorder,
        script=script,
        on_tick=on_tick,
    )
    if started is not None:
        started(daemon, where)
    loop = asyncio.get_running_loop()
    timer = loop.call_later(duration_s, daemon.request_stop) if duration_s else None
    t0 = time.monotonic()
    try:
        return await daemon.run()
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
