"""Finding 5 (the sender part): packets from any source address were accepted and the sender was
not recorded.

``vision.sources`` / ``referee.sources`` list the senders allowed. A real daemon built in-process
(manual clock and waiter, null link, a real MCAP recorder) with real multicast sources on
loopback: datagrams come from the allowed sender (127.0.0.1) and from a spoofer (127.0.0.2, also
loopback). The spoofer's are dropped and counted (``vision.rejected_sender``,
``referee.rejected_sender`` in the tick records), and every datagram in the file carries its
sender, ``ip:port``, in the Datagram's ``source``. A source that is not an IPv4 address is one
config error.
"""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path

import pytest

from susano_ai.clock import ManualClock
from susano_ai.config import CONFIG_DIR, Config, ConfigError, load_config
from susano_ai.radio.base import NullLink
from susano_ai.recording.reader import iter_datagrams, iter_ticks
from susano_ai.recording.writer import Recorder
from susano_ai.service.daemon import Daemon
from susano_ai.service.edges import Edges, multicast_source
from susano_ai.service.scheduler import ManualWaiter
from susano_ai.tick.record import TOPIC_REFEREE, TOPIC_VISION, TickRecord
from susano_ai.vision.multicast import free_udp_port, open_multicast_sender

LOOPBACK = "127.0.0.1"
SPOOFER = "127.0.0.2"
SPOOFED = {"vision": 7, "referee": 5}
GENUINE = 3  # from the allowed sender, after the probes
GUARD_S = 30.0
MAX_TICKS = 2000


def _sender(bind: str) -> socket.socket:
    sock = open_multicast_sender(LOOPBACK)
    sock.bind((bind, 0))
    sock.setblocking(True)
    return sock


def _cfg(tmp: Path) -> Config:
    return load_config(
        [CONFIG_DIR / "sim.toml"],
        [
            "control.enabled=false",
            "tick.gc_between_ticks=false",
            f"vision.port={free_udp_port()}",
            f'vision.sources=["{LOOPBACK}", "192.0.2.7"]',
            "referee.enabled=true",
            f"referee.port={free_udp_port()}",
            f'referee.sources=["{LOOPBACK}"]',
            f"recording.dir='{tmp}'",
            "recording.scene_hz=0",
        ],
    )


class Senders:
    """Probe until both edges receive, then send the spoofed and the genuine datagrams, and stop
    once every one was read (nothing is dropped at these rates: the counters say so)."""

    def __init__(self, cfg: Config) -> None:
        self.targets = {
            "vision": (cfg.vision.group, cfg.vision.port),
            "referee": (cfg.referee.group, cfg.referee.port),
        }
        self.genuine = _sender(LOOPBACK)
        self.spoofer = _sender(SPOOFER)
        self.name = "{}:{}".format(*self.genuine.getsockname())
        self.sent = dict.fromkeys(self.targets, 0)
        self.allowed = dict.fromkeys(self.targets, 0)
        self.phase = "warm"

    def send(self, name: str, sock: socket.socket, n: int) -> None:
        for _ in range(n):
            sock.sendto(b"%s %d" % (name.encode(), self.sent[name]), self.targets[name])
            self.sent[name] += 1
            self.allowed[name] += sock is self.genuine

    def __call__(self, daemon: Daemon, rec: TickRecord) -> None:
        assert rec.tick < MAX_TICKS, rec.counts
        received = {n: rec.counts.get(f"{n}.received", 0) for n in self.targets}
        if self.phase == "warm":
            if all(received.values()):
                self.phase = "send"
                for name in self.targets:
                    self.send(name, self.spoofer, SPOOFED[name])
                    self.send(name, self.genuine, GENUINE)
            else:
                for name in self.targets:
                    self.send(name, self.genuine, 1)
        elif self.phase == "send" and received == self.sent:
            self.phase = "done"
            daemon.request_stop()

    def close(self) -> None:
        self.genuine.close()
        self.spoofer.close()


async def test_only_allowed_senders_reach_the_tick_and_the_sender_is_recorded(
    tmp_path: Path,
) -> None:
    cfg = _cfg(tmp_path)
    senders = Senders(cfg)
    clock = ManualClock(1_000_000_000)
    path = tmp_path / "senders.mcap"
    recorder = Recorder(path, cfg.recording, config=cfg.to_dict(), clock=clock)
    v, r = cfg.vision, cfg.referee
    edges = Edges(
        clock=clock,
        waiter=ManualWaiter(clock),
        link=NullLink(),
        recorder=recorder,
        vision=multicast_source(
            "vision", v.group, v.port, v.interface, clock, v.queue_size, sources=v.sources
        ),
        referee=multicast_source(
            "referee", r.group, r.port, r.interface, clock, 64, sources=r.sources
        ),
        restart_delay_s=0.01,
    )
    recorder.start()
    holder: list[Daemon] = []
    daemon = Daemon(cfg, edges, on_tick=lambda rec: senders(holder[0], rec))
    holder.append(daemon)
    try:
        async with asyncio.timeout(GUARD_S):
            assert await daemon.run() == 0
    finally:
        senders.close()
    assert senders.phase == "done"
    last = list(iter_ticks(path))[-1].counts
    for name, topic in (("vision", TOPIC_VISION), ("referee", TOPIC_REFEREE)):
        assert last[f"{name}.rejected_sender"] == SPOOFED[name]
        assert last[f"{name}.kernel_dropped"] == 0 and last[f"{name}.queue_dropped"] == 0
        datagrams = list(iter_datagrams(path, topic))
        assert len(datagrams) == senders.allowed[name]
        assert {d.source for d in datagrams} == {senders.name}


def test_a_source_that_is_not_an_ipv4_address_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"vision: sources\[1\]: 'camera-pc' is not an IPv4"):
        load_config([CONFIG_DIR / "sim.toml"], ['vision.sources=["10.0.0.1", "camera-pc"]'])
