"""A short soak: ``susano-ai bench soak`` runs the simulator and the daemon with the robots
moving the whole time, then reads the recording back. The one-hour figure is in
docs/service.md; here the same tool runs for 15 s."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

from susano_ai.bench.soak import Window, is_loss, scenario_toml, windows
from susano_ai.scenario import parse_scenario
from susano_ai.tick.record import TickRecord


def test_the_soak_scenario_keeps_every_robot_moving_for_the_whole_run() -> None:
    import tomllib

    scn = parse_scenario(tomllib.loads(scenario_toml(60.0, 5.0)), "soak")
    for robot in scn.robots:
        times = [t for t, _, _ in robot.schedule]
        assert times[0] <= 5.0 and times[-1] >= 3595.0
        assert all(b - a == 5.0 for a, b in itertools.pairwise(times))
    assert any(o.loop for o in scn.obstacles)


def test_windows_count_losses_as_increases() -> None:
    def rec(i: int, dropped: int) -> TickRecord:
        return TickRecord(
            tick=i,
            t_ns=i * 16_000_000,
            scheduled_ns=i * 16_000_000,
            lateness_ns=1000 * i,
            predict_ns=0,
            vision_age_ns=0,
            safety="ok",
            referee_command="",
            world=None,
            counts={"vision_queue_dropped": dropped, "gc_collections": i},
        )

    parts: list[Window] = list(windows([rec(i, i // 100) for i in range(250)], 1.6))
    assert [w.ticks for w in parts] == [100, 100, 50]
    reports = [w.report([], 1.6) for w in parts]
    assert [r["losses"].get("vision_queue_dropped", 0) for r in reports] == [0, 1, 1]
    assert is_loss("record_dropped") and not is_loss("gc_collections")


def test_a_short_soak_runs_clean(tmp_path: Path) -> None:
    out = tmp_path / "soak.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "susano_ai",
            "bench",
            "soak",
            "--minutes",
            "0.25",
            "--window-minutes",
            "0.1",
            "--sample-s",
            "1",
            "--leg-s",
            "3",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads(out.read_text())
    assert report["recording_complete"]
    assert report["ticks"] >= 0.5 * 15 / 0.016
    full = report["windows"][:-1]  # the last window is cut short by the end of the run
    assert len(full) >= 2 and all(w["distance_m"] > 2.0 for w in full)  # moving all along
    assert report["rss_mib_first"] is not None and report["rss_mib_last"] is not None
    assert not [k for k in report["losses"] if "record" in k]  # nothing lost on the way to disk
