"""Replaying a recording made before a setting existed, or with one since removed, says so
instead of just differing (or refusing the recording)."""

from __future__ import annotations

from pathlib import Path

import pytest

from susano_ai.cli import main
from susano_ai.config import load_config
from susano_ai.recording.writer import Recorder
from susano_ai.replay import recorded_config, settings_not_recorded, settings_removed

ROOT = Path(__file__).resolve().parents[1]


def _recording(
    tmp_path: Path, drop: list[tuple[str, str]], add: dict[str, object] | None = None
) -> Path:
    cfg = load_config([ROOT / "config" / "sim.toml"])
    stored = cfg.to_dict()
    for section, key in drop:
        del stored[section][key]
    for name, value in (add or {}).items():
        section, _, key = name.partition(".")
        if key:
            stored[section][key] = value
        else:
            stored[section] = value
    path = tmp_path / "old.mcap"
    r = Recorder(path, cfg.recording, config=stored)
    r.start()
    r.close()
    return path


def test_settings_added_since_the_recording_are_named(tmp_path: Path) -> None:
    path = _recording(tmp_path, [("planner", "predict_horizon_s"), ("tick", "gc_between_ticks")])
    missing = settings_not_recorded(path, recorded_config(path))
    assert missing == ["planner.predict_horizon_s", "tick.gc_between_ticks"]


def test_a_recording_of_todays_settings_names_none(tmp_path: Path) -> None:
    path = _recording(tmp_path, [])
    assert settings_not_recorded(path, recorded_config(path)) == []


def test_replay_notes_them(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _recording(tmp_path, [("planner", "predict_horizon_s")])
    assert main(["replay", str(path)]) == 0
    out = capsys.readouterr().out
    assert "no planner.predict_horizon_s: added since it was made" in out


def test_settings_removed_since_the_recording_are_left_out_and_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _recording(tmp_path, [], {"rules.stop_ball_ahead_s": 1.5, "gone": {"x": 1}})
    assert recorded_config(path).rules == load_config([ROOT / "config" / "sim.toml"]).rules
    assert settings_removed(path) == ["gone", "rules.stop_ball_ahead_s"]
    assert main(["replay", str(path)]) == 0
    out = capsys.readouterr().out
    assert "has gone, rules.stop_ball_ahead_s: removed since it was made, left out" in out
