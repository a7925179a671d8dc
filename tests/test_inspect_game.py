"""``susano-ai inspect`` on a recording with the game layer's data (issue 16, due with issue 13):
the referee's game events, goals, score, fouls and cards, the play layer's roles, skills and
kicks; and the parts a short ``sim`` run does not show: link outages, rejections by reason,
losses before the decoder, time on target. The file is written here with the real recorder,
and every expected number is counted from what was written; a few seconds of a real
``sim --match`` check that the simulator's game controller's events get there too."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from susano_ai.cli import main
from susano_ai.radio.types import LinkStatus
from susano_ai.recording.writer import Recorder
from susano_ai.referee import TeamValues, encode_referee
from susano_ai.tick.record import TOPIC_REFEREE, RobotIntent, TickRecord

sys.path.insert(0, str(Path(__file__).parent))
from test_recording import make_tick, rec_settings

TICKS = 100
PERIOD_S = 0.016
# (first tick, status message, blue score, yellow score, yellow fouls, yellow cards)
REFEREE = [
    (0, "", 0, 0, 0, 0),
    (10, "NORMAL_FIRST_HALF", 0, 0, 0, 0),
    (30, "BOT_CRASH_UNIQUE yellow yellow 4 blue 2", 0, 0, 1, 0),
    (50, "GOAL blue", 1, 0, 1, 0),
    (70, "BOT_TOO_FAST_IN_STOP yellow yellow 1", 1, 0, 3, 1),
    (90, "GOAL yellow", 1, 1, 3, 1),
]


def _referee_at(i: int) -> bytes:
    _, status, blue, yellow, fouls, cards = [r for r in REFEREE if r[0] <= i][-1]
    return encode_referee(
        "FORCE_START" if i >= 10 else "STOP",
        blue=TeamValues("blue", score=blue),
        yellow=TeamValues("yellow", score=yellow, foul_counter=fouls, yellow_cards=cards),
        status_message=status or None,
    )


def _intents(i: int) -> tuple[RobotIntent, ...]:
    """Robot 0 the keeper throughout; robot 1 supporter for 40 ticks, then attacker, asking for
    a kick at ticks 60-64 and 80-81 (two kicks) and a chip at 90 (one chip)."""
    kick = 4.0 if 60 <= i < 65 or 80 <= i < 82 else 0.0
    chip = 2.0 if i == 90 else 0.0
    role, skill = ("supporter", "support") if i < 40 else ("attacker", "get_ball")
    return (
        RobotIntent(0, "keeper", "keeper", "guard", -5500.0, 0.0),
        RobotIntent(1, role, skill, "approach", 0.0, 0.0, kick=kick, chip=chip),
    )


def _tick(i: int) -> TickRecord:
    base = make_tick(i, robots=2)
    state = "reopening" if 40 <= i < 55 else "open"  # the link down for 15 ticks
    link = LinkStatus("xbee", state, {"sent": i, "tx_ok": i - 1 if i else 0, "tx_no_ack": 2})
    counts = {
        "late_ticks": 0,
        "vision_rejected.outside_field": 3,
        "vision.rejected_sender": 5,
        "vision.kernel_dropped": 0,
        "referee_rejected.implausible_time": 1,
    }
    decisions = base.decisions
    if i >= 80:  # robot 1's target where it is: on target for the last 20 ticks
        assert base.world is not None
        me = base.world.own[1]
        decisions = (decisions[0], dataclasses.replace(decisions[1], target_x=me.x, target_y=me.y))
    game = "stop" if i < 10 else "running"
    return dataclasses.replace(
        base,
        link=link,
        counts=counts,
        decisions=decisions,
        game_state=game,
        intents=_intents(i),
        referee_command="FORCE_START" if i >= 10 else "STOP",
    )


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("game") / "match.mcap"
    rec = Recorder(path, rec_settings(path.parent, scene_hz=0.0), config={"n": 1})
    rec.start()
    for i in range(TICKS):
        t = _tick(i)
        if i % 5 == 0:  # a referee packet every 5 ticks, received just before the tick
            rec.record_datagram(TOPIC_REFEREE, t.t_ns - 1000, _referee_at(i), "127.0.0.1:10003")
        rec.record_tick(t)
    rec.close()
    return path


def _s(tick: int) -> float:
    """A tick's time as inspect gives it: s from the first tick, to the ms."""
    return round(tick * PERIOD_S, 3)


def _inspect(path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> str:
    capsys.readouterr()
    assert main(["inspect", str(path), *extra]) == 0
    return capsys.readouterr().out


def _json(path: Path, capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    return json.loads(_inspect(path, capsys, "--json"))  # type: ignore[no-any-return]


def test_game_events_goals_score_and_cards(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ref = _json(recording, capsys)["referee"]
    assert ref["packets"] == TICKS // 5
    # each new status message once, at the first packet that carried it (1 us before its tick)
    assert ref["events"] == [[_s(i), status] for i, status, *_ in REFEREE if status]
    assert ref["goals"] == [[_s(50), "blue", 1, 0], [_s(90), "yellow", 1, 1]]
    assert ref["score"] == {"blue": 1, "yellow": 1}
    assert ref["teams"]["yellow"]["fouls"] == 3 and ref["teams"]["yellow"]["yellow_cards"] == 1
    assert ref["teams"]["blue"]["fouls"] == 0
    assert [c for _t, c in ref["commands"]] == ["STOP", "FORCE_START"]
    assert ref["rejections"] == {"implausible_time": 1}
    text = _inspect(recording, capsys)
    assert "events: NORMAL_FIRST_HALF at 0.2 s, BOT_CRASH_UNIQUE yellow" in text
    assert "goals: blue at 0.8 s (1:0), yellow at 1.4 s (1:1)" in text
    assert "score blue 1 : yellow 1" in text
    assert "yellow: fouls 3, yellow cards 1, red cards 0" in text


def test_roles_skills_and_kicks_of_the_play_layer(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    got = _json(recording, capsys)
    play = got["play"]
    assert play["kicks"] == 2 and play["chips"] == 1
    keeper, attacker = play["robots"]["0"], play["robots"]["1"]
    assert keeper["roles"] == {"keeper": pytest.approx(TICKS * PERIOD_S)}
    assert attacker["roles"] == {
        "attacker": pytest.approx(60 * PERIOD_S),
        "supporter": pytest.approx(40 * PERIOD_S),
    }
    assert attacker["skills"] == {
        "get_ball": pytest.approx(60 * PERIOD_S),
        "support": pytest.approx(40 * PERIOD_S),
    }
    assert (attacker["kicks"], attacker["chips"], keeper["kicks"]) == (2, 1, 0)
    assert got["game_states"]["changes"] == [[0.0, "stop"], [_s(10), "running"]]
    text = _inspect(recording, capsys)
    assert "play: 2 kicks and 1 chips asked for" in text
    assert "robot 1: roles attacker 1.0 s, supporter 0.6 s" in text


def test_outages_rejections_losses_and_time_on_target(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    got = _json(recording, capsys)
    radio = got["radio"]
    assert radio["outages"] == [[_s(40), _s(55), "reopening"]]
    assert radio["tx_status"] == {"tx_no_ack": 2, "tx_ok": TICKS - 2}
    assert radio["frames"] == TICKS
    assert got["vision"]["rejections"] == {"outside_field": 3}
    assert got["vision"]["dropped"] == {"rejected_sender": 5}
    robots = got["robots"]
    assert robots["1"]["on_target_s"] == pytest.approx(20 * PERIOD_S)
    assert robots["0"]["on_target_s"] == 0.0
    text = _inspect(recording, capsys)
    assert "link reopening from 0.6 s to 0.9 s" in text
    assert "rejected: outside_field 3" in text and "not decoded: rejected_sender 5" in text


def test_a_replays_output_says_whose_lateness_it_shows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "replayed.mcap"
    rec = Recorder(path, rec_settings(tmp_path, scene_hz=0.0), config={"n": 1}, label="replay")
    rec.start()
    for i in range(10):
        rec.record_tick(make_tick(i, robots=1))
    rec.close()
    got = _json(path, capsys)
    assert got["label"] == "replay" and got["start_time"]
    text = _inspect(path, capsys)
    assert "run replay, started " in text
    assert "a replay's output: the lateness is the replayed recording's" in text


def test_a_real_sim_match(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A few seconds of ``sim --match``: the simulator's game controller's commands and game
    events reach the recording, and inspect reports them with the play layer's roles."""
    from sim_cli import recording_of, sim_command

    from susano_ai.vision.multicast import free_udp_port

    cmd = sim_command(
        tmp_path, "--match", "--duration", "4",
        "--set", f"referee.port={free_udp_port()}",
        "--set", "match.stop_s=0.5", "--set", "match.prepare_s=0.5",
    )  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr.decode()[-2000:]
    got = _json(recording_of(tmp_path), capsys)
    ref = got["referee"]
    commands = [c for _t, c in ref["commands"]]
    assert commands[:3] == ["STOP", "PREPARE_KICKOFF_BLUE", "NORMAL_START"]
    assert [e for _t, e in ref["events"]][:1] == ["NORMAL_FIRST_HALF"]
    assert ref["score"] == {"blue": 0, "yellow": 0} or ref["goals"]
    assert set(ref["teams"]) == {"blue", "yellow"}
    play = got["play"]
    roles = {role for r in play["robots"].values() for role in r["roles"]}
    assert "keeper" in roles and len(roles) >= 2
