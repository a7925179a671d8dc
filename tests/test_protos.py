"""The committed protobuf modules match proto/, and the wire numbers are the league's."""

from __future__ import annotations

import filecmp
import subprocess
import sys
from pathlib import Path

from susano_ai.proto import (
    grSim_Packet_pb2,
    ssl_gc_referee_message_pb2,
    ssl_simulation_robot_control_pb2,
    ssl_vision_wrapper_pb2,
)

ROOT = Path(__file__).resolve().parents[1]


def test_generated_modules_are_fresh(tmp_path: Path) -> None:
    out = tmp_path / "proto"
    subprocess.run(
        [sys.executable, str(ROOT / "tools" / "gen_protos.py"), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    committed = ROOT / "susano_ai" / "proto"
    fresh = sorted(p.name for p in out.iterdir() if p.suffix in (".py", ".pyi"))
    have = sorted(p.name for p in committed.iterdir() if p.suffix in (".py", ".pyi"))
    assert fresh == have, "run: .venv/bin/python tools/gen_protos.py"
    stale = [n for n in fresh if not filecmp.cmp(out / n, committed / n, shallow=False)]
    assert not stale, f"stale generated modules {stale}: run .venv/bin/python tools/gen_protos.py"


def test_wire_numbers_match_protocols() -> None:
    wrapper = ssl_vision_wrapper_pb2.SSL_WrapperPacket.DESCRIPTOR
    assert {f.name: f.number for f in wrapper.fields} == {
        "detection": 1,
        "geometry": 2,
        "source": 3,
    }
    det = wrapper.fields_by_name["detection"].message_type
    assert det.fields_by_name["t_capture_camera"].number == 8
    assert det.fields_by_name["robots_blue"].number == 7
    ref = ssl_gc_referee_message_pb2.Referee.DESCRIPTOR
    assert ref.fields_by_name["status_message"].number == 20
    assert ref.fields_by_name["current_action_time_remaining"].number == 15
    assert ssl_gc_referee_message_pb2.Referee.BALL_PLACEMENT_BLUE == 17
    move = ssl_simulation_robot_control_pb2.RobotMoveCommand.DESCRIPTOR
    assert [f.name for f in move.oneofs_by_name["command"].fields] == [
        "wheel_velocity",
        "local_velocity",
        "global_velocity",
    ]
    assert grSim_Packet_pb2.grSim_Packet.DESCRIPTOR.fields_by_name["replacement"].number == 2


def test_a_wrapper_round_trips() -> None:
    pkt = ssl_vision_wrapper_pb2.SSL_WrapperPacket()
    d = pkt.detection
    d.frame_number, d.t_capture, d.t_sent, d.camera_id = 7, 1.5, 1.6, 2
    r = d.robots_blue.add()
    r.confidence, r.robot_id, r.x, r.y, r.pixel_x, r.pixel_y = 0.9, 3, 100.0, -200.0, 0.0, 0.0
    back = ssl_vision_wrapper_pb2.SSL_WrapperPacket.FromString(pkt.SerializeToString())
    assert back.detection.robots_blue[0].robot_id == 3
    assert back.detection.robots_blue[0].y == -200.0
