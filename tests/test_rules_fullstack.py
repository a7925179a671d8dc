"""The rules layer in the full stack: a fake game controller sends real ``Referee`` packets on
loopback multicast to the running daemon, which drives the embedded simulator (a child process:
the paper's robots behind an emulated XBee, four cameras on loopback multicast). One match-like
sequence of referee commands runs once for the module (about 30 s); each test checks one part
of it from the MCAP recording and the simulator's ground truth."""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import socket
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from structlog.testing import capture_logs

from susano_ai.config import load_config
from susano_ai.radio.payload import decode_frame
from susano_ai.recording.reader import iter_ticks, scan
from susano_ai.referee import encode_referee
from susano_ai.replay import recorded_config, replay_recording
from susano_ai.service.app import serve
from susano_ai.service.daemon import Daemon
from susano_ai.sim import protocol
from susano_ai.tick.record import TickRecord
from susano_ai.vision.multicast import free_udp_port, open_multicast_sender

REFEREE_GROUP = "224.5.23.1"
RR = 90.0  # robot radius
BALL_R = 21.5
HL, HW = 6000.0, 4500.0  # div-a-2026 half length / width
AREA_X, AREA_Y = -HL + 1800.0, 1800.0  # own defense area: x < AREA_X, |y| < AREA_Y
GOAL_HALF = 900.0
OWN = (0, 1, 2, 3, 4, 5)
SCENARIO = (
    """
name = "rules-fullstack"
field = "div-a-2026"
timeout_s = 60.0
"""
    + "".join(
        f"""
[[robots]]
id = {rid}
start = [{x:.1f}, {y:.1f}]
target = [{x:.1f}, {y:.1f}]
"""
        for rid, x, y in (
            (0, -5400.0, 0.0),
            (1, -4000.0, -1500.0),
            (2, -4000.0, 1500.0),
            (3, -4000.0, 0.0),
            (4, -2500.0, -3000.0),
            (5, -2500.0, 3000.0),
        )
    )
    + """
[[obstacles]]
pos = [5200.0, 3800.0]

[[obstacles]]
pos = [5200.0, -3800.0]
"""
)


class GameController:
    """Sends the current ``Referee`` packet every 50 ms, like the real game controller: the
    counter rises with every new command, the command's timestamp stays with it."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.sock = open_multicast_sender("127.0.0.1")
        self.counter = 0
        self.command = "HALT"
        self.issued_us = _now_us()
        self.designated: tuple[float, float] | None = None
        self.keeper = 0
        self.next_command: str | None = None
        self.silent = False
        self.sent: list[tuple[int, str]] = []  # (monotonic ns, command) of each new command

    def set(
        self,
        command: str,
        *,
        designated: tuple[float, float] | None = None,
        next_command: str | None = None,
    ) -> None:
        self.counter += 1
        self.command = command
        self.next_command = next_command
        self.issued_us = _now_us()
        self.designated = designated
        self.sent.append((time.monotonic_ns(), command))
        self.send()

    def send(self) -> None:
        if self.silent:
            return
        packet = encode_referee(
            self.command,
            "NORMAL_FIRST_HALF",
            command_counter=self.counter,
            packet_timestamp_us=_now_us(),
            command_timestamp_us=self.issued_us,
            designated_position=self.designated,
            blue_team_on_positive_half=False,
            blue_goalkeeper=self.keeper,
            yellow_goalkeeper=0,
            next_command=self.next_command,
        )
        with contextlib.suppress(BlockingIOError):
            self.sock.sendto(packet, (REFEREE_GROUP, self.port))

    async def run(self) -> None:
        while True:
            self.send()
            await asyncio.sleep(0.05)


def _now_us() -> int:
    return time.time_ns() // 1000


@dataclass
class Phase:
    name: str
    start_ns: int  # monotonic (the daemon's clock)
    end_ns: int = 0
    wall_start: float = 0.0  # unix time (the simulator's truth clock)
    wall_end: float = 0.0


@dataclass
class Match:
    ticks: list[TickRecord]
    truth: list[dict[str, Any]]
    phases: dict[str, Phase]
    logs: list[dict[str, Any]]
    recording: Path
    sim_start: float  # unix time of the simulator's t = 0 (its truth lines count from there)
    referee_sent: list[tuple[int, str]] = field(default_factory=list)

    def during(self, name: str, *, after_s: float = 0.0) -> Iterator[TickRecord]:
        p = self.phases[name]
        start = p.start_ns + round(after_s * 1e9)
        return (t for t in self.ticks if start <= t.t_ns < p.end_ns)

    def truth_at(self, name: str, *, before_end_s: float = 0.05) -> dict[str, Any]:
        """The ground-truth line nearest the end of phase ``name`` (less ``before_end_s``)."""
        p = self.phases[name]
        want = p.wall_end - before_end_s - self.sim_start
        lines = [line for line in self.truth if "robots" in line]
        return min(lines, key=lambda line: abs(line["t"] - want))

    def own(self, line: dict[str, Any]) -> dict[int, tuple[float, float]]:
        return {r["id"]: (r["x"], r["y"]) for r in line["robots"] if r["color"] == "blue"}


async def _control(port: int, control: protocol.SimulatorControl) -> None:
    loop = asyncio.get_running_loop()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    try:
        sock.connect(("127.0.0.1", port))
        await loop.sock_sendall(sock, protocol.encode_simulator_command(control))
        answer = await asyncio.wait_for(loop.sock_recv(sock, 65536), 5.0)
    finally:
        sock.close()
    assert protocol.decode_response_errors(answer) == []


def _ball(x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> protocol.SimulatorControl:
    return protocol.SimulatorControl(
        ball=protocol.BallTeleport(x, y, vx, vy), robots=(), speed=None
    )


def _robot(rid: int, x: float, y: float) -> protocol.SimulatorControl:
    teleport = protocol.RobotTeleport("blue", rid, x, y, 0.0, None, None, None, None)
    return protocol.SimulatorControl(ball=None, robots=(teleport,), speed=None)


async def _play(tmp: Path) -> Match:
    vision_port, referee_port = free_udp_port(), free_udp_port()
    scenario = tmp / "rules-fullstack.toml"
    scenario.write_text(SCENARIO)
    truth = tmp / "truth.jsonl"
    port_file = tmp / "xbee-port"
    sim_sets = {
        "sim.vision_port": vision_port,
        "sim.control_port": 0,
        "sim.blue_port": 0,
        "sim.yellow_port": 0,
        "sim.xbee_port_file": f'"{port_file}"',
    }
    cmd = [sys.executable, "-m", "susano_ai", "simulator", "--scenario", str(scenario)]
    cmd += ["--config", "sim", "--truth", str(truth)]
    for key, value in sim_sets.items():
        cmd += ["--set", f"{key}={value}"]
    child = await asyncio.create_subprocess_exec(
        *cmd, stdout=asyncio.subprocess.PIPE, stdin=asyncio.subprocess.DEVNULL
    )
    gc = GameController(referee_port)
    phases: dict[str, Phase] = {}
    try:
        control_port, sim_start = await _ports(child)
        cfg = load_config(
            ["sim"],
            [
                f"vision.port={vision_port}",
                "referee.enabled=true",
                f"referee.port={referee_port}",
                'referee.interface="127.0.0.1"',
                f'radio.port_file="{port_file}"',
                f'recording.dir="{tmp}"',
                "control.enabled=false",
            ],
        )
        where: list[str] = []
        daemons: list[Daemon] = []

        def started(daemon: Daemon, path: str) -> None:
            daemons.append(daemon)
            where.append(path)

        seen = asyncio.Event()  # the daemon has started and sees the robots

        def on_tick(rec: TickRecord) -> None:
            if rec.world is not None:
                seen.set()

        with capture_logs() as logs:
            sender = asyncio.create_task(gc.run())
            runner = asyncio.create_task(
                serve(cfg, label="rules", started=started, on_tick=on_tick)
            )
            try:
                async with asyncio.timeout(20):
                    await seen.wait()
                await _sequence(gc, control_port, phases)
            finally:
                if daemons:
                    daemons[0].request_stop()
                async with asyncio.timeout(30):
                    code = await runner
                sender.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await sender
        assert code == 0
    finally:
        gc.sock.close()
        if child.returncode is None:
            child.terminate()
            try:
                async with asyncio.timeout(10):
                    await child.wait()
            except TimeoutError:
                child.kill()
                await child.wait()
    path = Path(where[0])
    assert scan(path).complete
    lines = [json.loads(line) for line in truth.read_text().splitlines()]
    return Match(list(iter_ticks(path)), lines, phases, list(logs), path, sim_start, gc.sent)


async def _ports(child: asyncio.subprocess.Process) -> tuple[int, float]:
    """The simulator's control port, and about when its clock started (it prints this line
    as it starts serving)."""
    assert child.stdout is not None
    async with asyncio.timeout(30):
        while True:
            line = (await child.stdout.readline()).decode()
            assert line, "the simulator exited before starting"
            if line.startswith("sim protocol on"):
                return int(line.split("control ")[1].split(",")[0]), time.time()


async def _sequence(gc: GameController, control: int, phases: dict[str, Phase]) -> None:
    async def phase(name: str, seconds: float, command: str | None = None, **kw: Any) -> None:
        p = Phase(name, time.monotonic_ns(), wall_start=time.time())
        if command is not None:
            gc.set(command, **kw)
        phases[name] = p
        await asyncio.sleep(seconds)  # the scenario's own time: robots drive meanwhile
        p.end_ns, p.wall_end = time.monotonic_ns(), time.time()

    async def place(x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> None:
        """The ball put down by hand, as a referee does before the command that uses it (the
        command follows once the cameras have seen it there)."""
        await _control(control, _ball(x, y, vx, vy))
        await asyncio.sleep(0.3)

    await place(0.0, 0.0)
    await phase("running", 2.0, "FORCE_START")
    await place(-2400.0, -900.0)  # next to a formation spot
    await phase("stop", 4.0, "STOP")
    await phase("halt", 1.0, "HALT")
    await phase("stop_after_halt", 0.5, "STOP")
    await place(-1500.0, 1500.0)
    await phase("free_kick", 3.0, "DIRECT_FREE_YELLOW")
    await _control(control, _ball(-1500.0, 1500.0, 1.0, 0.0))  # they kick: it moves
    await phase("free_kick_in_play", 1.5)
    await phase("stop_before_placement", 0.5, "STOP")
    await _control(control, _robot(3, -1000.0, 50.0))  # standing on the segment
    await place(-2500.0, 0.0)
    await phase("placement", 2.5, "BALL_PLACEMENT_YELLOW", designated=(500.0, 0.0))
    await place(2000.0, 0.0)  # their penalty mark (they attack -x)
    # the referee puts the ball on the mark by hand meanwhile: a STOP of a few seconds
    await phase("stop_before_penalty", 4.0, "STOP", next_command="PREPARE_PENALTY_YELLOW")
    await phase("penalty", 4.0, "PREPARE_PENALTY_YELLOW")  # time to get 1 m behind it
    await phase("stop_before_kickoff", 0.3, "STOP", next_command="PREPARE_KICKOFF_YELLOW")
    await place(0.0, 0.0)
    await phase("kickoff_theirs", 4.5, "PREPARE_KICKOFF_YELLOW")
    await phase("kickoff_ours", 2.5, "PREPARE_KICKOFF_BLUE")
    gc.keeper = 1
    await phase("keeper_change", 3.5, "FORCE_START")
    gc.silent = True
    await phase("silent", 2.5)
    gc.silent = False


@pytest.fixture(scope="module")
def match(tmp_path_factory: pytest.TempPathFactory) -> Match:
    return asyncio.run(_play(tmp_path_factory.mktemp("rules")))


def _speeds(rec: TickRecord) -> list[float]:
    out = []
    for frame in rec.radio_frames:
        for c in decode_frame(frame).commands:
            out.append(0.0 if c.stop else math.hypot(c.forward, c.left))
    return out


def test_halt_stops_every_robot_from_the_tick_that_read_it(match: Match) -> None:
    ticks = list(match.during("halt"))
    first = next(i for i, t in enumerate(ticks) if t.referee_command == "HALT")
    assert first <= 10, "the HALT packet reached the tick within a few ticks"
    for rec in ticks[first:]:
        assert rec.safety == "halt"
        for frame in rec.radio_frames:
            assert all(c.stop for c in decode_frame(frame).commands)


def test_stop_caps_speed_and_keeps_500_mm_from_the_ball(match: Match) -> None:
    ticks = [t for t in match.during("stop", after_s=0.2) if t.referee_command == "STOP"]
    assert ticks
    assert max(max(_speeds(t), default=0.0) for t in ticks) <= 1.5
    assert all("ball_500" in t.constraints.get(r, ()) for t in ticks[-5:] for r in OWN)
    line = match.truth_at("stop")
    bx, by = line["ball"]["x"], line["ball"]["y"]
    for rid, (x, y) in match.own(line).items():
        assert math.hypot(x - bx, y - by) - RR >= 500.0, (rid, x, y)


def test_their_free_kick_keeps_500_mm_until_the_ball_moves_then_no_cap(match: Match) -> None:
    line = match.truth_at("free_kick")
    bx, by = line["ball"]["x"], line["ball"]["y"]
    for rid, (x, y) in match.own(line).items():
        assert math.hypot(x - bx, y - by) - RR >= 500.0, (rid, x, y)
    before = [t for t in match.during("free_kick", after_s=0.3)]
    assert all(t.game_state == "free_kick_theirs" for t in before[-10:])
    after = list(match.during("free_kick_in_play", after_s=0.3))
    assert after and all(t.game_state == "running" for t in after)
    for t in after:
        for names in t.constraints.values():
            assert "ball_500" not in names and "stop_speed" not in names
        assert all(d.cap_rule >= 3.0 for d in t.decisions)


def test_their_placement_clears_the_segment_and_robots_on_it_leave(match: Match) -> None:
    line = match.truth_at("placement")
    ax, ay, bx, by = -2500.0, 0.0, 500.0, 0.0
    for rid, (x, y) in match.own(line).items():
        t = max(0.0, min(1.0, ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / (bx - ax) ** 2))
        px, py = ax + t * (bx - ax), ay + t * (by - ay)
        assert math.hypot(x - px, y - py) - RR >= 500.0, (rid, x, y)


def test_their_penalty_keeper_on_the_line_others_behind_the_ball(match: Match) -> None:
    line = match.truth_at("penalty")
    bx = line["ball"]["x"]
    own = match.own(line)
    kx, ky = own[0]
    assert abs(kx + HL) <= RR and abs(ky) <= GOAL_HALF, own[0]  # touching our goal line
    for rid, (x, _y) in own.items():
        if rid != 0:
            assert x - RR >= bx + 1000.0, (rid, x)


def test_kickoffs_keep_every_robot_in_its_half_and_out_of_the_circle(match: Match) -> None:
    for name, allowed_inside in (("kickoff_theirs", 0), ("kickoff_ours", 1)):
        line = match.truth_at(name)
        inside = 0
        for x, y in match.own(line).values():
            legal = x + RR <= 0.0 and math.hypot(x, y) - RR >= 500.0
            if not legal:
                inside += 1
                bx, by = line["ball"]["x"], line["ball"]["y"]
                assert math.hypot(x - bx, y - by) >= RR + BALL_R, "the kicker touched the ball"
        assert inside <= allowed_inside, (name, match.own(line))


def test_a_new_goalkeeper_may_enter_the_area_and_the_old_one_leaves(match: Match) -> None:
    line = match.truth_at("keeper_change")
    own = match.own(line)
    x1, y1 = own[1]
    assert x1 < AREA_X and abs(y1) < AREA_Y, own[1]  # the new keeper is in the area
    x0, y0 = own[0]
    assert x0 - RR >= AREA_X or abs(y0) - RR >= AREA_Y, own[0]  # the old one is out of it
    late = list(match.during("keeper_change", after_s=1.0))
    assert all("own_defense_area" not in t.constraints.get(1, ()) for t in late)
    assert all("own_defense_area" in t.constraints.get(0, ()) for t in late)


def test_a_silent_game_controller_means_stop_and_is_logged_once(match: Match) -> None:
    silent = list(match.during("silent", after_s=1.2))
    assert silent
    for t in silent:
        assert t.game_state == "stop"
        assert all("referee_silent" in names for names in t.constraints.values())
        assert max(_speeds(t), default=0.0) <= 1.5
    first = next(match.during("silent")).tick
    entered = [
        e
        for e in match.logs
        if e.get("condition") == "referee_silent"
        and e.get("event") == "safety on"
        and e.get("tick", -1) >= first
    ]
    assert len(entered) == 1  # once when the silence began, not once per tick
    # (at start-up, before the first packet, it was silent too: logged then, once)


def test_no_robot_but_the_keeper_entered_our_defense_area(match: Match) -> None:
    for line in match.truth:
        if "robots" not in line:
            continue
        for rid, (x, y) in match.own(line).items():
            if rid in (0, 1):
                continue  # the keepers, old and new
            assert not (x < AREA_X and abs(y) < AREA_Y), (rid, x, y, line["t"])


def test_the_run_replays_bit_for_bit(match: Match) -> None:
    result = replay_recording(match.recording, recorded_config(match.recording))
    assert result.all_identical, result.differences
