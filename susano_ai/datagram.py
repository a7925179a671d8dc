"""One received datagram as the tick sees it: receive time, payload and sender.

Pure (no I/O): the multicast receiver makes these, the tick's ingest, replay and the bench feed
them through the same code, and the recorder writes the sender as the Datagram's ``source``.
"""

from __future__ import annotations

from typing import NamedTuple


class Datagram(NamedTuple):
    """``t_recv_ns``: the receive time on the injected clock (the kernel's, converted, where it
    is available; see docs/vision.md); ``data``: the payload as received; ``sender``: who sent it,
    ``"ip:port"`` (replay: the recorded source; empty when unknown)."""

    t_recv_ns: int
    data: bytes
    sender: str
