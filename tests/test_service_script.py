"""A scenario script: waypoints in turn once settled, timed targets at their time, as commands."""

from __future__ import annotations

import math

import pytest

from susano_ai.config import ConfigError
from susano_ai.planner.types import BodyVelocity, Decision
from susano_ai.scenario import parse_scenario
from susano_ai.tick.goals import ControlCommand
from susano_ai.tick.script import ScenarioScript

NAN = math.nan


def _settled(robot: int, x: float, y: float, settled: bool = True) -> Decision:
    return Decision(
        robot,
        x,
        y,
        0.0,
        -1,
        0,
        NAN,
        NAN,
        False,
        0.0,
        math.inf,
        3.0,
        0.0,
        0.0,
        0.0,
        BodyVelocity(0.0, 0.0, 0.0),
        settled,
    )


SCENARIO = {
    "field": "div-a-2026",
    "robots": [
        {
            "id": 1,
            "start": [0, 0],
            "target": [1000, 0],
            "waypoints": [[0, 1000], [500, 500]],
            "target_theta": 1.5,
        },
        {
            "id": 2,
            "start": [0, -1000],
            "target": [-1000, -1000],
            "schedule": [[2.0, 200, 200], [0.5, 100, 100]],
        },
    ],
}


def test_waypoints_then_target_and_timed_targets() -> None:
    sc = parse_scenario(SCENARIO, "test")
    script = ScenarioScript(sc)
    assert script.start() == [
        ControlCommand("goto", robot=1, x=0.0, y=1000.0, keeper=False),
        ControlCommand("goto", robot=2, x=-1000.0, y=-1000.0, theta=None, keeper=False),
    ]
    assert script.step(0.1, [_settled(1, 0, 1000, settled=False)]) == []
    assert script.step(0.2, [_settled(1, 0, 1000)]) == [
        ControlCommand("goto", robot=1, x=500.0, y=500.0, keeper=False)
    ]
    assert script.step(0.3, [_settled(1, 0, 1000)]) == []  # an old point settles nothing more
    # schedule entries are sorted: 0.5 s comes first
    assert script.step(0.6, [_settled(1, 500, 520)]) == [
        ControlCommand("goto", robot=1, x=1000.0, y=0.0, theta=1.5, keeper=False),
        ControlCommand("goto", robot=2, x=100.0, y=100.0, keeper=False),
    ]
    assert script.step(1.0, [_settled(1, 1000, 0)]) == []  # the target is the last point
    assert script.step(2.5, []) == [ControlCommand("goto", robot=2, x=200.0, y=200.0, keeper=False)]


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        ({"waypoints": [[0, "a"]]}, "waypoints"),
        ({"schedule": [[1.0, 2.0]]}, "expected \\[t_s, x, y\\]"),
        ({"schedule": [[-1.0, 2.0, 3.0]]}, "not in \\[0, 3600\\]"),
        ({"schedule": "soon"}, "schedule"),
    ],
)
def test_bad_scripts_name_the_key(robot: dict[str, object], message: str) -> None:
    data = {"robots": [{"id": 1, "start": [0, 0], "target": [1, 1], **robot}]}
    with pytest.raises(ConfigError, match=message):
        parse_scenario(data, "bad.toml")
