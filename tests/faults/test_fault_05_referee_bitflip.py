"""Issue 10, finding 5 (the referee): bit-flipped referee packets decoded as other commands. Now
a packet whose command changed without a counter rise, whose counter rose without a new command
timestamp or by too much, or whose timestamp is far from the controller's clock is rejected and
counted (``referee_rejected.REASON``): whichever single bit of a packet is flipped, the command in
force never changes. (The one packet that brings a new command cannot be checked by its counter; a
damaged command there is outvoted by the next two packets: tests/test_referee.py.)"""

from __future__ import annotations

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.recording.records import decode_tick, encode_tick
from susano_ai.referee import decode_referee, encode_referee
from susano_ai.tick.core import TickCore, TickInputs
from susano_ai.tick.record import LinkStatus
from susano_ai.vision.camera import FrameBuilder, Scene

PERIOD = 16_000_000
T0 = 5_000_000_000
GC_EPOCH_US = 1_797_000_000_000_000  # the game controller's clock (unix us) at T0
COMMAND_US = GC_EPOCH_US - 3_000_000  # STOP was issued 3 s before T0, as command 3
SCENE = Scene(blue=((1, -2000.0, 0.0, 0.0), (2, -1000.0, 1000.0, 0.0)), ball=(0.0, 0.0))


def _cfg() -> Config:
    return load_config([CONFIG_DIR / "sim.toml"], ["referee.enabled=true"])


def _packet(k: int) -> bytes:
    """The controller's packet sent at tick ``k``."""
    return encode_referee(
        "STOP",
        command_counter=3,
        packet_timestamp_us=GC_EPOCH_US + k * PERIOD // 1000,
        command_timestamp_us=COMMAND_US,
    )


def _flip(data: bytes, bit: int) -> bytes:
    flipped = bytearray(data)
    flipped[bit // 8] ^= 1 << (bit % 8)
    return bytes(flipped)


def test_no_single_bit_flip_changes_the_command() -> None:
    core = TickCore(_cfg())
    builder = FrameBuilder(core.tracker.field, seed=6)
    bits = 8 * len(_packet(0))
    other_commands = 0
    for k in range(2 * bits + 1):
        t = T0 + k * PERIOD
        data = _packet(k)
        if k % 2:  # every other packet arrives with one bit flipped
            data = _flip(data, k // 2)
            state, _ = decode_referee(data, 0)
            other_commands += state is not None and state.command != "STOP"
        vision = [Datagram(t - 3_000_000, p, "") for p in builder.build(t - 5_000_000, SCENE)]
        referee = [Datagram(t - 2_000_000, data, "")]
        out = core.step(k, t, TickInputs(vision=vision, referee=referee))
        assert out.referee_command == "STOP", (k, out.referee_command)
    assert other_commands >= 4  # HALT, FORCE_START, ... : the flips that used to get through
    counts = out.counts
    rejected = {k: n for k, n in counts.items() if k.startswith("referee_rejected.")}
    assert rejected["referee_rejected.inconsistent_command"] >= other_commands
    assert {"referee_rejected.counter_jump", "referee_rejected.implausible_time"} <= set(rejected)
    decoder = core.ingest.referee_decoder
    assert decoder.accepted + sum(rejected.values()) == 2 * bits + 1  # each one counted
    assert "referee.resyncs" not in counts
    rec = decode_tick(encode_tick(out.record(out.t_ns, 0, LinkStatus())))
    assert {k: n for k, n in rec.counts.items() if k.startswith("referee_rejected.")} == rejected
