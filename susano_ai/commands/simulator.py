"""``susano-ai simulator``: the embedded simulator on its own (the daemon connects to it)."""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import sys
from pathlib import Path

from ..config import Config, ConfigError
from ..logs import configure_logging
from ..scenario import find_scenario
from ..settings import Side
from ..signals import stop_on_signals
from ..sim.baseline import Baseline
from ..sim.core import SimulatorCore
from ..sim.referee import MatchReferee
from ..sim.setup import SimSetup, setup_from_scenario
from ..sim.simulator import Simulator, unix_epoch_ns
from . import config_from_args, subparser

DESCRIPTION = """\
Simulate the field, the paper's robots and the cameras, so that the team AI can run without
hardware. The robots of team.color are driven by radio through an emulated XBee on a
pseudo-terminal (its path is printed and written to sim.xbee_port_file, where the daemon's sim
profile reads it); the other team is static or scripted by the scenario, or driven by another team
AI through the official simulation protocol (RobotControl on UDP sim.blue_port / sim.yellow_port).
Teleports go to the control port (SimulatorCommand, sim.control_port). Vision goes out as
SSL_WrapperPackets on sim.vision_group:sim.vision_port (loopback by default) with noise, latency
and loss from the [sim] settings.

With --referee a game controller runs a match beside the world ([match] settings: halves,
restarts, goals, outs, fouls, cards, ball placement) and sends Referee packets on
referee.group:referee.port out of sim.vision_interface, about every 100 ms and at once on every
change; --opponent baseline lets a built-in simple team play the other colour. Match events go
to the --truth file.

Without --config the shipped profile sim is used. Add --config sim-slippery after it for a
slippery field. Ctrl-C or SIGTERM ends it (exit code 0).

examples:
  susano-ai simulator
  susano-ai simulator --scenario paper-fig12a --speed 2 --duration 30
  susano-ai simulator --config sim --config sim-slippery --truth t.jsonl
  susano-ai simulator --referee --opponent baseline --truth match.jsonl
"""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparser(sub, "simulator", "run the embedded simulator", DESCRIPTION)
    parser.add_argument(
        "--scenario",
        metavar="NAME|PATH",
        help="start positions of own robots and opponents from a scenario "
        "(a shipped one by name, or a .toml file); its field replaces field.profile",
    )
    parser.add_argument(
        "--speed",
        type=float,
        metavar="F",
        help="simulated seconds per real second (default sim.speed, 1.0); "
        "large values run as fast as the machine allows",
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="stop after S seconds of simulated time (default: run until Ctrl-C)",
    )
    parser.add_argument(
        "--truth",
        metavar="PATH",
        type=Path,
        help="write ground truth as JSON lines: every contact, poses at sim.truth_hz, a summary",
    )
    parser.add_argument(
        "--referee",
        action="store_true",
        help="run the simulator's game controller: a match, Referee packets on multicast",
    )
    parser.add_argument(
        "--opponent",
        choices=("none", "baseline"),
        default="none",
        help="who drives the other team: none (static, scripted or the simulation protocol) "
        "or baseline (the built-in simple team)",
    )
    parser.set_defaults(func=run)


def build_core(config: Config, scenario: str | None) -> SimulatorCore:
    """The core for a configuration and an optional scenario (raises ConfigError)."""
    setup: SimSetup | None = None
    if scenario:
        sc = find_scenario(scenario)
        config = dataclasses.replace(config, geometry=sc.field)
        setup = setup_from_scenario(sc, config.team.side)
    return SimulatorCore(config, setup, epoch_ns=unix_epoch_ns())


async def _main(sim: Simulator, duration: float | None) -> None:
    with stop_on_signals(sim.request_stop):
        try:
            await sim.start()
            cfg = sim.sim
            print(f"xbee: {sim.xbee_port} (written to {cfg.xbee_port_file})", flush=True)
            print(
                f"vision: {cfg.vision_group}:{cfg.vision_port} via {cfg.vision_interface}, "
                f"{cfg.cameras} cameras at {cfg.camera_hz:g} Hz",
                flush=True,
            )
            ports = sim.ports
            print(
                f"sim protocol on {cfg.host}: control {ports['control']}, blue {ports['blue']}, "
                f"yellow {ports['yellow']}; own team {sim.core.own_color}; speed {sim.speed:g}x",
                flush=True,
            )
            if sim.referee is not None:
                ref = sim.core.config.referee
                print(
                    f"referee: {ref.group}:{ref.port} via {cfg.vision_interface}, "
                    f"opponent {'baseline' if sim.opponent is not None else 'none'}",
                    flush=True,
                )
            await sim.serve(duration)
        finally:
            await sim.stop()


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args, default_profiles=("sim",))
    # its log lines (the standard library's too) as the daemon's: colours only on a terminal
    configure_logging(config.log.level, config.log.format)
    if args.speed is not None and not 0.01 <= args.speed <= 1000.0:
        print("susano-ai simulator: --speed must be within 0.01..1000", file=sys.stderr)
        return 2
    if args.duration is not None and not args.duration > 0.0:
        print("susano-ai simulator: --duration must be positive", file=sys.stderr)
        return 2
    try:
        core = build_core(config, args.scenario)
    except ConfigError as exc:
        print(f"susano-ai simulator: {exc}", file=sys.stderr)
        return 2
    referee = MatchReferee.for_core(core, core.config.match) if args.referee else None
    opponent = None
    if args.opponent == "baseline":
        opp_side: Side = "positive" if core.config.team.side == "negative" else "negative"
        opponent = Baseline(core.opp_color, opp_side, core.config.geometry)
    sim = Simulator(
        core,
        speed=args.speed,
        truth_path=args.truth,
        referee=referee,
        opponent=opponent,
        on_match_end=lambda summary: print(f"match: {json.dumps(summary)}", flush=True),
    )
    try:
        asyncio.run(_main(sim, args.duration))
    except OSError as exc:
        print(f"susano-ai simulator: {exc}", file=sys.stderr)
        return 1
    summary = sim.summary()
    match = summary.pop("match", None)
    print("simulator: " + ", ".join(f"{k} {v}" for k, v in summary.items()), flush=True)
    if match is not None and not sim.referee_finished_reported:
        print(f"match: {json.dumps(match)}", flush=True)
    return 0
