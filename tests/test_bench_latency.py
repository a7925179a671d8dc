"""The benchmarks of the tick's cost run end to end: bench latency (the daemon here, loopback
vision and an emulated XBee in a second process), bench replay and bench all. Their numbers are
reported, never asserted, apart from what must hold on any machine."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from susano_ai.cli import main

LATENCY_KEYS = {
    "vision_to_radio_p50_ms",
    "vision_to_radio_p99_ms",
    "lateness_p50_ms",
    "lateness_p99_ms",
    "lateness_max_ms",
    "cpu_percent",
}


def test_replay_bench_replays_its_own_recording_identically(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["bench", "replay", "--seconds", "0.5", "--runs", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["identical"] is True and report["ticks"] == 31
    assert report["ticks_per_s"] > 0 and report["x_realtime"] > 0


def test_replay_bench_refuses_a_missing_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "replay", str(tmp_path / "none.mcap")]) == 2
    assert "no such recording" in capsys.readouterr().out


def test_bench_all_writes_every_result_and_the_machine(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bench.json"
    argv = ["bench", "all", "--json", str(out), "--seconds", "0.3", "--runs", "1"]
    assert main([*argv, "--replay-seconds", "0.3"]) == 0
    report = json.loads(out.read_text())
    assert report["machine"]["cores"] >= 1 and report["machine"]["python"]
    assert isinstance(report["machine"]["compiled"], list)
    assert {"ticks", "p50_ms", "p99_ms", "max_ms", "stage_p50_us"} <= set(report["tick"])
    for name in ("latency", "latency_load"):
        lat = report[name]
        assert set(lat) >= LATENCY_KEYS and lat["load"] is (name == "latency_load")
        assert lat["robots"] == 11 and lat["ticks_sent"] > 0 and lat["datagrams"] > 0
        assert 0 < lat["vision_to_radio_p50_ms"] <= lat["vision_to_radio_p99_ms"]
        assert 0 <= lat["lateness_p50_ms"] <= lat["lateness_p99_ms"] <= lat["lateness_max_ms"]
        assert lat["cpu_percent"] > 0
    assert {"ticks_per_s", "x_realtime"} <= set(report["replay"])
    assert "| whole tick p50" in capsys.readouterr().out
