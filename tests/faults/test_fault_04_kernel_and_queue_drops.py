"""Finding 4 (kernel and queue drops): under a datagram flood nothing is lost silently.

A real daemon built in-process (manual clock and waiter, null link, a real MCAP recorder) with
REAL multicast sources on loopback (ephemeral ports, 127.0.0.1) and small kernel receive buffers.
While a tick hook holds the loop, bursts of datagrams are sent at both edges: the kernel drops
what does not fit in the receive buffer (SO_RXQ_OVFL counts them), the vision queue (16) drops
the oldest of each read batch, and a few vision datagrams come from a sender that is not allowed.
The kernel reports its drop count with the next datagram it queues, so after the flood a
sentinel is sent each tick until the accounting closes:

    sent == received + kernel_dropped                  (every datagram sent is accounted for)
    received == recorded + queue_dropped + rejected    (every one read is in the file or counted)

exactly, both read back from the MCAP file: the counters from the last tick record, the
datagrams from /vision/raw and /referee/raw. Bounded: about 4,000 datagrams in 5 ticks.
"""

from __future__ import annotations

import asyncio
import socket
import sys
from collections.abc import Callable
from pathlib import Path

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.radio.base import NullLink
from susano_ai.recording.reader import iter_datagrams, iter_ticks
from susano_ai.recording.writer import Recorder
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import Edges, multicast_source
from susano_ai.service.scheduler import ManualWaiter
from susano_ai.tick.record import TOPIC_REFEREE, TOPIC_VISION, TickRecord
from susano_ai.vision.multicast import free_udp_port, open_multicast_sender

LOOPBACK = "127.0.0.1"
SPOOFER = "127.0.0.2"  # also loopback: a sender that is not in vision.sources
RCVBUF = 32768  # the kernel doubles it: about 80 small datagrams fit
FLOOD_TICKS = 5
BURST = {"vision": 500, "referee": 300}  # per flood tick; 500 per 16 ms tick is 31,000/s
FOREIGN = 20  # vision datagrams from the spoofer, sent into an empty buffer (never dropped)
MAX_SETTLE_TICKS = 500
GUARD_S = 60.0  # a bound on the whole run, never reached when the accounting closes
KEYS = ("received", "kernel_dropped", "queue_dropped", "rejected_sender", "kernel_timestamps")


def _sender(bind: str = LOOPBACK) -> socket.socket:
    sock = open_multicast_sender(LOOPBACK)
    sock.bind((bind, 0))
    # Blocking: a burst waits for the sender's own buffer instead of failing (and so never has
    # more in flight than that buffer holds; the loopback backlog never overflows).
    sock.setblocking(True)
    return sock


def _cfg(tmp: Path, vision_port: int, referee_port: int) -> Config:
    return load_config(
        [CONFIG_DIR / "sim.toml"],
        [
            "control.enabled=false",
            "tick.gc_between_ticks=false",
            f"vision.port={vision_port}",
            "vision.queue_size=16",
            f'vision.sources=["{LOOPBACK}"]',
            "referee.enabled=true",
            f"referee.port={referee_port}",
            f"recording.dir='{tmp}'",
            "recording.queue_size=1000000",
            "recording.scene_hz=0",
        ],
    )


class Flood:
    """The tick hook: warm up until both edges receive, flood, then send sentinels until the
    counters account for every datagram sent."""

    def __init__(self, cfg: Config) -> None:
        self.targets = {
            "vision": (cfg.vision.group, cfg.vision.port),
            "referee": (cfg.referee.group, cfg.referee.port),
        }
        self.senders = {name: _sender() for name in self.targets}
        self.names = {name: "{}:{}".format(*s.getsockname()) for name, s in self.senders.items()}
        self.spoofer = _sender(SPOOFER)
        self.sent = dict.fromkeys(self.targets, 0)
        self.phase = "warm"
        self.flood_ticks = 0
        self.settle_ticks = 0
        self.closed_at: dict[str, int] | None = None

    def send(self, name: str, n: int, sock: socket.socket | None = None) -> None:
        sock = sock or self.senders[name]
        for _ in range(n):
            sock.sendto(b"%s %d" % (name.encode(), self.sent[name]), self.targets[name])
            self.sent[name] += 1

    def accounted(self, rec: TickRecord) -> bool:
        return all(
            rec.counts[f"{n}.received"] + rec.counts[f"{n}.kernel_dropped"] == self.sent[n]
            for n in self.targets
        )

    def __call__(self, daemon: Daemon, rec: TickRecord) -> None:
        if self.phase == "warm":
            if all(rec.counts.get(f"{n}.received", 0) >= 1 for n in self.targets):
                self.phase = "flood"
            else:
                for name in self.targets:
                    self.send(name, 1)
                return
        if self.phase == "flood":
            if self.flood_ticks == 0:
                self.send("vision", FOREIGN, self.spoofer)
            for name, n in BURST.items():
                self.send(name, n)  # the loop is held: the reader runs after the burst
            self.flood_ticks += 1
            if self.flood_ticks == FLOOD_TICKS:
                self.phase = "settle"
            return
        if self.phase == "settle":
            if self.accounted(rec):
                self.closed_at = dict(self.sent)
                self.phase = "done"
                daemon.request_stop()
                return
            self.settle_ticks += 1
            assert self.settle_ticks < MAX_SETTLE_TICKS, f"never accounted: {rec.counts}"
            for name in self.targets:
                if (
                    rec.counts[f"{name}.received"] + rec.counts[f"{name}.kernel_dropped"]
                    < (self.sent[name])
                ):
                    self.send(name, 1)  # the kernel reports drops with the next datagram

    def close(self) -> None:
        for sock in (*self.senders.values(), self.spoofer):
            sock.close()


async def _run(cfg: Config, hook: Callable[[Daemon, TickRecord], None]) -> Path:
    clock = ManualClock(1_000_000_000)
    path = Path(cfg.recording.dir) / "flood.mcap"
    recorder = Recorder(path, cfg.recording, config=cfg.to_dict(), clock=clock)
    v, r = cfg.vision, cfg.referee
    edges = Edges(
        clock=clock,
        waiter=ManualWaiter(clock),
        link=NullLink(),
        recorder=recorder,
        vision=multicast_source(
            "vision",
            v.group,
            v.port,
            v.interface,
            clock,
            v.queue_size,
            sources=v.sources,
            rcvbuf=RCVBUF,
        ),
        referee=multicast_source(
            "referee", r.group, r.port, r.interface, clock, 64, sources=r.sources, rcvbuf=RCVBUF
        ),
        restart_delay_s=0.01,
    )
    recorder.start()
    holder: list[Daemon] = []
    daemon = Daemon(cfg, edges, on_tick=lambda rec: hook(holder[0], rec))
    holder.append(daemon)
    async with asyncio.timeout(GUARD_S):
        assert await daemon.run() == 0
    return path


async def test_a_flood_is_accounted_for_exactly_in_the_recording(tmp_path: Path) -> None:
    cfg = _cfg(tmp_path, free_udp_port(), free_udp_port())
    flood = Flood(cfg)
    try:
        path = await _run(cfg, flood)
    finally:
        flood.close()
    assert flood.closed_at is not None
    ticks = list(iter_ticks(path))
    for rec in ticks:  # the counters are in every tick record
        assert all(f"{n}.{k}" in rec.counts for n in ("vision", "referee") for k in KEYS)
    last = ticks[-1].counts
    sent = flood.closed_at
    assert sent == flood.sent  # nothing was sent after the accounting closed
    recorded = {
        "vision": list(iter_datagrams(path, TOPIC_VISION)),
        "referee": list(iter_datagrams(path, TOPIC_REFEREE)),
    }
    for name in ("vision", "referee"):
        c = {k: last[f"{name}.{k}"] for k in KEYS}
        assert c["received"] + c["kernel_dropped"] == sent[name], (name, c, sent)
        assert c["received"] == len(recorded[name]) + c["queue_dropped"] + c["rejected_sender"]
        assert c["kernel_dropped"] > 0  # the flood overran the small receive buffer
        assert c["kernel_timestamps"] == (1 if sys.platform.startswith("linux") else 0)
    assert last["vision.rejected_sender"] == FOREIGN and last["referee.rejected_sender"] == 0
    # a read batch (64) larger than the vision queue (16): the oldest were dropped, and counted
    assert last["vision.queue_dropped"] > 0
    # every recorded datagram carries its sender, never the spoofer
    for name, datagrams in recorded.items():
        assert {d.source for d in datagrams} == {flood.names[name]}
