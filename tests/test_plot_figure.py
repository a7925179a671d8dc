"""``susano-ai plot``'s field figure, checked by its matplotlib artists (not only that a PNG
exists): ids at each trace's start above everything, a line from each robot to its target,
R_CR / E_CR circles at the closest approach and round the virtual obstacles that blocked a
robot, the ball's trace, a zoom to where robots moved (``--field``: the whole field); no
lateness figure for a replay's output; help text that says opponents are yellow."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import pytest
from matplotlib.patches import Circle

from susano_ai.cli import build_parser, main
from susano_ai.commands.plot import (
    BALL_COLOR,
    OPPONENT_COLOR,
    TARGET_STEP_MM,
    collect,
    field_figure,
    virtual_obstacles_of,
)
from susano_ai.recording.writer import Recorder
from susano_ai.tick.record import RobotIntent, TickRecord
from susano_ai.world import BallState, RobotState

sys.path.insert(0, str(Path(__file__).parent))
from test_recording import make_tick, rec_settings

OPP = (-1500.0, 250.0)
TARGET = (-800.0, 0.0)


def _ticks(n: int = 100) -> list[TickRecord]:
    out = []
    for i in range(n):
        base = make_tick(i, robots=1)
        assert base.world is not None
        me = RobotState(5, -2000.0 + 10.0 * i, 0.0, 0.0, 0.6, 0.0, 0.0, base.t_ns)
        opp = RobotState(0, *OPP, 0.0)
        ball = BallState(1000.0 - 5.0 * i, 300.0, -0.3, 0.0, base.t_ns)
        world = dataclasses.replace(base.world, own=(me,), opponents=(opp,), ball=ball)
        d = dataclasses.replace(
            base.decisions[0], robot_id=5, target_x=TARGET[0], target_y=TARGET[1],
            blocker_id=-4 if 20 <= i < 30 else -1,
        )  # fmt: skip
        out.append(dataclasses.replace(base, world=world, decisions=(d,)))
    return out


def _circles(ax: object, centre: tuple[float, float]) -> set[float]:
    return {
        round(p.get_radius(), 3)
        for p in ax.patches  # type: ignore[attr-defined]
        if isinstance(p, Circle) and p.center == pytest.approx(centre)
    }


def test_the_field_figure_has_the_elements() -> None:
    data = collect(_ticks())
    fig = field_figure(data, "test")
    (ax, *_colorbar) = fig.axes
    # the id at the start of the trace, drawn above the target stars
    (label,) = [t for t in ax.texts if t.get_gid() == "id-5"]
    assert label.get_text() == "5" and label.xy == pytest.approx((-2000.0, 0.0))
    assert label.get_zorder() > max(line.get_zorder() for line in ax.lines)
    # a line from the robot to its target
    (to_target,) = [line for line in ax.lines if line.get_gid() == "to-target-5"]
    assert list(to_target.get_xdata()) == [-2000.0, TARGET[0]]
    # R_CR and E_CR round the opponent at the closest approach, and a line to it
    assert {250.0, 300.0} <= _circles(ax, OPP)
    (closest,) = [line for line in ax.lines if line.get_gid() == "closest-5"]
    assert closest.get_xdata()[1] == OPP[0]
    # the virtual obstacle that blocked the robot (id -4: opponent area, +y corner), and only it
    (virtual,) = virtual_obstacles_of(data, {-4})
    assert {250.0, 300.0} <= _circles(ax, virtual)
    (other,) = virtual_obstacles_of(data, {-5})
    assert not _circles(ax, other)
    # the ball's trace
    (ball,) = [line for line in ax.lines if line.get_label() == "ball"]
    assert len(ball.get_xdata()) == 100
    # zoomed: to what moved (and the circles drawn), not the whole field
    x0, x1 = ax.get_xlim()
    assert data.geometry is not None
    outer = data.geometry.outer_area()
    assert outer.x_min < x0 < -2000.0 and virtual[0] < x1 <= outer.x_max
    y0, y1 = ax.get_ylim()
    assert y1 - y0 < outer.y_max - outer.y_min
    whole = field_figure(data, "test", whole=True).axes[0]
    assert whole.get_xlim() == (outer.x_min, outer.x_max)


def test_no_lateness_figure_for_a_replay(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "replayed.mcap"
    rec = Recorder(
        path, rec_settings(tmp_path), config={"planner": {"r_cr": 200.0}}, label="replay"
    )
    rec.start()
    for t in _ticks(40):
        rec.record_tick(t)
    rec.close()
    out = tmp_path / "plots"
    assert main(["plot", str(path), "--out", str(out), "--dpi", "30", "--field"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["replayed-field.png", "replayed-speed.png"]
    assert "no lateness figure" in capsys.readouterr().out


def test_plot_help_says_opponents_are_yellow() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    text = " ".join(sub.choices["plot"].format_help().split())  # type: ignore[union-attr]
    assert "opponents yellow" in text and "grey" not in text
    assert "--field" in text


def test_kicks_are_marked_once_per_kick() -> None:
    ticks = _ticks(30)
    kicked = []
    for i, t in enumerate(ticks):
        kick = 4.0 if 10 <= i < 13 else 0.0  # one kick asked for three ticks
        chip = 2.0 if i == 20 else 0.0
        intent = RobotIntent(5, "attacker", "kick", "push", 0.0, 0.0, kick=kick, chip=chip)
        kicked.append(dataclasses.replace(t, intents=(intent,)))
    data = collect(kicked)
    assert [k[2] for k in data.kicks] == ["kick", "chip"]
    assert data.kicks[0][:2] == (-2000.0 + 100.0, 0.0)  # where the robot was at tick 10
    ax = field_figure(data, "kicks").axes[0]
    assert [line.get_label() for line in ax.lines].count("kick / chip") == 1
    markers = [line.get_marker() for line in ax.lines]
    assert "^" in markers and "v" in markers


def test_a_target_that_follows_the_ball_does_not_fill_the_picture() -> None:
    """The game layer moves a robot's target every tick: a star and a line again only once it
    moved TARGET_STEP_MM from the last one drawn (a scenario's few targets are each drawn)."""
    ticks = []
    for i, t in enumerate(_ticks(100)):
        d = dataclasses.replace(t.decisions[0], target_x=-800.0 + 10.0 * i)  # 10 mm a tick
        ticks.append(dataclasses.replace(t, decisions=(d,)))
    data = collect(ticks)
    assert TARGET_STEP_MM == 250.0  # so: every 26 ticks (260 mm), 4 of the 100 targets
    assert [x for x, _y in data.decisions[5].targets] == [-800.0, -540.0, -280.0, -20.0]
    ax = field_figure(data, "moving target").axes[0]
    assert len([line for line in ax.lines if line.get_gid() == "to-target-5"]) == 4
    # and the ball's trace is above the opponents' traces, in its own colour
    (ball,) = [line for line in ax.lines if line.get_label() == "ball"]
    assert ball.get_color() == BALL_COLOR != OPPONENT_COLOR
    opponents = [line for line in ax.lines if line.get_color() == OPPONENT_COLOR]
    assert opponents and ball.get_zorder() > max(line.get_zorder() for line in opponents)
