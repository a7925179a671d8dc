"""``susano-ai sim``: the embedded simulator and the team AI together, one command.

The simulator runs as a child process (its 1 ms physics never competes with the 16 ms tick for
the event loop); the daemon runs here, drives the simulated robots through the emulated XBee on a
pseudo-terminal, reads the simulator's SSL-Vision packets on loopback multicast, and records every
tick. Ctrl-C (or --duration) stops both; then the recording and a per-robot summary are printed.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import signal
import sys
from pathlib import Path
from typing import Any, TextIO

from ..config import Config, ConfigError, with_overrides
from ..logs import configure_logging
from ..recording.reader import iter_ticks
from ..report import summarize
from ..scenario import Scenario, find_scenario
from ..service.app import serve
from ..service.daemon import Daemon
from ..service.preflight import check_interfaces
from ..tick.record import TickRecord
from . import config_from_args, subparser

DEFAULT_SCENARIO = "sim-default"


def register(sub: Any) -> None:
    p = subparser(
        sub,
        "sim",
        "the team AI against the embedded simulator: one command, no hardware",
        "Start the embedded simulator (the paper's robots, an emulated XBee, four cameras on\n"
        "loopback multicast) and the match daemon together. The default scenario shows the\n"
        "paper's behaviour: robots crossing the field around a row of opponents, one going round\n"
        "the penalty area. A recording is written under recording.dir and its path printed;\n"
        "the terminal shows live progress. Ctrl-C stops both cleanly.\n\n"
        "examples:\n"
        "  susano-ai sim\n"
        "  susano-ai sim --scenario paper-fig13 --duration 10\n"
        "  susano-ai sim --scenario path/to/mine.toml\n"
        "  susano-ai sim --config sim --config sim-slippery",
    )
    p.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar="NAME|PATH",
        help=f"a shipped scenario by name or a .toml file (default {DEFAULT_SCENARIO})",
    )
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument(
        "--until-reached",
        action="store_true",
        help="stop once every scenario robot has settled on its target (or at --duration)",
    )
    p.add_argument("--truth", type=Path, help="the simulator's ground truth (JSON lines) here")
    p.set_defaults(func=_sim)


def _sim(args: argparse.Namespace) -> int:
    if args.duration is not None and not args.duration > 0:
        print("susano-ai sim: --duration must be a positive number of seconds", file=sys.stderr)
        return 2
    cfg = config_from_args(args, default_profiles=("sim",))
    try:
        scenario = find_scenario(args.scenario)
        cfg = with_overrides(
            cfg,
            [
                f'field.profile="{scenario.field.name}"',
                f'radio.port_file="{cfg.sim.xbee_port_file}"',
                f"team.keeper_id={scenario.keeper_id}",
            ],
            "sim",
        )
        check_interfaces(cfg)  # before the simulator starts (serve checks again)
    except ConfigError as exc:
        print(f"susano-ai sim: {exc}", file=sys.stderr)
        return 2
    # The progress line says what the daemon's status lines would: show warnings and errors only,
    # unless debug output was asked for.
    level = "debug" if cfg.log.level == "debug" else "warning"
    configure_logging(level, "json" if cfg.log.format == "json" else "console")
    try:
        return asyncio.run(_main(args, cfg, scenario))
    except KeyboardInterrupt:
        return 0
    except ConfigError as exc:  # found at start: e.g. vision.interface is not this machine's
        print(f"susano-ai: config error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the control socket is taken, the recording dir is not writable...
        print(f"susano-ai sim: {exc}", file=sys.stderr)
        return 1


async def _main(args: argparse.Namespace, cfg: Config, scenario: Scenario) -> int:
    out = sys.stdout
    child = await _start_simulator(args, scenario)
    try:
        port = await _wait_for_port(child)
        print(f"simulator: XBee on {port}, scenario {scenario.name}", file=out, flush=True)
        progress = Progress(scenario, out, until_reached=args.until_reached)
        where: list[str] = []

        def started(daemon: Daemon, path: str) -> None:
            progress.daemon = daemon
            where.append(path)
            print(f"recording: {path}", file=out, flush=True)

        watcher = asyncio.create_task(_watch(child, progress))
        try:
            code = await serve(
                cfg,
                duration_s=args.duration,
                label=scenario.name,
                scenario=scenario.source or scenario.name,
                on_tick=progress.on_tick,
                started=started,
            )
        finally:
            watcher.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await watcher
        progress.finish()
    finally:
        await _stop_simulator(child)
    if where and where[0].endswith(".mcap"):
        _print_summary(Path(where[0]), scenario, out)
    return code


async def _start_simulator(
    args: argparse.Namespace, scenario: Scenario
) -> asyncio.subprocess.Process:
    cmd = [sys.executable, "-m", "susano_ai", "simulator", "--scenario", scenario.source]
    for path in args.config:
        cmd += ["--config", path]
    for item in args.overrides:
        cmd += ["--set", item]
    if args.truth is not None:
        cmd += ["--truth", str(args.truth)]
    return await asyncio.create_subprocess_exec(
        *cmd, stdout=asyncio.subprocess.PIPE, stdin=asyncio.subprocess.DEVNULL
    )


async def _wait_for_port(child: asyncio.subprocess.Process) -> str:
    assert child.stdout is not None
    async with asyncio.timeout(30):
        while True:
            line = (await child.stdout.readline()).decode(errors="replace")
            if not line:
                code = await child.wait()
                raise SystemExit(f"susano-ai sim: the simulator exited ({code}) before starting")
            if line.startswith("xbee: "):
                return line.split()[1]


async def _watch(child: asyncio.subprocess.Process, progress: Progress) -> None:
    """Ends the run when the simulator goes away; passes its output through."""
    assert child.stdout is not None
    while line := await child.stdout.readline():
        progress.note(line.decode(errors="replace").rstrip())
    await child.wait()
    if progress.daemon is not None:
        progress.daemon.request_stop()


async def _stop_simulator(child: asyncio.subprocess.Process) -> None:
    if child.returncode is None:
        with contextlib.suppress(ProcessLookupError):
            child.send_signal(signal.SIGTERM)
        try:
            async with asyncio.timeout(10):
                await child.wait()
        except TimeoutError:
            child.kill()
            await child.wait()


class Progress:
    """Live progress: one line, redrawn in place on a terminal, every half second otherwise."""

    def __init__(self, scenario: Scenario, out: TextIO, *, until_reached: bool) -> None:
        self.daemon: Daemon | None = None
        self._targets = {r.id: r.target for r in scenario.robots}
        self._reached: set[int] = set()
        self._out = out
        self._tty = out.isatty()
        self._until = until_reached
        self._last_ns = 0

    def note(self, line: str) -> None:
        if line:
            self._out.write(("\r\x1b[K" if self._tty else "") + f"simulator: {line}\n")
            self._out.flush()

    def on_tick(self, rec: TickRecord) -> None:
        if rec.world is not None:
            for r in rec.world.own:
                tgt = self._targets.get(r.id)
                close = tgt is not None and math.dist((r.x, r.y), tgt) <= 20.0
                if close and math.hypot(r.vx, r.vy) < 0.05:
                    self._reached.add(r.id)
        if self._until and self._reached >= set(self._targets) and self.daemon is not None:
            self.daemon.request_stop()
        if rec.t_ns - self._last_ns < 500_000_000:
            return
        self._last_ns = rec.t_ns
        p99 = 0.0
        if self.daemon is not None:
            lat = sorted(self.daemon.scheduler.stats.lateness_ns[-60:])
            p99 = lat[int(0.99 * (len(lat) - 1))] / 1e3 if lat else 0.0
        robots = len(rec.world.own) if rec.world else 0
        line = (
            f"tick {rec.tick:6d}  {rec.safety:12s} robots {robots:2d}  "
            f"reached {len(self._reached)}/{len(self._targets)}  "
            f"lateness p99 {p99:6.0f} us  radio {rec.link.state}"
        )
        if self._tty:
            self._out.write("\r" + line + "\x1b[K")
        else:
            self._out.write(line + "\n")
        self._out.flush()

    def finish(self) -> None:
        if self._tty:
            self._out.write("\n")
            self._out.flush()


def _print_summary(path: Path, scenario: Scenario, out: TextIO) -> None:
    runs = summarize(iter_ticks(path), {r.id: r.target for r in scenario.robots})
    for run in runs:
        out.write(run.line() + "\n")
    out.write(f"replay it: susano-ai replay {path}\nplot it:   susano-ai plot {path}\n")
    out.flush()
