"""Issue 10, finding 2 (the tracker's part): after a stall, the queued backlog of vision frames
arrives with nearly identical receive times. Stamped with those, the tracker computed 15-177 m/s
for robots moving at 2 m/s. Now a frame delayed beyond ``vision.delay_jitter_ms`` past its
camera's least delay is stamped with its capture time on the camera's estimated clock, so the
backlog keeps its true spacing and the tracked speed stays near the true one."""

from __future__ import annotations

import math

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.vision.camera import FrameBuilder, Scene

PERIOD = 16_000_000  # ticks and camera frames
T0 = 5_000_000_000
CAPTURE_EPOCH = 1_797_000_000_000_000_000  # the cameras' clock: unix ns
SPEED = 2.0  # m/s, robot 1 of each team along x
STALL = range(40, 59)  # ticks whose frames wait in the queue (304 ms) until tick 59


def _cfg() -> Config:
    return load_config([CONFIG_DIR / "sim.toml"], [])


def _scene(t_s: float) -> Scene:
    x = -2000.0 + SPEED * 1000.0 * t_s
    blue = ((1, x, -1000.0, 0.0), (2, -3000.0, 2000.0, 0.0))
    yellow = ((1, x, 1000.0, math.pi),)
    return Scene(blue=blue, yellow=yellow, ball=(0.0, 3000.0))


def _run(ticks: int = 90) -> tuple[list[TickOutput], int]:
    core = TickCore(_cfg())
    builder = FrameBuilder(core.tracker.field, seed=4)
    queued: list[tuple[int, bytes]] = []
    outs = []
    frames = 0
    for k in range(ticks):
        t = T0 + k * PERIOD
        capture = k * PERIOD
        queued += [
            (t - 3_000_000, p)
            for p in builder.build(CAPTURE_EPOCH + capture, _scene(capture * 1e-9))
        ]
        vision: list[Datagram] = []
        if k not in STALL:  # the backlog is read at once: receive times 5 us apart
            stalled = len(queued) > 6
            for i, (t_recv, data) in enumerate(queued):
                vision.append(Datagram(t - 2_000_000 + i * 5_000 if stalled else t_recv, data, ""))
            frames += len(vision)
            queued = []
        outs.append(core.step(k, t, TickInputs(vision=vision)))
    return outs, frames


def test_a_backlog_after_a_stall_keeps_the_tracked_speed_near_the_true_speed() -> None:
    outs, frames = _run()
    assert frames == 90 * 4 + 2  # every camera frame and both geometry packets were read
    worst = 0.0
    for out in outs[20:]:
        assert out.world is not None
        movers = [r for r in out.world.own + out.world.opponents if r.id == 1]
        assert len(movers) == 2
        for r in movers:
            worst = max(worst, math.hypot(r.vx, r.vy))
    # before the fix: 15 m/s and more right after the backlog
    assert worst < 1.5 * SPEED, worst
    assert not any(k.startswith("vision_rejected") for k in outs[-1].counts)
    # and the world is where the robots are, a tick after the backlog was read
    after = outs[STALL.stop + 1]
    assert after.world is not None
    t_s = (after.predict_ns - T0) * 1e-9
    true_x = -2000.0 + SPEED * 1000.0 * t_s
    robot = next(r for r in after.world.own if r.id == 1)
    assert abs(robot.x - true_x) < 60.0, (robot.x, true_x)
