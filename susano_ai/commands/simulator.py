"""``susano-ai simulator``: the embedded simulator on its own (the daemon connects to it)."""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import sys
from pathlib import Path

from ..config import Config, ConfigError
from ..scenario import find_scenario
from ..signals import stop_on_signals
from ..sim.core import SimulatorCore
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

Without --config the shipped profile sim is used. Add --config sim-slippery after it for a
slippery field. Ctrl-C or SIGTERM ends it (exit code 0).

examples:
  susano-ai simulator
  susano-ai simulator --scenario paper-fig12a --speed 2 --duration 30
  susano-ai simulator --config sim --config sim-slippery --truth t.jsonl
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
            await sim.serve(duration)
        finally:
            await sim.stop()


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args, default_profiles=("sim",))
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
    sim = Simulator(core, speed=args.speed, truth_path=args.truth)
    try:
        asyncio.run(_main(sim, args.duration))
    except OSError as exc:
        print(f"susano-ai simulator: {exc}", file=sys.stderr)
        return 1
    summary = sim.summary()
    print("simulator: " + ", ".join(f"{k} {v}" for k, v in summary.items()), flush=True)
    return 0
