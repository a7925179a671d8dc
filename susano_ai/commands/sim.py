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
import json
import math
import os
import signal
import sys
from pathlib import Path
from typing import Any, TextIO

from ..config import MATCH_PLANNER, Config, ConfigError, with_overrides
from ..logs import configure_logging, use_colour
from ..recording.reader import TickFile
from ..report import summarize
from ..scenario import Scenario, find_scenario
from ..service.app import serve
from ..service.daemon import Daemon
from ..service.preflight import check_interfaces
from ..tick.record import TickRecord
from . import config_from_args, invocation, subparser
from .inspect import top_speed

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
        help="stop once every scenario robot has settled on its target (or at --duration); "
        "exit 1 when one did not get there",
    )
    p.add_argument("--truth", type=Path, help="the simulator's ground truth (JSON lines) here")
    _add_match_args(p)
    p.set_defaults(func=_sim)


def _sim(args: argparse.Namespace) -> int:
    if args.duration is not None and not args.duration > 0:
        print("susano-ai sim: --duration must be a positive number of seconds", file=sys.stderr)
        return 2
    _match_overrides(args)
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
        kind = MatchProgress if args.match else Progress
        progress = kind(scenario, out, until_reached=args.until_reached)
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
                # a match plays the game layer: the scenario's gotos would override it
                label="match" if args.match else scenario.name,
                scenario=None if args.match else scenario.source or scenario.name,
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
        # in a match the scenario's targets mean nothing: only how to look at the recording
        reached = _print_summary(Path(where[0]), scenario, out, per_robot=not args.match)
        if args.until_reached and not reached and code == 0:
            print("susano-ai sim: not every robot reached its target", file=sys.stderr)
            return 1
    return code


async def _start_simulator(
    args: argparse.Namespace, scenario: Scenario
) -> asyncio.subprocess.Process:
    cmd = [sys.executable, "-m", "susano_ai", "simulator", "--scenario", scenario.source]
    if args.match:  # the default 6 + 6 robots, a game controller and the baseline opponent
        cmd = [*cmd[:-2], "--referee", "--opponent", "baseline"]
    for path in args.config:
        cmd += ["--config", path]
    for item in args.overrides:
        cmd += ["--set", item]
    if args.truth is not None:
        cmd += ["--truth", str(args.truth)]
    # Its own process group: Ctrl-C in the terminal reaches only this process, which stops the
    # simulator itself (after the daemon's stop frames); and it dies with this process.
    return await asyncio.create_subprocess_exec(
        *cmd,
        stdout=asyncio.subprocess.PIPE,
        stdin=asyncio.subprocess.DEVNULL,
        process_group=0,
        preexec_fn=_die_with_parent(os.getpid()),
    )


def _die_with_parent(parent: int) -> Any:
    """A child's pre-exec hook: on Linux, SIGTERM to the child when this process dies (even by
    SIGKILL), through ``prctl(PR_SET_PDEATHSIG)``; elsewhere nothing (the simulator then ends
    when it next writes to the closed pipe of its output)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes  # only here: the hook runs in the child between fork and exec

    libc = ctypes.CDLL(None, use_errno=True)
    pr_set_pdeathsig = 1

    def hook() -> None:
        libc.prctl(pr_set_pdeathsig, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the prctl
            os._exit(1)

    return hook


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
        self._clear = "\x1b[K" if use_colour(out) else ""  # no escape codes with NO_COLOR
        self._until = until_reached
        self._last_ns = 0

    def note(self, line: str) -> None:
        if line:
            if not line.startswith("simulator:"):  # its summary names itself already
                line = f"simulator: {line}"
            self._out.write(("\r" + self._clear if self._tty else "") + self._pad(line) + "\n")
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
            self._out.write("\r" + self._pad(line) + self._clear)
        else:
            self._out.write(line + "\n")
        self._out.flush()

    def _pad(self, line: str) -> str:
        """Without the clear-to-end-of-line code, spaces cover what an earlier line left."""
        return line if self._clear or not self._tty else line.ljust(100)

    def finish(self) -> None:
        if self._tty:
            self._out.write("\n")
            self._out.flush()


def _print_summary(path: Path, scenario: Scenario, out: TextIO, *, per_robot: bool = True) -> bool:
    """Per robot, what it did; then how to look further. True when every robot got there."""
    ticks = TickFile(path)  # read from the file on each pass: an hour does not fit in memory
    runs = summarize(ticks, {r.id: r.target for r in scenario.robots}) if per_robot else []
    speeds: dict[int, list[float]] = {}
    for rec in ticks if per_robot else ():
        for r in rec.world.own if rec.world is not None else ():
            speeds.setdefault(r.id, []).append(math.hypot(r.vx, r.vy))
    for run in runs:
        # the speed held for a few ticks, as `inspect` shows it: not a one-frame tracking spike
        run.max_speed = top_speed(speeds.get(run.id, []))
        out.write(run.line() + "\n")
    out.write(
        f"recording: {path}\n"
        f"inspect it: {invocation('inspect')} {path}\n"
        f"replay it:  {invocation('replay')} {path}\n"
        f"plot it:    {invocation('plot')} {path}\n"
    )
    out.flush()
    return all(run.reached for run in runs)


# -- sim --match ------------------------------------------------------------------------------


def _add_match_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--match",
        action="store_true",
        help="play a match: the simulator's game controller ([match] settings) and the built-in "
        "baseline opponent; a live score line, and the score and fouls at the end",
    )
    p.add_argument(
        "--minutes", type=float, default=2.0, help="--match: playing time of the match (2)"
    )


def _match_overrides(args: argparse.Namespace) -> None:
    """For --match: the referee on in the daemon, the game layer as its goal source and the
    match's length (no half-time break), for both processes."""
    if not args.match:
        return
    half = max(1.0, args.minutes * 60.0 / 2.0)
    args.overrides = [
        "referee.enabled=true",
        'goals.source="play"',  # the game layer plays (a --set goals.source=... still wins)
        *MATCH_PLANNER,  # as config/match.toml: a match plays by the crash rule
        f"match.half_s={half}",
        "match.half_time_s=0",
        *args.overrides,
    ]


class MatchProgress(Progress):
    """The live score line; the match summary when the simulator's game controller ends it."""

    summary: dict[str, Any] | None = None

    def note(self, line: str) -> None:
        if not line.startswith("match: "):
            super().note(line)
            return
        self.summary = json.loads(line[len("match: ") :])
        self.finish()
        for text in match_summary_lines(self.summary):
            self._out.write(text + "\n")
        self._out.flush()
        if self.daemon is not None:
            self.daemon.request_stop()

    def on_tick(self, rec: TickRecord) -> None:
        if rec.t_ns - self._last_ns < 500_000_000 or self.daemon is None:
            return
        self._last_ns = rec.t_ns
        ref = self.daemon.core.referee
        if ref is None:
            line = "waiting for the game controller"
        else:
            left = (ref.stage_time_left_us or 0) / 1e6
            line = (
                f"{ref.stage:22s} {ref.command:22s} blue {ref.blue_score} : "
                f"{ref.yellow_score} yellow   {left:5.0f} s left   safety {rec.safety}"
            )
        self._out.write(("\r" + line + self._clear) if self._tty else line + "\n")
        self._out.flush()


def match_summary_lines(summary: dict[str, Any]) -> list[str]:
    """The end of a match, readable: score, fouls by type and team, cards, placements."""
    blue, yellow = summary.get("blue", {}), summary.get("yellow", {})
    lines = [f"match over: blue {blue.get('score', 0)} : {yellow.get('score', 0)} yellow"]
    for name, team in (("blue", blue), ("yellow", yellow)):
        fouls = ", ".join(f"{k} {v}" for k, v in team.get("fouls", {}).items()) or "none"
        lines.append(
            f"  {name:6s} fouls: {fouls}; yellow cards {team.get('yellow_cards', 0)}, "
            f"placements {team.get('placements_ok', 0)}/{team.get('placements', 0)}"
        )
    return lines
