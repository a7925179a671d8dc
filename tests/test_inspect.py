"""``susano-ai inspect``: on a short ``sim`` run its numbers are the ones read from the MCAP
itself (with plain ``mcap``, not the project's reader); on a league log written here, the right
counts. The same ``sim`` run also shows the terminal rules of issue 16 for a piped run."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from susano_ai.cli import main
from susano_ai.commands.inspect import top_speed
from susano_ai.logfile import TYPE_REFEREE_2013, TYPE_VISION_2010, TYPE_VISION_2014, LogWriter
from susano_ai.proto import ssl_vision_wrapper_pb2 as wrap_pb
from susano_ai.referee import TeamValues, encode_referee

sys.path.insert(0, str(Path(__file__).parent))
from sim_cli import recording_of, sim_command
from test_replay_cli import FRAME_NS, T0, vision_packet


class SimRun:
    def __init__(self, tmp: Path) -> None:
        env = dict(os.environ, SUSANO_AI_DEV="./dev run")
        env.pop("NO_COLOR", None)
        cmd = sim_command(tmp, "--duration", "2", "--until-reached")
        done = subprocess.run(
            cmd, capture_output=True, timeout=120, check=False, env=env, stdin=subprocess.DEVNULL
        )
        self.returncode = done.returncode
        self.stdout = done.stdout
        self.stderr = done.stderr
        self.path = recording_of(tmp)


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory: pytest.TempPathFactory) -> SimRun:
    return SimRun(tmp_path_factory.mktemp("sim"))


def _inspect(capsys: pytest.CaptureFixture[str], path: Path) -> dict[str, object]:
    capsys.readouterr()
    assert main(["inspect", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr().out)  # type: ignore[no-any-return]


def _from_mcap(path: Path) -> dict[str, object]:
    """The facts, read with the mcap library and the stored schemas only."""
    ticks = []
    cams: Counter[int] = Counter()
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages(topics=["/tick", "/vision/raw"]):
            if channel.topic == "/tick":
                ticks.append(msg)
            else:
                packet = wrap_pb.SSL_WrapperPacket.FromString(msg.data)
                if packet.HasField("detection"):
                    cams[packet.detection.camera_id] += 1
    ticks.sort(key=lambda t: t.tick)
    lateness = sorted(t.lateness_ns for t in ticks)
    dist: dict[int, float] = {}
    speeds: dict[int, list[float]] = {}
    last: dict[int, tuple[float, float]] = {}
    for t in ticks:
        if not t.HasField("world"):
            continue
        for r in t.world.own:
            if r.id in last:
                dist[r.id] = dist.get(r.id, 0.0) + math.dist(last[r.id], (r.x, r.y))
            last[r.id] = (r.x, r.y)
            speeds.setdefault(r.id, []).append(math.hypot(r.vx, r.vy))
    safety = []
    for t in ticks:
        if not safety or safety[-1] != t.safety:
            safety.append(t.safety)
    return {
        "ticks": len(ticks),
        "duration_s": (ticks[-1].t_ns - ticks[0].t_ns) / 1e9,
        "late": ticks[-1].counts["late_ticks"],
        "missed": ticks[-1].counts["missed_ticks"],
        "lateness_max_us": lateness[-1] / 1e3,
        "frames": sum(len(t.radio_frames) for t in ticks),
        "tx_ok": ticks[-1].link.counters["tx_ok"],
        "cams": cams,
        "safety": safety,
        "dist": dist,
        "speeds": speeds,
    }


def test_inspect_json_matches_the_mcap(sim_run: SimRun, capsys: pytest.CaptureFixture[str]) -> None:
    got = _inspect(capsys, sim_run.path)
    want = _from_mcap(sim_run.path)
    ticks = got["ticks"]
    assert isinstance(ticks, dict)
    assert ticks["count"] == want["ticks"] > 60
    assert ticks["late"] == want["late"] and ticks["missed"] == want["missed"]
    assert ticks["lateness"]["max_us"] == pytest.approx(want["lateness_max_us"], abs=0.1)
    assert got["duration_s"] == pytest.approx(want["duration_s"], abs=0.001)
    vision = got["vision"]
    assert isinstance(vision, dict)
    cams = want["cams"]
    assert isinstance(cams, Counter) and len(cams) == 4
    assert {int(c): v["packets"] for c, v in vision["cameras"].items()} == dict(cams)
    for v in vision["cameras"].values():
        assert 50 < v["rate_hz"] < 70  # the simulator's 60 Hz cameras
    radio = got["radio"]
    assert isinstance(radio, dict)
    assert radio["frames"] == want["frames"] > 0
    assert radio["tx_status"]["tx_ok"] == want["tx_ok"]
    assert radio["outages"] == []
    safety = got["safety"]
    assert isinstance(safety, dict)
    assert [v for _t, v in safety["changes"]] == want["safety"]
    robots = got["robots"]
    assert isinstance(robots, dict) and set(robots) == {"1", "2", "3", "4"}
    dist, speeds = want["dist"], want["speeds"]
    assert isinstance(dist, dict) and isinstance(speeds, dict)
    for rid, r in robots.items():
        assert r["distance_m"] == pytest.approx(dist[int(rid)] / 1000, abs=0.002)
        assert r["top_speed"] == pytest.approx(top_speed(speeds[int(rid)]), abs=0.001)
        assert r["top_speed"] <= r["top_speed_one_frame"]
        assert 0 < r["top_speed"] < 3.5
    assert set(got["stages"]) >= {"ingest", "plan", "encode", "send"}  # type: ignore[arg-type]
    # and for a person
    capsys.readouterr()
    assert main(["inspect", str(sim_run.path)]) == 0
    text = capsys.readouterr().out
    assert f"ticks {want['ticks']} " in text and "camera 3:" in text and "robot 4:" in text


def test_top_speed_ignores_a_one_frame_spike() -> None:
    speeds = [1.0] * 10 + [4.2] + [3.0] * 5 + [1.0] * 10
    assert top_speed(speeds) == 3.0
    assert top_speed([2.0, 9.0]) == 2.0 and top_speed([]) == 0.0


def test_inspect_a_league_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "match.log"
    commands = ["HALT", "STOP", "FORCE_START"]
    with LogWriter(log) as w:
        n = 0
        for i in range(120):  # 2 s: camera 0 every frame, camera 1 every other frame
            t = T0 + i * FRAME_NS
            w.write(t, TYPE_VISION_2014, vision_packet(t, n, camera=0))
            n += 1
            if i % 2:
                w.write(t, TYPE_VISION_2014, vision_packet(t, n, camera=1))
                n += 1
            if i % 6 == 0:
                blue = TeamValues("blue", score=2 if i >= 60 else 1)
                packet = encode_referee(commands[min(i // 40, 2)], blue=blue)
                w.write(t, TYPE_REFEREE_2013, packet)
        for i in range(5):
            w.write(T0 + i, TYPE_VISION_2010, b"\x00")
    got = _inspect(capsys, log)
    assert got["kind"] == "league_log" and got["complete"] is True
    assert got["records"] == 120 + 60 + 20 + 5
    assert got["record_types"] == {"referee_2013": 20, "vision_2010": 5, "vision_2014": 180}
    assert got["duration_s"] == pytest.approx(119 * FRAME_NS / 1e9, abs=0.001)
    vision = got["vision"]
    assert isinstance(vision, dict)
    assert {c: v["packets"] for c, v in vision["cameras"].items()} == {"0": 120, "1": 60}
    assert vision["cameras"]["0"]["rate_hz"] == pytest.approx(60.0, abs=0.1)
    assert vision["cameras"]["1"]["rate_hz"] == pytest.approx(30.0, abs=0.6)
    referee = got["referee"]
    assert isinstance(referee, dict)
    assert referee["packets"] == 20
    assert [c for _t, c in referee["commands"]] == commands
    assert referee["score"] == {"blue": 2, "yellow": 0}


def test_inspect_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["inspect", str(tmp_path / "missing.mcap")]) == 2
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not mcap")
    assert main(["inspect", str(junk)]) == 2
    assert "susano-ai inspect:" in capsys.readouterr().err


def test_a_piped_sim_has_no_escape_codes(sim_run: SimRun) -> None:
    both = sim_run.stdout + sim_run.stderr
    assert b"tick " in sim_run.stdout  # the progress lines are there, one per line
    assert b"\x1b" not in both and b"\r" not in both


def test_sim_hints_and_exit_status(sim_run: SimRun) -> None:
    out = sim_run.stdout.decode()
    # 2 s is too short for the default scenario: --until-reached says so by its exit status
    assert "NOT reached" in out
    assert sim_run.returncode == 1
    assert "not every robot reached" in sim_run.stderr.decode()
    # run under ./dev (which sets SUSANO_AI_DEV): the hints name ./dev run
    assert f"replay it:  ./dev run replay {sim_run.path}" in out
    assert f"inspect it: ./dev run inspect {sim_run.path}" in out
    assert out.rstrip().splitlines()[-4] == f"recording: {sim_run.path}"  # at the end too
