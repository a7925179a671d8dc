"""Scenario files: parsing, validation errors naming file and key, scripted obstacle motion."""

from __future__ import annotations

from pathlib import Path

import pytest

from susano_ai.config import ConfigError
from susano_ai.scenario import (
    SCENARIOS_DIR,
    ScenarioObstacle,
    find_scenario,
    load_scenario,
    load_scenarios,
    obstacle_position,
)

GOOD = """
name = "t"
field = "div-a-2019"
timeout_s = 5.0
[robot]
start = [0.0, 0.0]
target = [1000.0, 0.0]
[[robots]]
id = 4
start = [0.0, 500.0]
target = [1000.0, 500.0]
target_theta = 1.0
keeper = true
[[obstacles]]
pos = [500.0, 0.0]
[[obstacles]]
id = 9
pos = [0.0, -1000.0]
waypoints = [[0.0, 1000.0]]
speed = 1.0
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_parse_full_scenario(tmp_path: Path) -> None:
    scn = load_scenario(write(tmp_path, GOOD))
    assert scn.name == "t" and scn.field.name == "div-a-2019" and scn.timeout_s == 5.0
    assert [r.id for r in scn.robots] == [0, 4]
    assert scn.robot.target == (1000.0, 0.0)
    assert scn.robots[1].keeper and scn.robots[1].target_theta == 1.0
    assert scn.obstacles[0].static and not scn.obstacles[1].static
    assert scn.obstacles[1].id == 9


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[robot]\nstart = [0.0, 0.0]\n", "robot.target"),
        ("[robot]\nstart = [0.0]\ntarget = [1.0, 1.0]\n", "robot.start"),
        ('field = "nope"\n[robot]\nstart = [0, 0]\ntarget = [1, 1]\n', "no field profile 'nope'"),
        ("colour = 1\n[robot]\nstart = [0, 0]\ntarget = [1, 1]\n", "unknown key 'colour'"),
        ("timeout_s = -1.0\n[robot]\nstart = [0, 0]\ntarget = [1, 1]\n", "timeout_s"),
        (
            "[robot]\nstart = [0, 0]\ntarget = [1, 1]\n[[obstacles]]\nvel = [1, 0]\n",
            "obstacles[0].pos",
        ),
        (
            "[robot]\nstart = [0, 0]\ntarget = [1, 1]\n[[obstacles]]\npos = [0, 0]\n"
            "waypoints = [[1, 1]]\n",
            "obstacles[0].speed",
        ),
        ("[[obstacles]]\npos = [0, 0]\n", "needs a [robot]"),
        ("[robot]\nstart = [0, 0]\ntarget = [1, 1]\nkeeper = 1\n", "robot.keeper"),
        ("name = \n", "not valid TOML"),
    ],
)
def test_bad_scenarios_name_file_and_key(tmp_path: Path, text: str, needle: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(path) in str(info.value) or "field" in needle
    assert needle in str(info.value)


def test_obstacle_motion() -> None:
    static = ScenarioObstacle(0, (100.0, 200.0))
    assert obstacle_position(static, 3.0) == (100.0, 200.0)
    moving = ScenarioObstacle(0, (0.0, 0.0), vel=(1.0, -0.5))
    assert obstacle_position(moving, 2.0) == pytest.approx((2000.0, -1000.0))
    path = ScenarioObstacle(0, (0.0, 0.0), waypoints=((1000.0, 0.0), (1000.0, 1000.0)), speed=1.0)
    assert obstacle_position(path, 0.5) == pytest.approx((500.0, 0.0))
    assert obstacle_position(path, 1.5) == pytest.approx((1000.0, 500.0))
    assert obstacle_position(path, 10.0) == (1000.0, 1000.0)  # stops on the last waypoint
    loop = ScenarioObstacle(0, (0.0, 0.0), waypoints=((1000.0, 0.0),), speed=1.0, loop=True)
    assert obstacle_position(loop, 1.5) == pytest.approx((500.0, 0.0))  # on its way back
    assert obstacle_position(loop, 2.25) == pytest.approx((250.0, 0.0))  # round again


def test_find_and_load_shipped_scenarios(tmp_path: Path) -> None:
    names = {s.name for s in load_scenarios(SCENARIOS_DIR)}
    for needed in (
        "paper-fig12a",
        "paper-fig12b",
        "paper-fig13",
        "paper-fig13-2026",
        "touchline-target",
        "start-inside-collision-circle",
        "target-inside-collision-circle",
        "dense-wall-of-five",
        "moving-crossing",
        "moving-shuttle",
    ):
        assert needed in names
    assert find_scenario("paper-fig13").field.penalty_width == 2400.0
    assert find_scenario(str(SCENARIOS_DIR / "paper-fig13.toml")).name == "paper-fig13"
    with pytest.raises(ConfigError, match="not found"):
        find_scenario("no-such-scenario")
    with pytest.raises(ConfigError, match=r"no \*\.toml"):
        load_scenarios(tmp_path)


def test_scenario_names_are_shipped_and_paths_are_relative_to_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # nowhere near the repository's config/
    shipped = find_scenario("sim-default")
    assert shipped.source == str(SCENARIOS_DIR / "sim-default.toml")
    (tmp_path / "mine.toml").write_text(GOOD)
    assert find_scenario("mine.toml").name == "t"
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "other").write_text(GOOD)  # a folder makes it a path, .toml or not
    assert find_scenario("sub/other").source == "sub/other"
    with pytest.raises(ConfigError) as info:
        find_scenario("mine")  # a bare name is a shipped scenario, never a file here
    assert "scenario 'mine': not found (shipped: " in str(info.value)
    assert "sim-default" in str(info.value)
    with pytest.raises(ConfigError, match="no such scenario file"):
        find_scenario("config/scenarios/sim-default.toml")
