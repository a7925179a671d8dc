"""The paper's experiments in the full stack: `susano-ai sim` runs the simulator (the paper's robot
model behind an emulated XBee, four cameras on loopback multicast) and the real daemon, and every
claim is read back from the MCAP recording and the simulator's ground truth."""

from __future__ import annotations

import asyncio
import json
import math
import sys
from pathlib import Path

import pytest

from susano_ai.planner.penalty import OWN_NEG_ID, OWN_POS_ID
from susano_ai.recording.reader import iter_ticks, scan
from susano_ai.report import RobotRun, summarize
from susano_ai.scenario import find_scenario
from susano_ai.tick.record import TickRecord
from susano_ai.vision.multicast import free_udp_port


async def _run_sim(tmp_path: Path, scenario: str) -> tuple[list[TickRecord], list[dict], RobotRun]:
    port = free_udp_port()
    truth = tmp_path / "truth.jsonl"
    sets = {
        "vision.port": port,
        "sim.vision_port": port,
        "sim.control_port": 0,
        "sim.blue_port": 0,
        "sim.yellow_port": 0,
        "sim.xbee_port_file": f'"{tmp_path / "xbee-port"}"',
        "recording.dir": f'"{tmp_path}"',
        "control.socket": f'"{tmp_path / "ctl.sock"}"',
    }
    cmd = [sys.executable, "-m", "susano_ai", "sim", "--scenario", scenario]
    cmd += ["--until-reached", "--duration", "30", "--truth", str(truth)]
    for key, value in sets.items():
        cmd += ["--set", f"{key}={value}"]
    proc = await asyncio.create_subprocess_exec(
        *cmd, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE
    )
    try:
        async with asyncio.timeout(90):
            out, err = await proc.communicate()
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    assert proc.returncode == 0, (out + err).decode()[-3000:]
    (path,) = tmp_path.glob(f"susano-*-{scenario}.mcap")
    assert scan(path).complete
    ticks = list(iter_ticks(path))
    lines = [json.loads(line) for line in truth.read_text().splitlines()]
    sc = find_scenario(scenario)
    (run,) = summarize(ticks, {r.id: r.target for r in sc.robots})
    return ticks, lines, run


def _check_common(ticks: list[TickRecord], truth: list[dict], run: RobotRun) -> None:
    assert run.reached, run.line()
    assert run.min_clearance_mm >= 200.0, run.line()
    summary = truth[-1]["summary"]
    assert summary["contacts"] == 0
    assert not any("contact" in line for line in truth)
    assert summary["radio_payloads"] > 100 and summary["radio_rejected"] == 0
    # ground truth agrees: the real robot kept 200 mm from every opponent centre
    for line in truth:
        robots = line.get("robots")
        if not robots:
            continue
        own = [r for r in robots if r["color"] == "blue"]
        opp = [r for r in robots if r["color"] == "yellow"]
        for a in own:
            for b in opp:
                assert math.hypot(a["x"] - b["x"], a["y"] - b["y"]) >= 200.0, (line["t"], a, b)


def _crossing_x(ticks: list[TickRecord], robot_id: int, y_line: float) -> float:
    """Where the tracked robot first crosses y = y_line (mm)."""
    prev = None
    for rec in ticks:
        if rec.world is None:
            continue
        r = rec.world.own_robot(robot_id)
        if r is None:
            continue
        if prev is not None and (prev[1] - y_line) * (r.y - y_line) <= 0 and prev[1] != r.y:
            f = (y_line - prev[1]) / (r.y - prev[1])
            return prev[0] + f * (r.x - prev[0])
        prev = (r.x, r.y)
    raise AssertionError("the robot never crossed the line")


@pytest.mark.parametrize("scenario", ["paper-fig12a"])
async def test_fig12a_goes_round_the_row(tmp_path: Path, scenario: str) -> None:
    ticks, truth, run = await _run_sim(tmp_path, scenario)
    _check_common(ticks, truth, run)
    x = _crossing_x(ticks, run.id, 2250.0)
    # the row spans x = -3400 .. -2600 with 400 mm gaps: it went round an end, 250 mm clear
    assert x <= -3400.0 - 250.0 or x >= -2600.0 + 250.0, x


async def test_fig12b_passes_through_the_gap(tmp_path: Path) -> None:
    ticks, truth, run = await _run_sim(tmp_path, "paper-fig12b")
    _check_common(ticks, truth, run)
    x = _crossing_x(ticks, run.id, 2250.0)
    # obstacles at -3900, -3100, -2300: it went through one of the 800 mm gaps
    in_gap = -3900.0 + 250.0 <= x <= -3100.0 - 250.0 or -3100.0 + 250.0 <= x <= -2300.0 - 250.0
    assert in_gap, x


async def test_fig13_goes_round_the_penalty_area_by_both_virtual_obstacles(
    tmp_path: Path,
) -> None:
    ticks, truth, run = await _run_sim(tmp_path, "paper-fig13")
    assert run.reached, run.line()
    assert truth[-1]["summary"]["contacts"] == 0
    blockers = {d.blocker_id for t in ticks for d in t.decisions}
    assert {OWN_NEG_ID, OWN_POS_ID} <= blockers
    # the robot never entered the 2019 penalty area (x < -4800, |y| < 1200)
    for rec in ticks:
        if rec.world is None:
            continue
        r = rec.world.own_robot(run.id)
        assert r is not None
        assert not (r.x < -4800.0 and abs(r.y) < 1200.0), (r.x, r.y)
    # and it went out round the front corners (past x = -4800 + the 300 mm circle - margin)
    xs = [rec.world.own_robot(run.id).x for rec in ticks if rec.world]  # type: ignore[union-attr]
    assert max(xs) > -4800.0
