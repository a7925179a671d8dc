"""The XBee protocol without I/O: bytes and time in, bytes and events out.

In the spirit of aioquic's ``QuicConnection`` and h11's ``Connection``: the session never touches a
port, a clock or an event loop. The I/O side (:class:`susano_ai.radio.link.XBeeLink`) writes the
bytes the session returns, feeds it every byte read with the time it was read, and calls
:meth:`XBeeSession.handle_timer` when :meth:`XBeeSession.timer` comes due.

What it owns: the frame ids (1..255, shared by AT queries and transmit requests), the AT identity
handshake at open (AP, HV, VR, MY, CH, ID sent at once, answers matched by frame id, judged when
all are in or at the ``radio.at_timeout_s`` deadline), the module identity, the wrapping of each
RF payload into one TX16 broadcast or TX64 unicast frame (refused above 100 bytes), the streaming
framer, the counters of what the module sends back, and the watch on its TX status answers (with
``radio.tx_status`` on: a frame transmitted at a time passed in and no TX status at all within
``radio.tx_status_timeout_s`` is a module that stopped answering).

A handshake ends in exactly one event: :class:`Identified` or :class:`Refused`. A module that stops
answering TX status while ready gives one :class:`Unresponsive`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from susano_ai.radio import payload as pl
from susano_ai.radio import xbee
from susano_ai.settings import RadioSettings
from susano_ai.units import s_to_ns

IDENTITY_COMMANDS = ("AP", "HV", "VR", "MY", "CH", "ID")

SessionState = str  # "idle", "identifying", "ready", "refused", "unresponsive"

_TX_STATUS_COUNTERS = {
    xbee.TX_SUCCESS: "tx_ok",
    xbee.TX_NO_ACK: "tx_no_ack",
    xbee.TX_CCA_FAILURE: "tx_cca_failure",
}


class PayloadRejected(ValueError):
    """An RF payload the session will not frame (longer than an 802.15.4 frame carries)."""


@dataclass(frozen=True, slots=True)
class Identified:
    """The module answered every identity query and is in the configured API mode.
    ``identity`` maps each of :data:`IDENTITY_COMMANDS` to its value."""

    identity: Mapping[str, int]


@dataclass(frozen=True, slots=True)
class Refused:
    """The module is not usable as configured; ``reason`` says why, for a person to act on."""

    reason: str


@dataclass(frozen=True, slots=True)
class Unresponsive:
    """No TX status came back within ``radio.tx_status_timeout_s`` of the first transmit still
    unanswered (``since_ns``); ``unanswered`` frames went out since the last TX status."""

    reason: str
    since_ns: int
    unanswered: int


SessionEvent = Identified | Refused | Unresponsive


def describe(identity: Mapping[str, int]) -> str:
    """The identity as the link's status detail shows it (after the port path)."""
    return (
        f"HV=0x{identity['HV']:04X} VR=0x{identity['VR']:04X} MY=0x{identity['MY']:04X} "
        f"CH=0x{identity['CH']:02X} ID=0x{identity['ID']:04X} AP={identity['AP']}"
    )


class XBeeSession:
    """One XBee module as seen from the host, for the life of the program (a reopened port
    starts a new handshake with :meth:`connect`; frame ids and counters carry on)."""

    def __init__(self, settings: RadioSettings) -> None:
        self.settings = settings
        self.state: SessionState = "idle"
        self.identity: dict[str, int] = {}
        self._counters: Counter[str] = Counter()
        self._framer = xbee.XBeeFramer(api_mode=settings.api_mode)  # ValueError unless 1, 2
        self._frame_id = 0
        self._pending: dict[int, str] = {}  # frame id -> AT command still unanswered
        self._answers: dict[str, xbee.AtResponse] = {}
        self._deadline_ns: int | None = None
        # The TX status watch: the first transmit not followed by any TX status, and how many
        # frames went out since the last one.
        self._tx_since_ns: int | None = None
        self._tx_unanswered = 0

    # Entry points ------------------------------------------------------------------------
    def connect(self, now_ns: int) -> bytes:
        """Start the handshake on a freshly opened port: the AT queries to write."""
        self._framer.reset()
        self._pending.clear()
        self._answers.clear()
        self._clear_watch()
        out = b""
        for command in IDENTITY_COMMANDS:
            fid = self._next_frame_id()
            self._pending[fid] = command
            out += xbee.encode(xbee.AtCommand(fid, command), self.settings.api_mode)
        self.state = "identifying"
        self._deadline_ns = now_ns + s_to_ns(self.settings.at_timeout_s)
        return out

    def disconnect(self) -> None:
        """The port is gone: forget the handshake in progress and any partial frame."""
        self._framer.reset()
        self._answers.clear()
        self._clear_watch()
        self._end("idle")

    def timer(self) -> int | None:
        """When :meth:`handle_timer` is due, or None: while identifying the handshake deadline;
        while ready, with a transmit unanswered, the time its TX status is overdue."""
        if self.state == "ready":
            return self._tx_deadline()
        return self._deadline_ns

    def handle_timer(self, now_ns: int) -> list[SessionEvent]:
        """The handshake refused when its deadline has passed with answers missing; a ready
        module :class:`Unresponsive` (once) when its TX status is overdue."""
        if self.state == "ready":
            return self._check_tx_status(now_ns)
        if self.state != "identifying" or self._deadline_ns is None or now_ns < self._deadline_ns:
            return []
        missing = [c for c in IDENTITY_COMMANDS if c not in self._answers]
        return [
            self._refuse(
                f"no answer to AT {', '.join(missing)} within {self.settings.at_timeout_s} s "
                f"(is it an XBee in API mode {self.settings.api_mode} at "
                f"{self.settings.baudrate} baud?)"
            )
        ]

    def receive(self, data: bytes | bytearray | memoryview, now_ns: int) -> list[SessionEvent]:
        """Bytes read from the port at ``now_ns``: counts what they carry, and ends the
        handshake when they complete it (or when they arrive at or after its deadline)."""
        events: list[SessionEvent] = []
        for frame in self._framer.feed(data):
            if isinstance(frame, xbee.TxStatus):
                self._counters[_TX_STATUS_COUNTERS.get(frame.status, "tx_other")] += 1
                self._clear_watch()  # any status: the module answers
            elif isinstance(frame, xbee.AtResponse):
                command = self._pending.pop(frame.frame_id, None)
                if command is None:
                    self._counters["rx_unexpected"] += 1
                    continue
                self._answers[command] = frame
                if not self._pending:
                    events.append(self._judge())
            elif isinstance(frame, xbee.Rx16 | xbee.Rx64):
                self._counters["rx_rf"] += 1
            else:
                self._counters["rx_unexpected"] += 1
        return events + self.handle_timer(now_ns)

    def transmit(self, payloads: Sequence[bytes], now_ns: int | None = None) -> bytes:
        """One API frame per RF payload, in order: TX16 broadcast when ``radio.address64`` is
        0xFFFF, else TX64 unicast; each with its own frame id when ``radio.tx_status`` asks for
        TX status frames (0 otherwise). Raises :class:`PayloadRejected` for a payload over 100
        bytes, before any frame id is taken.

        ``now_ns``, the time the frames go out, starts the TX status watch (with
        ``radio.tx_status`` on): unless a TX status arrives by ``now_ns +
        radio.tx_status_timeout_s``, :meth:`handle_timer` then reports the module
        :class:`Unresponsive`. Without it the frames are built untimed (the benchmark)."""
        for part in payloads:
            if len(part) > pl.MAX_RF_PAYLOAD:
                raise PayloadRejected(
                    f"{len(part)}-byte payload, an RF frame carries {pl.MAX_RF_PAYLOAD}"
                )
        api_mode = self.settings.api_mode
        dest = self.settings.address64
        tx_status = self.settings.tx_status
        out = b""
        for part in payloads:
            fid = self._next_frame_id() if tx_status else 0
            if dest == xbee.BROADCAST16:
                out += xbee.tx16(part, frame_id=fid, api_mode=api_mode)
            else:
                out += xbee.tx64(part, dest=dest, frame_id=fid, api_mode=api_mode)
        if tx_status and now_ns is not None and payloads:
            if self._tx_since_ns is None:
                self._tx_since_ns = now_ns
            self._tx_unanswered += len(payloads)
        return out

    def counters(self) -> dict[str, int]:
        """What the module sent back: TX status, RF and unexpected frames, and the framer's."""
        out = dict(self._counters)
        fc = self._framer.counters
        out["rx_frames"] = fc.frames
        out["rx_garbage_bytes"] = fc.garbage_bytes
        out["rx_bad_checksums"] = fc.bad_checksums
        out["rx_bad_frames"] = fc.bad_frames + fc.bad_lengths + fc.truncated
        return out

    # Internals ---------------------------------------------------------------------------
    def _next_frame_id(self) -> int:
        self._frame_id = self._frame_id % 255 + 1
        return self._frame_id

    def _tx_deadline(self) -> int | None:
        if self._tx_since_ns is None:
            return None
        return self._tx_since_ns + s_to_ns(self.settings.tx_status_timeout_s)

    def _check_tx_status(self, now_ns: int) -> list[SessionEvent]:
        since, due = self._tx_since_ns, self._tx_deadline()
        if since is None or due is None or now_ns < due:
            return []
        event = Unresponsive(
            f"no TX status within {self.settings.tx_status_timeout_s} s of a transmit "
            f"({self._tx_unanswered} frames unanswered)",
            since,
            self._tx_unanswered,
        )
        self._clear_watch()
        self._end("unresponsive")
        return [event]

    def _clear_watch(self) -> None:
        self._tx_since_ns = None
        self._tx_unanswered = 0

    def _judge(self) -> SessionEvent:
        """Every query is answered: the statuses, then the API mode."""
        identity: dict[str, int] = {}
        for command in IDENTITY_COMMANDS:
            response = self._answers[command]
            if response.status != xbee.AT_OK:
                return self._refuse(f"AT {command} answered status {response.status}")
            identity[command] = int.from_bytes(response.value, "big")
        self.identity = identity
        if identity["AP"] != self.settings.api_mode:
            return self._refuse(
                f"the module is in API mode {identity['AP']} (ATAP) but radio.api_mode is "
                f"{self.settings.api_mode}: set ATAP={self.settings.api_mode} with XCTU or "
                "change radio.api_mode"
            )
        self._end("ready")
        return Identified(dict(identity))

    def _refuse(self, reason: str) -> Refused:
        self._end("refused")
        return Refused(reason)

    def _end(self, state: SessionState) -> None:
        self.state = state
        self._deadline_ns = None
        self._pending.clear()


__all__ = [
    "IDENTITY_COMMANDS",
    "Identified",
    "PayloadRejected",
    "Refused",
    "SessionEvent",
    "Unresponsive",
    "XBeeSession",
    "describe",
]
