"""Issue 10, finding 5 (spoofed times and geometry): four frames every 0.4 s with
``t_capture = 1e10`` kept 65 % of the ticks stale (each camera then rejected its real frames as
going back in time), and 25 geometry packets for a 2 x 2 m field moved every robot's target into
that field. Now a capture time far from its camera's clock is rejected and counted
(``vision_rejected.implausible_time``) without moving the clock, and a geometry that disagrees
with the configured field beyond ``vision.geometry_tolerance`` is counted
(``vision_rejected.geometry_mismatch``) and ignored."""

from __future__ import annotations

import math
from dataclasses import replace

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.recording.records import decode_tick, encode_tick
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.tick.goals import ControlCommand
from susano_ai.tick.record import LinkStatus
from susano_ai.vision.camera import FrameBuilder, Scene
from susano_ai.vision.codec import encode_detection, encode_geometry
from susano_ai.vision.frames import CameraFrame, DetectedRobot

PERIOD = 16_000_000
T0 = 5_000_000_000
CAPTURE_EPOCH = 1_797_000_000_000_000_000  # the cameras' clock: unix ns
SPOOF_EVERY = 25  # ticks: 0.4 s
BLUE = tuple((i, -3000.0 + 500.0 * i, -1500.0, 0.0) for i in range(6))
YELLOW = tuple((i, 500.0 + 500.0 * i, 1000.0, math.pi) for i in range(6))
SCENE = Scene(blue=BLUE, yellow=YELLOW, ball=(0.0, 500.0))
GOTO = [ControlCommand("goto", robot=2, x=-1000.0, y=-3000.0)]


def _cfg() -> Config:
    return load_config([CONFIG_DIR / "sim.toml"], [])


def _spoofs(k: int) -> list[bytes]:
    """Four frames, one per camera, stamped t_capture = 1e10 s, robots where they are."""
    robots = tuple(DetectedRobot(i, x, y, o, 1.0) for i, x, y, o in BLUE)
    t = 10**19
    return [
        encode_detection(CameraFrame(camera, 100_000 + k, t, t, 0, (), (), robots))
        for camera in range(4)
    ]


def _run(
    ticks: int, *, spoof: bool = False, geometry: list[bytes] | None = None
) -> list[TickOutput]:
    core = TickCore(_cfg())
    builder = FrameBuilder(core.tracker.field, seed=5)
    outs = []
    for k in range(ticks):
        t = T0 + k * PERIOD
        packets = builder.build(CAPTURE_EPOCH + k * PERIOD, SCENE)
        vision = [Datagram(t - 3_000_000 + i * 10_000, p, "") for i, p in enumerate(packets)]
        extra = []  # received after the real frames (between the same ones in every run)
        if spoof and k % SPOOF_EVERY == 3:
            extra += _spoofs(k)
        if geometry and 5 <= k < 5 + len(geometry):
            extra.append(geometry[k - 5])
        vision += [Datagram(t - 2_000_000 + i * 10_000, p, "") for i, p in enumerate(extra)]
        outs.append(core.step(k, t, TickInputs(vision=vision, control=GOTO if k == 0 else [])))
    return outs


def test_spoofed_capture_times_are_rejected_and_never_make_the_feed_stale() -> None:
    outs = _run(200, spoof=True)
    spoofed = 4 * len([k for k in range(200) if k % SPOOF_EVERY == 3])
    assert [o.safety for o in outs[1:]] == ["ok"] * 199  # before the fix: 65 % vision_stale
    last = outs[-1]
    assert last.counts["vision_rejected.implausible_time"] == spoofed == 32
    assert "vision_rejected.time_went_back" not in last.counts
    assert "vision.camera_restarts" not in last.counts
    # the same as without the spoofs: the clock never moved
    clean = _run(200)
    assert [o.decisions for o in outs] == [o.decisions for o in clean]
    rec = last.record(last.t_ns, 0, LinkStatus())
    assert decode_tick(encode_tick(rec)).counts["vision_rejected.implausible_time"] == 32


def test_a_geometry_for_another_field_is_counted_and_ignored() -> None:
    field = _cfg().geometry
    tiny = replace(field, length=2000.0, width=2000.0, goal_width=500.0)
    tiny = replace(tiny, penalty_depth=400.0, penalty_width=1000.0)
    outs = _run(60, geometry=[encode_geometry(tiny)] * 25)
    clean = _run(60)
    targets = [[(d.robot_id, d.target_x, d.target_y) for d in o.decisions] for o in outs]
    assert targets == [[(d.robot_id, d.target_x, d.target_y) for d in o.decisions] for o in clean]
    assert any(d.robot_id == 2 and d.target_y == -3000.0 for d in outs[-1].decisions)
    assert all(o.world is not None and o.world.field.length == 12000.0 for o in outs[1:])
    last = outs[-1]
    assert last.counts["vision_rejected.geometry_mismatch"] == 25
    rec = last.record(last.t_ns, 0, LinkStatus())
    assert decode_tick(encode_tick(rec)).counts["vision_rejected.geometry_mismatch"] == 25
