"""Goal sources and their precedence; control requests validated before they reach the tick."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from susano_ai.planner.types import Goal
from susano_ai.tick.goals import (
    ControlCommand,
    ControlParseError,
    GoalBook,
    formation_keys,
    parse_control,
)


def test_precedence_halt_live_scenario_formation() -> None:
    book = GoalBook(
        {"running": ((100.0, 0.0), (200.0, 0.0), (300.0, 0.0)), "stop": ((-1.0, -1.0),)},
        scenario_targets={2: Goal(5.0, 5.0)},
        keeper_id=1,
    )
    goals = book.goals([1, 2, 3], "running")
    assert goals[1] == Goal(100.0, 0.0, None, keeper=True)
    assert goals[2] == Goal(5.0, 5.0)
    assert goals[3] == Goal(300.0, 0.0)
    assert set(book.goals([1, 2, 3], "stop")) == {1, 2}  # one stop spot; robot 3 holds still
    book.apply(ControlCommand("goto", robot=3, x=7.0, y=8.0, theta=0.5))
    assert book.goals([1, 2, 3], "stop")[3] == Goal(7.0, 8.0, 0.5)
    book.apply(ControlCommand("halt"))
    assert book.goals([1, 2, 3], "running") == {}
    book.apply(ControlCommand("goto", robot=2, x=1.0, y=2.0))  # kept, but the halt holds
    book.apply(ControlCommand("release", robot=1))
    book.apply(ControlCommand("status"))
    assert book.halted and book.goals([1, 2, 3], "running") == {}
    book.apply(ControlCommand("resume"))
    assert book.goals([1, 2, 3], "running")[2] == Goal(1.0, 2.0)
    book.apply(ControlCommand("release", robot=3))
    assert book.goals([1, 2, 3], "running")[3] == Goal(300.0, 0.0)


def test_formation_keys_finest_first() -> None:
    assert formation_keys("running") == ("running",)
    assert formation_keys("kickoff_theirs_prepare") == (
        "kickoff_theirs_prepare",
        "kickoff_theirs",
        "kickoff",
    )
    assert formation_keys("free_kick_ours") == ("free_kick_ours", "free_kick")
    assert formation_keys("placement_theirs") == ("placement_theirs", "placement", "stop")


def test_ball_relative_formations_leave_the_keeper_at_its_spot() -> None:
    book = GoalBook(
        {"default": ((-5000.0, 0.0), (-3000.0, 0.0)), "stop": ((-700.0, 0.0), (0.0, 700.0))},
        keeper_id=0,
        ball_relative=("stop",),
    )
    goals = book.goals([0, 1, 2], "stop", ball=(1000.0, 500.0))
    assert goals[0] == Goal(-5000.0, 0.0, None, keeper=True)
    assert (goals[1].x, goals[1].y) == (300.0, 500.0)
    assert (goals[2].x, goals[2].y) == (1000.0, 1200.0)
    absolute = book.goals([0, 1, 2], "running", ball=(1000.0, 500.0))
    assert (absolute[1].x, absolute[1].y) == (-3000.0, 0.0)


@pytest.mark.parametrize(
    ("request_", "reason"),
    [
        ([], "JSON object"),
        ({"cmd": "fly"}, "unknown cmd"),
        ({"cmd": "goto", "robot": 16, "x": 0, "y": 0}, "robot must be"),
        ({"cmd": "goto", "robot": True, "x": 0, "y": 0}, "robot must be"),
        ({"cmd": "goto", "robot": 1, "x": float("nan"), "y": 0}, "x must be"),
        ({"cmd": "goto", "robot": 1, "x": 0}, "y must be"),
        ({"cmd": "goto", "robot": 1, "x": 0, "y": 0, "theta": "up"}, "theta must be"),
    ],
)
def test_bad_requests_are_refused_with_a_reason(request_: object, reason: str) -> None:
    with pytest.raises(ControlParseError, match=reason):
        parse_control(request_)


@given(st.dictionaries(st.sampled_from(["cmd", "robot", "x", "y", "theta"]), st.from_type(object)))
def test_parse_control_never_lets_garbage_through(obj: dict[str, object]) -> None:
    try:
        cmd = parse_control(obj)
    except ControlParseError:
        return
    assert cmd.verb in ("goto", "release", "halt", "resume", "status")
    if cmd.verb == "goto":
        assert 0 <= cmd.robot <= 15 and math.isfinite(cmd.x) and math.isfinite(cmd.y)


def test_a_goto_may_say_who_is_keeper() -> None:
    book = GoalBook({}, keeper_id=0)
    book.apply(parse_control({"cmd": "goto", "robot": 0, "x": 1, "y": 2, "keeper": False}))
    book.apply(parse_control({"cmd": "goto", "robot": 5, "x": 1, "y": 2}))
    goals = book.goals([0, 5], "running")
    assert goals[0].keeper is False and goals[5].keeper is False
    book.apply(parse_control({"cmd": "goto", "robot": 0, "x": 1, "y": 2}))
    assert book.goals([0], "running")[0].keeper is True
    with pytest.raises(ControlParseError, match="keeper"):
        parse_control({"cmd": "goto", "robot": 0, "x": 1, "y": 2, "keeper": 1})
    cmd = parse_control({"cmd": "goto", "robot": 3, "x": 1, "y": 2, "keeper": True})
    assert parse_control(cmd.to_json()) == cmd
