"""The sans-I/O XBee session: real API frame bytes in and out, time passed as integers."""

from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from susano_ai.radio import xbee
from susano_ai.radio.payload import encode_frames
from susano_ai.radio.session import (
    IDENTITY_COMMANDS,
    Identified,
    PayloadRejected,
    Refused,
    Unresponsive,
    XBeeSession,
    describe,
)
from susano_ai.radio.types import RobotCommand
from susano_ai.settings import RadioSettings

T0 = 7_000_000_000  # any monotonic time: the session only compares times it was given
SIZES = {"AP": 1, "HV": 2, "VR": 2, "MY": 2, "CH": 1, "ID": 2}
# Values with bytes that are escaped in API mode 2 (0x7D, 0x7E, 0x11, 0x13).
MODULE = {"HV": 0x1746, "VR": 0x2003, "MY": 0x7D11, "CH": 0x13, "ID": 0x7E7D}
UNICAST = 0x0013A20040A1B2C3


def session(mode: int = 1, **settings: object) -> XBeeSession:
    cfg = replace(RadioSettings(), api_mode=mode, **settings)  # type: ignore[arg-type]
    return XBeeSession(cfg)


def frames_of(data: bytes, mode: int) -> list[xbee.XBeeFrame]:
    """What a module in API ``mode`` reads from ``data`` (every byte must be part of a frame)."""
    framer = xbee.XBeeFramer(api_mode=mode)
    out = framer.feed(data)
    assert framer.counters.garbage_bytes == 0
    return out


def answers(
    queries: bytes,
    mode: int,
    ap: int | None = None,
    status: dict[str, int] | None = None,
    only: tuple[str, ...] = IDENTITY_COMMANDS,
) -> bytes:
    """A module's answers to the session's AT queries, in API ``mode``, reporting ATAP ``ap``."""
    values = {**MODULE, "AP": mode if ap is None else ap}
    out = b""
    for query in frames_of(queries, mode):
        assert isinstance(query, xbee.AtCommand) and query.parameter == b""
        if query.command not in only:
            continue
        value = values[query.command].to_bytes(SIZES[query.command], "big")
        code = (status or {}).get(query.command, xbee.AT_OK)
        reply = xbee.AtResponse(query.frame_id, query.command, code, value)
        out += xbee.encode(reply, mode)
    return out


def identified(mode: int = 1, **settings: object) -> XBeeSession:
    s = session(mode, **settings)
    events = s.receive(answers(s.connect(T0), mode), T0 + 1)
    assert [type(e) for e in events] == [Identified]
    return s


@pytest.mark.parametrize("mode", [1, 2])
def test_handshake_asks_the_six_identity_commands_and_identifies_the_module(mode: int) -> None:
    s = session(mode)
    queries = s.connect(T0)
    sent = frames_of(queries, mode)
    assert [q.command for q in sent if isinstance(q, xbee.AtCommand)] == list(IDENTITY_COMMANDS)
    assert [q.frame_id for q in sent if isinstance(q, xbee.AtCommand)] == [1, 2, 3, 4, 5, 6]
    assert s.state == "identifying" and s.timer() == T0 + 500_000_000
    reply = answers(queries, mode)
    assert s.receive(reply[:-3], T0 + 1) == []  # a partial frame waits for its last bytes
    events = s.receive(reply[-3:], T0 + 2)
    assert events == [Identified({**MODULE, "AP": mode})]
    assert s.state == "ready" and s.timer() is None
    assert s.identity == {**MODULE, "AP": mode}
    assert describe(s.identity) == f"HV=0x1746 VR=0x2003 MY=0x7D11 CH=0x13 ID=0x7E7D AP={mode}"
    assert s.counters()["rx_frames"] == 6 and s.counters().get("rx_unexpected", 0) == 0


def test_answers_are_matched_by_frame_id_in_any_order() -> None:
    s = session(1)
    queries = s.connect(T0)
    replies = [frames_of(answers(queries, 1, only=(c,)), 1)[0] for c in IDENTITY_COMMANDS]
    data = b"".join(xbee.encode(r, 1) for r in reversed(replies))
    assert s.receive(data, T0 + 1) == [Identified({**MODULE, "AP": 1})]


def test_a_module_in_the_other_api_mode_is_refused() -> None:
    s = session(2)
    (event,) = s.receive(answers(s.connect(T0), 2, ap=1), T0 + 1)
    assert event == Refused(
        "the module is in API mode 1 (ATAP) but radio.api_mode is 2: set ATAP=2 with XCTU or "
        "change radio.api_mode"
    )
    assert s.state == "refused" and s.timer() is None
    assert s.identity["AP"] == 1  # what the module said is kept, as the link showed it


def test_missing_answers_are_refused_at_the_deadline_and_not_before() -> None:
    s = session(1, at_timeout_s=0.25, baudrate=57600)
    queries = s.connect(T0)
    deadline = T0 + 250_000_000
    assert s.timer() == deadline
    assert s.receive(answers(queries, 1, only=("AP", "HV")), T0 + 1) == []
    assert s.handle_timer(deadline - 1) == []
    assert s.handle_timer(deadline) == [
        Refused(
            "no answer to AT VR, MY, CH, ID within 0.25 s "
            "(is it an XBee in API mode 1 at 57600 baud?)"
        )
    ]
    assert s.state == "refused" and s.timer() is None and s.handle_timer(deadline + 1) == []


def test_bytes_read_at_the_deadline_count_before_the_verdict() -> None:
    late = session(1)
    (event,) = late.receive(answers(late.connect(T0), 1), T0 + 500_000_000)
    assert isinstance(event, Identified)  # complete when read, even if read at the deadline
    mute = session(1)
    queries = mute.connect(T0)
    (event,) = mute.receive(b"\x00", T0 + 500_000_000)
    assert isinstance(event, Refused) and "no answer to AT AP, HV, VR, MY, CH, ID" in event.reason
    # An answer after the verdict is a frame nobody waits for.
    assert mute.receive(answers(queries, 1), T0 + 600_000_000) == []
    assert mute.counters()["rx_unexpected"] == 6


def test_an_error_status_is_refused_naming_the_command() -> None:
    s = session(1)
    status = {"MY": xbee.AT_ERROR, "ID": xbee.AT_INVALID_COMMAND}
    (event,) = s.receive(answers(s.connect(T0), 1, status=status), T0 + 1)
    assert event == Refused("AT MY answered status 1")


def test_a_new_connect_starts_over_and_frame_ids_carry_on() -> None:
    s = session(1)
    first = s.connect(T0)
    s.disconnect()
    assert s.state == "idle" and s.timer() is None
    assert s.receive(answers(first, 1), T0 + 1) == []  # the old port's answers are unexpected
    second = s.connect(T0 + 10)
    ids = [q.frame_id for q in frames_of(second, 1) if isinstance(q, xbee.AtCommand)]
    assert ids == [7, 8, 9, 10, 11, 12]
    assert s.receive(answers(second, 1), T0 + 11) == [Identified({**MODULE, "AP": 1})]


def test_frame_ids_run_1_to_255_and_wrap_without_0() -> None:
    s = identified(1)  # the handshake used 1..6
    ids = []
    for n in range(600):
        (frame,) = frames_of(s.transmit((bytes([n % 256]),)), 1)
        assert isinstance(frame, xbee.Tx16Request)
        ids.append(frame.frame_id)
    expected = [(6 + n) % 255 + 1 for n in range(600)]
    assert ids == expected and min(ids) == 1 and max(ids) == 255
    assert ids[ids.index(255) + 1] == 1


def test_without_tx_status_transmits_carry_frame_id_0() -> None:
    s = identified(1, tx_status=False)
    frames = frames_of(s.transmit((b"a", b"b")), 1)
    assert [f.frame_id for f in frames if isinstance(f, xbee.Tx16Request)] == [0, 0]
    s.disconnect()
    ids = [q.frame_id for q in frames_of(s.connect(T0), 1) if isinstance(q, xbee.AtCommand)]
    assert ids == [7, 8, 9, 10, 11, 12]  # AT queries always need their ids


def test_split_payloads_each_get_their_own_frame() -> None:
    s = identified(1)
    commands = [RobotCommand(i, forward=i / 10) for i in range(16)]
    payloads = encode_frames(42, commands)
    assert len(payloads) == 2
    out = s.transmit(payloads)
    assert out == xbee.tx16(payloads[0], frame_id=7) + xbee.tx16(payloads[1], frame_id=8)
    frames = frames_of(out, 1)
    assert frames == [
        xbee.Tx16Request(7, xbee.BROADCAST16, payloads[0]),
        xbee.Tx16Request(8, xbee.BROADCAST16, payloads[1]),
    ]


@pytest.mark.parametrize("mode", [1, 2])
def test_unicast_uses_tx64_to_the_configured_address(mode: int) -> None:
    s = identified(mode, address64=UNICAST)
    out = s.transmit((b"\x7e\x7d", b"xy"))
    assert frames_of(out, mode) == [
        xbee.Tx64Request(7, UNICAST, b"\x7e\x7d"),
        xbee.Tx64Request(8, UNICAST, b"xy"),
    ]
    assert out == xbee.tx64(b"\x7e\x7d", UNICAST, 7, mode) + xbee.tx64(b"xy", UNICAST, 8, mode)


def test_api_mode_2_escapes_every_special_byte() -> None:
    s = identified(2)
    payload = bytes([0x7E, 0x7D, 0x11, 0x13, 0x00, 0xFF, 0x7E])
    out = s.transmit((payload,))
    assert out == xbee.tx16(payload, frame_id=7, api_mode=2)
    assert out[0] == 0x7E and not ({0x7E, 0x11, 0x13} & set(out[1:]))
    assert out.count(0x7D) == 5  # the five specials of the payload, nothing else needs it here
    assert frames_of(out, 2) == [xbee.Tx16Request(7, xbee.BROADCAST16, payload)]
    # The same bytes unescaped are a different, shorter frame: mode 1 sends them as they are.
    assert len(identified(1).transmit((payload,))) == len(out) - 5


def test_a_payload_over_100_bytes_is_rejected_and_takes_no_frame_id() -> None:
    s = identified(1)
    with pytest.raises(PayloadRejected, match="101-byte payload, an RF frame carries 100"):
        s.transmit((b"ok", bytes(101)))
    (frame,) = frames_of(s.transmit((bytes(100),)), 1)
    assert isinstance(frame, xbee.Tx16Request) and frame.frame_id == 7


def test_tx_status_and_received_frames_are_counted() -> None:
    s = identified(2)
    data = b"".join(
        xbee.encode(f, 2)
        for f in (
            xbee.TxStatus(7, xbee.TX_SUCCESS),
            xbee.TxStatus(8, xbee.TX_SUCCESS),
            xbee.TxStatus(9, xbee.TX_NO_ACK),
            xbee.TxStatus(10, xbee.TX_CCA_FAILURE),
            xbee.TxStatus(11, xbee.TX_PURGED),
            xbee.Rx16(0x0003, 40, 0, b"\x7e\x11 battery ok"),
            xbee.Rx64(UNICAST, 41, 0, b"hello"),
            xbee.AtResponse(99, "CH", xbee.AT_OK, b"\x0c"),  # nobody asked
            xbee.Tx16Request(1, xbee.BROADCAST16, b"echo"),  # not a frame a module sends
        )
    )
    bad = bytearray(xbee.encode(xbee.TxStatus(12, xbee.TX_SUCCESS), 2))
    bad[-1] ^= 0x01
    before = s.counters()["rx_frames"]
    assert s.receive(b"\x00\x01" + data[:20], T0) == []
    assert s.receive(data[20:] + bytes(bad), T0 + 1) == []
    c = s.counters()
    assert (c["tx_ok"], c["tx_no_ack"], c["tx_cca_failure"], c["tx_other"]) == (2, 1, 1, 1)
    assert c["rx_rf"] == 2 and c["rx_unexpected"] == 2
    assert c["rx_frames"] - before == 9
    assert c["rx_garbage_bytes"] >= 2 and c["rx_bad_checksums"] == 1


@given(
    mode=st.sampled_from([1, 2]),
    unicast=st.booleans(),
    ticks=st.lists(st.lists(st.binary(max_size=100), max_size=3), max_size=20),
)
def test_every_payload_comes_out_in_order_in_its_own_frame(
    mode: int, unicast: bool, ticks: list[list[bytes]]
) -> None:
    s = identified(mode, address64=UNICAST if unicast else xbee.BROADCAST16)
    sent = [p for tick in ticks for p in tick]
    out = b"".join(s.transmit(tuple(tick)) for tick in ticks)
    frames = frames_of(out, mode)
    kind = xbee.Tx64Request if unicast else xbee.Tx16Request
    assert all(isinstance(f, kind) for f in frames)
    assert [f.data for f in frames if isinstance(f, kind)] == sent
    ids = [f.frame_id for f in frames if isinstance(f, kind)]
    assert ids == [(6 + n) % 255 + 1 for n in range(len(sent))]


# The TX status watch: a module that stops answering -------------------------------------------
TIMEOUT_NS = 500_000_000  # radio.tx_status_timeout_s default
TICK_NS = 16_000_000


def tx_status(frame_id: int, mode: int = 1, status: int = xbee.TX_SUCCESS) -> bytes:
    return xbee.encode(xbee.TxStatus(frame_id, status), mode)


def test_a_transmit_unanswered_for_the_timeout_makes_the_module_unresponsive_once() -> None:
    s = identified(1)
    assert s.timer() is None  # nothing sent, nothing awaited
    for n in range(3):
        s.transmit((b"tick",), T0 + n * TICK_NS)
    due = T0 + TIMEOUT_NS  # from the first frame still unanswered, not the last
    assert s.timer() == due
    assert s.handle_timer(due - 1) == []
    (event,) = s.handle_timer(due)
    assert isinstance(event, Unresponsive)
    assert event == Unresponsive(
        "no TX status within 0.5 s of a transmit (3 frames unanswered)", T0, 3
    )
    assert s.state == "unresponsive" and s.timer() is None
    assert s.handle_timer(due + TIMEOUT_NS) == []  # reported once
    assert s.counters().get("tx_ok", 0) == 0


def test_any_tx_status_clears_the_watch_and_the_next_transmit_starts_it_again() -> None:
    s = identified(2)
    s.transmit((b"a", b"b"), T0)  # frame ids 7 and 8
    assert s.receive(tx_status(7, 2, xbee.TX_CCA_FAILURE), T0 + 1) == []  # an answer is an answer
    assert s.timer() is None and s.handle_timer(T0 + 10 * TIMEOUT_NS) == []
    later = T0 + 2 * TIMEOUT_NS
    s.transmit((b"c",), later)
    assert s.timer() == later + TIMEOUT_NS
    assert s.state == "ready"


def test_a_status_read_at_the_deadline_counts_before_the_verdict() -> None:
    s = identified(1)
    s.transmit((b"a",), T0)
    assert s.receive(tx_status(7), T0 + TIMEOUT_NS) == []  # in time, even if read at the deadline
    s.transmit((b"b",), T0 + TIMEOUT_NS)
    # Bytes that carry no TX status, read after the deadline, bring the verdict with them.
    robot = xbee.encode(xbee.Rx16(0x0003, 40, 0, b"reply"), 1)
    (event,) = s.receive(robot, T0 + 2 * TIMEOUT_NS)
    assert isinstance(event, Unresponsive) and event.since_ns == T0 + TIMEOUT_NS
    assert s.counters()["rx_rf"] == 1


def test_the_timeout_is_a_setting() -> None:
    s = identified(1, tx_status_timeout_s=0.05)
    s.transmit((b"a",), T0)
    assert s.timer() == T0 + 50_000_000
    (event,) = s.handle_timer(T0 + 50_000_000)
    assert isinstance(event, Unresponsive) and "within 0.05 s" in event.reason


def test_no_watch_without_tx_status_untimed_or_before_the_module_is_identified() -> None:
    quiet = identified(1, tx_status=False)  # frame id 0: the module sends no status to wait for
    quiet.transmit((b"a",), T0)
    assert quiet.timer() is None and quiet.handle_timer(T0 + 10 * TIMEOUT_NS) == []
    untimed = identified(1)  # the benchmark frames without a time
    untimed.transmit((b"a",))
    assert untimed.timer() is None
    fresh = session(1)
    fresh.transmit((b"a",), T0)
    assert fresh.timer() is None  # idle: nothing to judge
    queries = fresh.connect(T0 + 1)  # a new port forgets the old port's frames
    assert fresh.timer() == T0 + 1 + 500_000_000  # the handshake deadline only
    assert fresh.receive(answers(queries, 1), T0 + 2) == [Identified({**MODULE, "AP": 1})]
    assert fresh.timer() is None


def test_disconnect_forgets_the_watch() -> None:
    s = identified(1)
    s.transmit((b"a",), T0)
    s.disconnect()
    assert s.timer() is None and s.handle_timer(T0 + TIMEOUT_NS) == []
    s.receive(answers(s.connect(T0 + 1), 1), T0 + 2)
    assert s.state == "ready" and s.timer() is None


@given(
    steps=st.lists(
        st.tuples(st.sampled_from(["tx", "status", "check"]), st.integers(0, 300_000_000)),
        max_size=60,
    )
)
def test_the_watch_follows_the_first_transmit_after_the_last_status(
    steps: list[tuple[str, int]],
) -> None:
    """Against a two-line model: the deadline is the first transmit after the last TX status
    plus the timeout, and the verdict comes exactly once, when a check is at or past it."""
    s = identified(1)
    now, since, verdicts = T0, None, 0
    for op, dt in steps:
        now += dt
        if op == "tx":
            s.transmit((b"x",), now)
            since = now if since is None else since
        elif op == "status":
            assert s.receive(tx_status(1), now) == []  # any frame id: every status counts
            since = None
        else:
            events = s.handle_timer(now)
            expected = since is not None and now >= since + TIMEOUT_NS
            assert [type(e) for e in events] == ([Unresponsive] if expected else [])
            if expected:
                verdicts += 1
                break
        assert s.timer() == (None if since is None else since + TIMEOUT_NS)
    assert verdicts <= 1
