"""Times in a recording for Foxglove (issue 16): every message's ``log_time`` is Unix time (the
injected clock's times stay in the records, so replay is unchanged), a replay's output keeps
the original's Unix times, and the scene's entities carry a lifetime and the same timestamps."""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

from susano_ai.cli import main
from susano_ai.clock import ManualClock
from susano_ai.config import load_config
from susano_ai.proto import susano_record_pb2 as pb
from susano_ai.recording.reader import read_metadata, read_recording
from susano_ai.recording.writer import SCENE_LIFETIME_PERIODS, Recorder
from susano_ai.tick.record import TOPIC_SCENE, TOPIC_TICK, TOPIC_VISION

sys.path.insert(0, str(Path(__file__).parent))
from test_recording import make_tick, rec_settings

CLOCK_START = 1_000_000_000  # make_tick's first tick time: a monotonic clock's, not Unix


def _record(path: Path, ticks: int = 60) -> tuple[int, int]:
    """A recording on a manual clock; returns the Unix time bracket of its start."""
    clock = ManualClock(CLOCK_START)
    config = load_config(["sim"]).to_dict()
    rec = Recorder(path, rec_settings(path.parent, scene_hz=15.0), config=config, clock=clock)
    before = time.time_ns()
    rec.start()
    after = time.time_ns()
    for i in range(ticks):
        t = make_tick(i)
        rec.record_datagram(TOPIC_VISION, t.t_ns - 100, b"x" * 20)
        rec.record_tick(t)
    rec.close()
    return before, after


def _log_times(path: Path) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    with path.open("rb") as fh:
        for _schema, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(message.log_time)
            assert message.publish_time == message.log_time
    return out


def test_log_time_is_unix_time_and_the_records_keep_the_clock(tmp_path: Path) -> None:
    path = tmp_path / "live.mcap"
    before, after = _record(path)
    run = read_metadata(path)["susano-ai/run"]
    offset = int(run["log_time_offset_ns"])
    assert before - CLOCK_START <= offset <= after - CLOCK_START
    times = _log_times(path)
    got = read_recording(path)
    ticks = got.ticks()
    assert [t.t_ns for t in ticks] == [make_tick(i).t_ns for i in range(60)]  # the clock's
    assert times[TOPIC_TICK] == [t.t_ns + offset for t in ticks]
    year_2020 = 1_577_836_800 * 10**9
    assert all(t > year_2020 for topic in times.values() for t in topic)
    # the scene: timestamps on the same Unix time, a lifetime on every entity but the field
    scenes = [m for m in got.messages if m.topic == TOPIC_SCENE]
    assert len(scenes) >= 10
    for m in scenes:
        for ent in m.message.entities:
            assert ent.timestamp.ToNanoseconds() == m.log_time_ns
            if ent.id != "field":
                lifetime = ent.lifetime.ToNanoseconds()
                assert lifetime == SCENE_LIFETIME_PERIODS * int(1e9 / 15.0)


def test_a_replay_keeps_the_originals_unix_times(tmp_path: Path) -> None:
    path = tmp_path / "live.mcap"
    _record(path)
    out = tmp_path / "again.mcap"
    assert main(["replay", str(path), "--out", str(out)]) == 0
    assert _log_times(out)[TOPIC_TICK] == _log_times(path)[TOPIC_TICK]
    assert read_metadata(out)["susano-ai/run"]["label"] == "replay"


def test_the_foxglove_layout_opens_the_recording() -> None:
    layout = json.loads((Path(__file__).parent.parent / "docs/foxglove-layout.json").read_text())
    panels = layout["configById"]
    (three_d,) = [v for k, v in panels.items() if k.startswith("3D!")]
    assert three_d["followTf"] == "field" and three_d["topics"]["/scene"]["visible"]
    paths = [p["value"] for k, v in panels.items() if k.startswith("Plot!") for p in v["paths"]]
    assert "/tick.lateness_ns" in paths
    assert any(
        p.startswith("/tick.decisions[:]{robot_id==") and p.endswith(".speed") for p in paths
    )

    def ids(node: object) -> list[str]:
        if isinstance(node, str):
            return [node]
        assert isinstance(node, dict)
        return ids(node["first"]) + ids(node["second"])

    assert sorted(ids(layout["layout"])) == sorted(panels)  # every panel is placed
    # every plotted path names fields the recording's /tick schema has
    for path in paths:
        assert path.startswith("/tick.")
        descriptor = pb.TickRecord.DESCRIPTOR
        for part in re.sub(r"\[[^\]]*\]|\{[^}]*\}", "", path[len("/tick.") :]).split("."):
            assert part in descriptor.fields_by_name, f"{path}: no field {part!r}"
            field = descriptor.fields_by_name[part]
            descriptor = field.message_type if field.message_type is not None else descriptor
        for cond in re.findall(r"\{(\w+)==", path):
            assert cond in pb.Decision.DESCRIPTOR.fields_by_name
