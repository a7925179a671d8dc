"""Issue 10, finding 3: staleness per robot, and so per camera. With one camera silent, or frames
that arrive without robot X, those robots used to be driven on prediction alone for up to 480 ms
with safety "ok": now a robot no camera has seen for ``safety.robot_stale_ms`` (100 ms by
default) is stopped within that time and a tick, the others drive on."""

from __future__ import annotations

import math
from collections.abc import Callable

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.radio.payload import decode_frame
from susano_ai.recording.records import decode_tick, encode_tick
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.tick.goals import ControlCommand
from susano_ai.tick.record import LinkStatus
from susano_ai.vision.camera import FrameBuilder, Scene

PERIOD = 16_000_000
T0 = 5_000_000_000
RECV_LAG = 2_000_000  # a frame is received 2 ms before the tick that reads it
ROBOT_STALE_MS = 100.0  # the default safety.robot_stale_ms
# One or two own robots in each of the four cameras' own areas (2 x 2 grid split at x=0, y=0),
# far from the camera borders, each sent somewhere 1.5 m away so it keeps driving.
BLUE = (
    (0, -3000.0, -2000.0, 0.0),
    (1, -1500.0, -3000.0, 0.0),
    (2, 3000.0, -2000.0, 0.0),
    (3, -3000.0, 2000.0, 0.0),
    (4, 3000.0, 2000.0, 0.0),
)
GOTOS = [ControlCommand("goto", robot=r, x=x, y=y - math.copysign(1500, y)) for r, x, y, _ in BLUE]
SCENE = Scene(blue=BLUE, yellow=((0, 500.0, 500.0, math.pi),), ball=(0.0, 0.0))
CUT = 20  # the first tick whose frames lack what the test takes away


def _cfg(*overrides: str) -> Config:
    return load_config([CONFIG_DIR / "sim.toml"], list(overrides))


def _datagram(t_ns: int, data: bytes) -> Datagram:
    return Datagram(t_ns, data, "127.0.0.1:10006")


def _run(
    core: TickCore, ticks: int, frames: Callable[[int, FrameBuilder, int], list[bytes]]
) -> list[TickOutput]:
    """``frames(k, builder, t_capture)``: the packets the tick ``k`` receives."""
    builder = FrameBuilder(core.tracker.field, seed=11)
    outs = []
    for k in range(ticks):
        t = T0 + k * PERIOD
        packets = frames(k, builder, t - 5_000_000)
        vision = [_datagram(t - RECV_LAG, p) for p in packets]
        control = GOTOS if k == 0 else []
        outs.append(core.step(k, t, TickInputs(vision=vision, control=control)))
    return outs


def _driven(out: TickOutput, rid: int) -> bool:
    """Robot ``rid`` was planned and sent a moving command (decoded from the radio payload)."""
    sent = {c.id: c for frame in out.frames for c in decode_frame(frame).commands}
    planned = any(d.robot_id == rid for d in out.decisions)
    return planned and not sent[rid].stop and math.hypot(sent[rid].forward, sent[rid].left) > 0


def _stopped(out: TickOutput, rid: int) -> bool:
    sent = {c.id: c for frame in out.frames for c in decode_frame(frame).commands}
    return sent[rid].stop and all(d.robot_id != rid for d in out.decisions)


def _check_only_these_stop(outs: list[TickOutput], gone: set[int]) -> None:
    last_seen = T0 + (CUT - 1) * PERIOD - RECV_LAG
    assert all(_driven(outs[CUT - 1], r) for r, *_ in BLUE)
    for out in outs[CUT:]:
        assert out.safety == "ok"  # the feed is alive: only the robots it lost stop
        for rid, *_ in BLUE:
            if rid not in gone:
                assert _driven(out, rid), f"tick {out.tick}: robot {rid} should drive on"
            elif out.t_ns - last_seen >= (ROBOT_STALE_MS * 1e6) + PERIOD:
                assert _stopped(out, rid), f"tick {out.tick}: robot {rid} not stopped"
    # the tick record says how many robots are stopped as stale
    stale = [o.counts["robots_stale"] for o in outs if o.t_ns - last_seen > ROBOT_STALE_MS * 1e6]
    assert stale == [len(gone)] * (len(outs) - CUT - 6)  # from 114 ms after the last sighting


def test_a_silent_camera_stops_only_the_robots_it_alone_sees() -> None:
    core = TickCore(_cfg())
    silent = 1  # the camera over x > 0, y < 0

    def frames(k: int, builder: FrameBuilder, t: int) -> list[bytes]:
        packets = builder.build(t, SCENE)
        per_camera = packets[-len(builder.cameras) :]  # geometry (when due) comes first
        if k >= CUT:
            packets = packets[: len(packets) - len(per_camera)] + [
                p for cam, p in enumerate(per_camera) if cam != silent
            ]
        return packets

    cameras = FrameBuilder(core.tracker.field).cameras
    gone = {r for r, x, y, _ in BLUE if [c.camera_id for c in cameras if c.sees(x, y)] == [silent]}
    assert gone == {2}
    _check_only_these_stop(_run(core, CUT + 20, frames), gone)


def test_frames_without_a_robot_stop_that_robot() -> None:
    core = TickCore(_cfg())
    without_3 = Scene(tuple(r for r in BLUE if r[0] != 3), SCENE.yellow, SCENE.ball)

    def frames(k: int, builder: FrameBuilder, t: int) -> list[bytes]:
        return builder.build(t, SCENE if k < CUT else without_3)

    outs = _run(core, CUT + 20, frames)
    _check_only_these_stop(outs, {3})
    assert all(0 <= o.vision_age_ns <= RECV_LAG for o in outs)  # the feed itself is fresh


def test_a_robot_seen_again_drives_again_and_the_record_says_how_many_were_stale() -> None:
    core = TickCore(_cfg("safety.robot_stale_ms=50"))
    without_0 = Scene(blue=BLUE[1:], yellow=SCENE.yellow, ball=SCENE.ball)
    back = CUT + 15

    def frames(k: int, builder: FrameBuilder, t: int) -> list[bytes]:
        return builder.build(t, without_0 if CUT <= k < back else SCENE)

    outs = _run(core, back + 10, frames)
    stale_ticks = [o.tick for o in outs if o.counts["robots_stale"] == 1]
    # last seen at tick CUT - 1 (2 ms before it): stale from 50 ms later, within a tick
    assert stale_ticks == list(range(CUT + 3, back))
    assert all(_stopped(outs[k], 0) for k in stale_ticks)
    assert all(_driven(o, 0) for o in outs[back + 2 :])
    rec = outs[CUT + 5].record(outs[CUT + 5].t_ns, 0, LinkStatus())
    assert decode_tick(encode_tick(rec)).counts["robots_stale"] == 1  # in the recording
