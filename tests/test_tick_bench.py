"""The tick benchmark runs end to end (its numbers are reported, never asserted)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from susano_ai.bench.tick import _OsWaits
from susano_ai.cli import main

HAS_SCHEDSTAT = Path("/proc/self/schedstat").exists() and Path("/proc/stat").exists()


def test_tick_bench_reports_lateness_stages_and_the_os_waits(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["bench", "tick", "--seconds", "0.3", "--runs", "1", "--record", "--json"]
    assert main([*argv, "--profile", "--top", "5"]) == 0
    report = json.loads(capsys.readouterr().out)
    floor, run, summary = report["machine"], report["runs"][0], report["summary"]["adaptive spin"]
    assert floor["seconds"] == 0.3 and floor["gaps_over_1ms"] >= 0
    assert report["ticks"] == run["ticks"] and report["goals"] == "formation"
    assert 0 < report["p50_ms"] <= report["p99_ms"] <= report["max_ms"]
    assert set(report["stage_p50_us"]) >= {"ingest", "predict", "plan", "encode", "tick"}
    assert len(report["profile"]) == 5 and report["profile"][0]["own_us_per_tick"] > 0
    passes = run["gc_between_ticks"]["collections"]
    assert len(passes) == 3 and min(passes) >= 0
    assert run["ticks"] >= 15 and run["robots_planned"] == 11
    assert set(run["stages_us"]) >= {"ingest", "predict", "plan", "encode", "tick"}
    assert run["lateness_us"]["p50"] <= run["lateness_us"]["p99"] <= run["lateness_us"]["max"]
    if HAS_SCHEDSTAT:
        waits = run["os_waits"]
        assert waits["runqueue_ms"] >= 0 and waits["steal_ms"] >= 0
        assert 0 <= waits["stalls_explained"] <= run["stalls_over_1ms"]
        assert summary["stalls_explained"] == waits["stalls_explained"]
    assert summary["stalls_over_1ms"] == run["stalls_over_1ms"]


@pytest.mark.skipif(not HAS_SCHEDSTAT, reason="this kernel does not tell run-queue wait")
def test_os_waits_only_grow() -> None:
    probe = _OsWaits()
    try:
        first = probe.sample()
        sum(range(200_000))  # some CPU time between the samples
        second = probe.sample()
    finally:
        probe.close()
    assert first is not None and second is not None
    assert all(b >= a for a, b in zip(first, second, strict=True))


def test_tick_bench_refuses_a_run_of_no_length(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "tick", "--seconds", "0"]) == 2
    assert "--seconds must be positive" in capsys.readouterr().out


def test_tick_bench_with_the_automatic_garbage_collector(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["bench", "tick", "--seconds", "0.2", "--runs", "1", "--json", "--goals", "idle"]
    assert main([*argv, "--set", "tick.gc_between_ticks=false"]) == 0
    report = json.loads(capsys.readouterr().out)
    run = report["runs"][0]
    assert run["gc_between_ticks"] is None and run["ticks"] >= 10
    assert report["goals"] == "idle" and run["robots_planned"] == 11
