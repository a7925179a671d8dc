"""The shipped scenarios closed loop through the harness, with their pass criteria, and the
``susano-ai bench planner`` command end to end."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from susano_ai.bench.bound import bang_bang_time, shortest_path
from susano_ai.bench.harness import SimParams, simulate
from susano_ai.cli import main
from susano_ai.scenario import SCENARIOS_DIR, Scenario, find_scenario, load_scenarios
from susano_ai.settings import PlannerSettings

S = PlannerSettings()
SCENARIOS = [s for s in load_scenarios(SCENARIOS_DIR) if not s.scripted]  # scripts: sim only


@pytest.mark.parametrize("scn", SCENARIOS, ids=[s.name for s in SCENARIOS])
def test_shipped_scenario_closed_loop(scn) -> None:  # type: ignore[no-untyped-def]
    res = simulate(scn, S, SimParams(seed=1))
    assert res.reached, f"{scn.name}: not reached, {res.final_distance_mm:.0f} mm off"
    assert res.final_distance_mm <= S.settle_distance
    assert math.isfinite(res.ratio) and res.ratio >= 1.0  # never faster than the bound
    if res.static:
        assert res.contacts == 0
        assert res.min_center_mm >= 200.0
        assert res.min_gap_mm == res.min_center_mm - 180.0
        assert res.side_switches == 0
    if scn.speed_cap < 3.0:
        assert max(res.trace_speed) <= scn.speed_cap + 1e-9


MOVING = [s for s in SCENARIOS if not all(o.static for o in s.obstacles)]


@pytest.mark.parametrize("scn", MOVING, ids=[s.name for s in MOVING])
def test_moving_robots_are_passed_without_contact(scn) -> None:  # type: ignore[no-untyped-def]
    res = simulate(scn, S, SimParams(seed=1))
    assert res.contacts == 0 and res.crashes == 0 and res.min_center_mm >= 200.0, res.min_center_mm


def test_without_prediction_the_shuttle_is_hit() -> None:
    """What the prediction is for: avoided where it stands, the shuttle runs into the robot."""
    (scn,) = [s for s in MOVING if s.name == "moving-shuttle"]
    res = simulate(scn, dataclasses.replace(S, predict_horizon_s=0.0), SimParams(seed=1))
    assert res.contacts >= 1


def _shuttle_phases() -> list[Scenario]:
    """moving-shuttle with its opponent starting anywhere on its beat, either way, at three
    places along the path: 78 encounters, each one deterministic."""
    base = find_scenario("moving-shuttle")
    shuttle, other = base.obstacles
    out = []
    for x in (0.0, 500.0, 1000.0):
        for y0 in range(-1200, 1201, 200):
            for ends in (((x, 1200.0), (x, -1200.0)), ((x, -1200.0), (x, 1200.0))):
                o = dataclasses.replace(shuttle, pos=(x, float(y0)), waypoints=ends)
                out.append(dataclasses.replace(base, obstacles=(o, other)))
    return out


def test_a_shuttle_met_at_any_phase_is_passed() -> None:
    """Measured: without prediction 27 of the 78 encounters end in a contact, with it 1 (an
    opponent reversing right beside the robot)."""
    phases = _shuttle_phases()
    runs = [simulate(scn, S, SimParams(seed=1)) for scn in phases]
    assert all(r.reached for r in runs)
    assert sum(r.contacts > 0 for r in runs) <= 1
    blind = dataclasses.replace(S, predict_horizon_s=0.0)
    hit = sum(simulate(scn, blind, SimParams(seed=1)).contacts > 0 for scn in phases)
    assert hit >= 10, hit


def test_bang_bang_bound() -> None:
    assert bang_bang_time(3000.0, 3.0, 3.0) == pytest.approx(2.0)  # exactly reaches 3 m/s
    assert bang_bang_time(6000.0, 3.0, 3.0) == pytest.approx(3.0)
    assert bang_bang_time(750.0, 3.0, 3.0) == pytest.approx(1.0)  # triangle profile
    length, path = shortest_path((0.0, 0.0), (2000.0, 0.0), [], [])
    assert length == pytest.approx(2000.0) and len(path) == 2
    # round one circle of 250 mm centred on the line: longer than straight, shorter than a box
    length, _ = shortest_path((0.0, 0.0), (2000.0, 0.0), [(1000.0, 0.0)], [])
    tangent = 2 * math.sqrt(1000**2 - 250**2)
    assert tangent < length < tangent * 1.01 + 2 * 250 * 0.6


def test_bench_planner_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scn = SCENARIOS_DIR / "paper-fig12a.toml"
    code = main(["bench", "planner", "--scenarios", str(scn), "--json", "--plot", str(tmp_path)])
    assert code == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    row, summ = lines[0], lines[-1]["summary"]
    for key in (
        "scenario", "reached", "time_s", "bound_s", "ratio", "path_mm", "min_center_mm",
        "min_gap_mm", "contacts", "crashes", "side_switches", "team_switches", "compute_us_mean",
        "compute_us_p99", "mode",
    ):  # fmt: skip
        assert key in row
    assert row["scenario"] == "paper-fig12a" and row["reached"] is True
    assert row["mode"] == "paper" and "min_clearance_mm" not in row
    assert summ["scenarios"] == 1 and summ["static_ok"] is True
    png = tmp_path / "paper-fig12a.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_planner_table_and_bad_path(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["bench", "planner", "--scenarios", str(SCENARIOS_DIR / "paper-fig13.toml")])
    out = capsys.readouterr().out
    assert code == 0 and "paper-fig13" in out and "reached" in out
    assert main(["bench", "planner", "--scenarios", "/nonexistent/x.toml"]) == 2
    assert "no such scenario file" in capsys.readouterr().err


def test_bench_planner_both_modes_side_by_side(capsys: pytest.CaptureFixture[str]) -> None:
    scn = SCENARIOS_DIR / "moving-cross-15.toml"
    args = ["bench", "planner", "--scenarios", str(scn), "--json", "--mode", "both"]
    assert main([*args, "--seeds", "2"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    rows = [x for x in lines if "scenario" in x]
    summaries = [x["summary"] for x in lines if "summary" in x]
    assert [r["mode"] for r in rows] == ["paper", "improved"]
    assert all(r["runs"] == 2 for r in rows)
    assert [s["mode"] for s in summaries] == ["paper", "improved"]
    assert summaries[1]["moving_worse_than_paper"] == []
    assert main(["bench", "planner", "--scenarios", str(scn), "--mode", "both"]) == 0
    out = capsys.readouterr().out
    assert "improved" in out and "paper" in out and "crash" in out


def test_a_crash_is_a_fast_touch_of_ours() -> None:
    from susano_ai.bench.harness import _our_crash

    # ours at 2 m/s into a standing opponent: ours
    assert _our_crash(0.0, 0.0, 2.0, 0.0, 170.0, 0.0, 0.0, 0.0, 170.0)
    # 1.4 m/s along the centre line: under the rule's 1.5
    assert not _our_crash(0.0, 0.0, 1.4, 0.0, 170.0, 0.0, 0.0, 0.0, 170.0)
    # the opponent runs into ours standing: theirs
    assert not _our_crash(0.0, 0.0, 0.0, 0.0, 170.0, 0.0, -2.0, 0.0, 170.0)
    # head-on, both at 1 m/s: 2 m/s closing, speeds equal: drawn, so ours too
    assert _our_crash(0.0, 0.0, 1.0, 0.0, 170.0, 0.0, -1.0, 0.0, 170.0)
    # a fast sideways brush has no closing component
    assert not _our_crash(0.0, 0.0, 0.0, 3.0, 170.0, 0.0, 0.0, 0.0, 170.0)


def test_min_gap_is_the_air_between_the_bodies() -> None:
    scn = find_scenario("own-robots-swap")
    res = simulate(scn, S, SimParams(seed=1), keep_trace=False)
    assert res.min_gap_mm == pytest.approx(res.min_center_mm - 180.0)
    assert res.robots == 3 and res.robots_reached == 3 and not res.static
