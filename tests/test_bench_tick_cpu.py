"""``bench replay`` also reports the tick core's own CPU cost on the recording (``tick_cpu``).
Counts only: no timing is asserted."""

from __future__ import annotations

import json

import pytest

from susano_ai.cli import main


def test_replay_bench_reports_the_tick_cores_cpu_per_stage(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["bench", "replay", "--seconds", "0.5", "--runs", "1", "--json"]) == 0
    cost = json.loads(capsys.readouterr().out)["tick_cpu"]
    assert cost["ticks"] == 31
    assert 0 < cost["planned_ticks"] <= cost["ticks"]
    assert {"ingest", "predict", "plan", "encode"} <= set(cost["stage_us"])
    assert cost["step_us"] > 0 and all(v >= 0 for v in cost["stage_us"].values())
