"""Issue 10, finding 9 (the restart): a simulator that restarts stamps its first second of frames
from -1.0 s. That gave 240 ``bad_time`` rejections, then 116 ``time_went_back`` before the new
clock was accepted: 1.6 s blind. Now each camera whose frames agree on a new clock for
``vision.time_reset_frames`` (5) frames is followed from the fifth on, and counted
(``vision.camera_restarts``; the four frames before are ``vision_rejected.implausible_time``)."""

from __future__ import annotations

import math

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.recording.records import decode_tick, encode_tick
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.tick.goals import ControlCommand
from susano_ai.tick.record import LinkStatus
from susano_ai.vision.camera import FrameBuilder, Scene

PERIOD = 16_000_000
T0 = 5_000_000_000
BLUE = tuple((i, -3000.0 + 500.0 * i, -1500.0, 0.0) for i in range(6))
SCENE = Scene(blue=BLUE, yellow=((0, 2000.0, 0.0, math.pi),), ball=(0.0, 500.0))
GOTO = [ControlCommand("goto", robot=2, x=-1000.0, y=-3000.0)]
RESTART = 150  # the simulator stops at this tick (2.4 s of simulated time) ...
RESUME = 160  # ... and sends again, its clock restarted at -1.0 s
RESET_FRAMES = 5  # the default vision.time_reset_frames


def _cfg() -> Config:
    return load_config([CONFIG_DIR / "sim.toml"], [])


def _run(ticks: int) -> list[TickOutput]:
    core = TickCore(_cfg())
    builder = FrameBuilder(core.tracker.field, seed=9)
    outs = []
    for k in range(ticks):
        t = T0 + k * PERIOD
        vision = []
        if not RESTART <= k < RESUME:
            sim_ns = k * PERIOD if k < RESTART else -1_000_000_000 + (k - RESUME) * PERIOD
            packets = builder.build(sim_ns, SCENE)
            vision = [Datagram(t - 3_000_000 + i * 10_000, p, "") for i, p in enumerate(packets)]
        outs.append(core.step(k, t, TickInputs(vision=vision, control=GOTO if k == 0 else [])))
    return outs


def test_a_restarted_simulator_is_followed_within_a_few_frames() -> None:
    outs = _run(RESUME + 100)
    assert all(o.safety == "ok" for o in outs[1:RESTART])
    # a restart needs RESET_FRAMES frames per camera: the fifth is used
    back = next(k for k in range(RESUME, len(outs)) if outs[k].safety == "ok")
    assert back == RESUME + RESET_FRAMES - 1, back  # before the fix: RESUME + 100 and later
    assert (back - RESUME + 1) * PERIOD <= 200_000_000
    assert all(o.safety == "ok" for o in outs[back:])
    last = outs[-1]
    assert last.counts["vision.camera_restarts"] == 4
    assert last.counts["vision_rejected.implausible_time"] == 4 * (RESET_FRAMES - 1)
    assert not {"vision_rejected.bad_time", "vision_rejected.time_went_back"} & set(last.counts)
    # the robots drive on the new clock as before (robot 2 towards its goto)
    assert last.world is not None and len(last.world.own) == 6
    assert any(d.robot_id == 2 and not d.settled for d in last.decisions)
    rec = decode_tick(encode_tick(last.record(last.t_ns, 0, LinkStatus())))
    assert rec.counts["vision.camera_restarts"] == 4
