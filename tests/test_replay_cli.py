"""``susano-ai replay`` as a user meets it: bad input, nothing to replay, gaps, Ctrl-C, --force."""

from __future__ import annotations

import dataclasses
import json
import os
import pty
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from susano_ai.cli import main
from susano_ai.logfile import TYPE_TRACKER_2020, TYPE_VISION_2010, TYPE_VISION_2014, LogWriter
from susano_ai.recording.reader import scan
from susano_ai.tick.record import TickRecord
from susano_ai.vision.codec import encode_detection
from susano_ai.vision.frames import CameraFrame, DetectedRobot

sys.path.insert(0, str(Path(__file__).parent))

T0 = 1_700_000_000 * 10**9  # a league log's times are Unix ns
FRAME_NS = 16_666_667


def vision_packet(t_ns: int, n: int, camera: int = 0) -> bytes:
    robot = DetectedRobot(id=1, x=-1000.0 + 0.02 * n, y=0.0, orientation=0.0, confidence=0.9)
    frame = CameraFrame(camera, n, t_ns, t_ns, t_ns, (), (), (robot,))
    return encode_detection(frame)


def write_log(path: Path, bursts: list[tuple[int, int]]) -> int:
    """Vision packets at 60 Hz: ``(start_ns, count)`` per burst; returns how many."""
    n = 0
    with LogWriter(path) as log:
        for start, count in bursts:
            for i in range(count):
                t = start + i * FRAME_NS
                log.write(t, TYPE_VISION_2014, vision_packet(t, n))
                n += 1
    return n


def replay(args: list[str]) -> int:
    return main(["replay", *args])


def test_a_bad_log_file_writes_no_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "x.log"
    bad.write_bytes(b"this is not a log file at all" * 10)
    out = tmp_path / "out.mcap"
    assert replay([str(bad), "--config", "sim", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "neither an SSL log file" in err
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]
    # an SSL log header with a wrong version fails while reading: still no output
    wrong = tmp_path / "v9.log"
    wrong.write_bytes(b"SSL_LOG_FILE" + (9).to_bytes(4, "big"))
    assert replay([str(wrong), "--config", "sim", "--out", str(out)]) == 2
    assert "version 9" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "out.mcap.partial").exists()


def test_only_unknown_record_types_is_said_and_not_exit_0(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "old.log"
    with LogWriter(log) as w:
        for i in range(30):
            w.write(T0 + i * FRAME_NS, TYPE_VISION_2010, b"\x01\x02")
        for i in range(7):
            w.write(T0 + i * FRAME_NS, TYPE_TRACKER_2020, b"\x03")
    out = tmp_path / "out.mcap"
    assert replay([str(log), "--config", "sim", "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "30 records of type vision_2010" in text
    assert "7 records of type tracker_2020" in text
    assert "nothing to replay" in text
    assert not out.exists() and not (tmp_path / "out.mcap.partial").exists()
    assert replay([str(log), "--config", "sim", "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["skipped_types"] == {"tracker_2020": 7, "vision_2010": 30}
    assert summary["packets"] == 0 and summary["ticks"] == 0


def test_a_long_gap_is_skipped_not_ticked_through(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "gap.log"
    second = T0 + 600 * 10**9  # 600 s later
    packets = write_log(log, [(T0, 60), (second, 60)])
    out = tmp_path / "gap.mcap"
    assert replay([str(log), "--config", "sim", "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["packets"] == packets == 120
    # 2 x 1 s of packets on a 16 ms grid: about 125 ticks, not the 37,500 of the gap
    assert 100 <= summary["ticks"] <= 140
    ((start, end),) = summary["gaps_s"]
    assert 598 < end - start < 601 and 599 < end < 601  # from the last tick to the next packet
    assert scan(out).topic_counts["/tick"] == summary["ticks"]
    assert summary["robots"] and summary["robots"][0]["id"] == 1
    # what this team AI would have commanded: never above the cap, never longer than ticked
    robot = summary["robots"][0]
    assert 0 < robot["commanded_top_speed"] <= 3.0
    assert 0 < robot["commanded_moving_s"] <= summary["ticks"] * 0.016 + 1e-9
    # the text form says it too
    assert replay([str(log), "--config", "sim", "--out", str(tmp_path / "b.mcap")]) == 0
    text = capsys.readouterr().out
    assert "gap: no packet for 599.0 s" in text
    assert f"robot 1: commanded up to {robot['commanded_top_speed']:.2f} m/s" in text


def test_force_replaces_an_existing_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "a.log"
    write_log(log, [(T0, 30)])
    out = tmp_path / "o.mcap"
    assert replay([str(log), "--config", "sim", "--out", str(out)]) == 0
    first = out.stat().st_ino
    capsys.readouterr()
    assert replay([str(log), "--config", "sim", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert out.stat().st_ino == first
    assert replay([str(log), "--config", "sim", "--out", str(out), "--force"]) == 0
    assert out.stat().st_ino != first and scan(out).complete
    assert "wrote" in capsys.readouterr().out
    # the input itself is never the output, even with --force
    again = out.read_bytes()
    assert replay([str(out), "--out", str(out), "--force"]) == 2
    assert "is the input" in capsys.readouterr().err
    assert out.read_bytes() == again


def test_ctrl_c_leaves_a_partial_output_named_so(tmp_path: Path) -> None:
    log = tmp_path / "long.log"
    write_log(log, [(T0, 60 * 600)])  # 10 minutes of one camera: far longer than the test
    out = tmp_path / "long.mcap"
    cmd = [sys.executable, "-m", "susano_ai", "replay", str(log), "--config", "sim"]
    master, slave = pty.openpty()  # a terminal: the progress line is shown there
    proc = subprocess.Popen(
        [*cmd, "--out", str(out)], stdin=subprocess.DEVNULL, stdout=slave, stderr=slave
    )
    os.close(slave)
    seen = b""
    try:
        while b"x real time" not in seen:  # the first progress line: ticks are being run
            ready, _, _ = select.select([master], [], [], 60)
            assert ready, f"no progress line: {seen!r}"
            seen += os.read(master, 4096)
        proc.send_signal(signal.SIGINT)
        while True:
            ready, _, _ = select.select([master], [], [], 60)
            assert ready
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            seen += chunk
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    kept = tmp_path / "long-partial.mcap"
    assert b"partial output" in seen and str(kept).encode() in seen.replace(b"\r\n", b"")
    assert not out.exists() and not (tmp_path / "long.mcap.partial").exists()
    report = scan(kept)
    assert report.complete and report.topic_counts.get("/tick", 0) > 0


def test_progress_is_not_shown_in_a_pipe(tmp_path: Path) -> None:
    log = tmp_path / "a.log"
    write_log(log, [(T0, 30)])
    cmd = [sys.executable, "-m", "susano_ai", "replay", str(log), "--config", "sim"]
    done = subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert done.returncode == 0
    assert b"real time" in done.stdout  # the summary says the speed
    assert b"\r" not in done.stdout + done.stderr and b"\x1b" not in done.stdout + done.stderr


def test_replay_json_of_a_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from test_recording_time import _record

    path = tmp_path / "live.mcap"
    _record(path, ticks=40)
    capsys.readouterr()
    assert replay([str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["kind"] == "mcap" and summary["ticks"] == 40
    assert 0 <= summary["identical"] <= 40 and summary["skipped_topics"] == {}
    # its datagrams are not vision packets: no world, no decisions, every tick differs
    assert summary["robots"] == [] and summary["identical"] == 0 and summary["differences"]


def _golden_recordings() -> list[Path]:
    here = Path(__file__).parent
    return sorted((here / "golden").rglob("*.mcap"))


def _two_targets() -> list[TickRecord]:
    """Robot 1 drives to (0, 0), settles, is sent on to (500, 0) and settles there; robot 2
    never gets there; an opponent beside the way."""
    from test_recording import make_tick

    out = []
    x = -800.0
    for i in range(160):
        base = make_tick(i, robots=2)
        assert base.world is not None
        goal = (0.0, 0.0) if i < 80 else (500.0, 0.0)
        step = max(-16.0, min(16.0, goal[0] - x))
        x += step
        me = dataclasses.replace(base.world.own[1], x=x, y=0.0, vx=step / 16.0, vy=0.0)
        other = dataclasses.replace(base.world.own[0], x=-3000.0, y=0.0, vx=0.3, vy=0.0)
        opp = dataclasses.replace(base.world.opponents[0], x=-400.0, y=300.0)
        world = dataclasses.replace(base.world, own=(other, me), opponents=(opp,))
        d0, d1 = base.decisions
        d1 = dataclasses.replace(d1, target_x=goal[0], target_y=goal[1])
        out.append(dataclasses.replace(base, world=world, decisions=(d0, d1)))
    return out


@pytest.mark.parametrize(
    "source", [*_golden_recordings(), "two-targets"], ids=lambda p: getattr(p, "name", p)
)
def test_the_running_summary_is_the_sim_summary(source: Path | str) -> None:
    """Replay's per-robot summary, built tick by tick without keeping the ticks, says what
    ``summarize`` (the ``sim`` summary, which reads every tick twice) and ``top_speed`` say."""
    import math

    from susano_ai.commands.inspect import top_speed
    from susano_ai.commands.replay import RobotSummary
    from susano_ai.recording.reader import iter_ticks
    from susano_ai.report import summarize

    ticks = list(iter_ticks(source)) if isinstance(source, Path) else _two_targets()
    running = RobotSummary()
    targets: dict[int, tuple[float, float]] = {}
    speeds: dict[int, list[float]] = {}
    for rec in ticks:
        running.add(rec)
        for d in rec.decisions:
            targets[d.robot_id] = (d.target_x, d.target_y)
        for r in rec.world.own if rec.world is not None else ():
            speeds.setdefault(r.id, []).append(math.hypot(r.vx, r.vy))
    want = summarize(ticks, targets)
    got = running.runs()
    assert [r.id for r in got] == [r.id for r in want] and got
    for g, w in zip(got, want, strict=True):
        assert (g.target, g.reached, g.sides, g.ttps) == (w.target, w.reached, w.sides, w.ttps)
        for name in ("time_s", "final_error_mm", "min_clearance_mm", "path_mm"):
            a, b = getattr(g, name), getattr(w, name)
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, abs=1e-6), name
        assert g.max_speed == top_speed(speeds[g.id])
    if source == "two-targets":  # reached its second target, once the first was reached too
        robot = got[1]
        assert robot.reached and robot.target == (500.0, 0.0) and 1.5 < robot.time_s < 2.6
        assert not got[0].reached
