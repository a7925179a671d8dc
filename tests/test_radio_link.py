"""The XBee link over a real pseudo-terminal with the emulated module on the other end."""

from __future__ import annotations

import ast
import asyncio
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import get_args

import pytest

from susano_ai.clock import ManualClock
from susano_ai.radio.backends import BACKENDS, make_link
from susano_ai.radio.base import NullLink
from susano_ai.radio.emulator import RfPayload, XBeeEmulator
from susano_ai.radio.link import XBeeLink
from susano_ai.radio.payload import decode_frame, encode_frames
from susano_ai.radio.simlink import GrSimLink, SimProtocolLink
from susano_ai.radio.types import RobotCommand
from susano_ai.settings import RadioBackend, RadioSettings

TICK_NS = 16_000_000
GUARD_S = 5.0


def team(seq: int, n: int = 11) -> list[RobotCommand]:
    """A different, exactly representable command set for every tick."""
    return [
        RobotCommand(
            i,
            forward=((seq * 7 + i) % 6001 - 3000) / 1000,
            left=((seq * 13 + i) % 4001 - 2000) / 1000,
            angular=((seq + i * 97) % 12001 - 6000) / 1000,
            kick=(seq % 3) * 1.5 if i == seq % n else 0.0,
            stop=(seq + i) % 17 == 0,
        )
        for i in range(n)
    ]


async def until(predicate: Callable[[], bool], guard_s: float = GUARD_S) -> None:
    """Yield to the loop until ``predicate`` holds; fail after a generous guard."""
    deadline = time.monotonic() + guard_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached within the guard time")
        await asyncio.sleep(0.001)


def statuses(rig: Rig) -> int:
    c = rig.link.status().counters
    return sum(c.get(k, 0) for k in ("tx_ok", "tx_no_ack", "tx_cca_failure", "tx_other"))


@dataclass
class Rig:
    emu: XBeeEmulator
    link: XBeeLink
    task: asyncio.Task[None]
    rf: asyncio.Queue[RfPayload]
    states: list[str] = field(default_factory=list)
    state_changed: asyncio.Event = field(default_factory=asyncio.Event)

    async def wait_state(self, state: str, guard_s: float = GUARD_S) -> float:
        """Wait for the link to reach ``state``; returns the monotonic time it did."""
        async with asyncio.timeout(guard_s):
            while self.link.status().state != state:
                self.state_changed.clear()
                await self.state_changed.wait()
        return time.monotonic()


@pytest.fixture
async def rig_factory(tmp_path: Path) -> AsyncIterator[Callable[..., object]]:
    rigs: list[Rig] = []

    async def make(emu_mode: int = 1, link_mode: int | None = None, **settings: object) -> Rig:
        rf: asyncio.Queue[RfPayload] = asyncio.Queue()
        port_file = tmp_path / f"xbee-port-{len(rigs)}"
        emu = XBeeEmulator(api_mode=emu_mode, on_rf=rf.put_nowait, port_file=port_file)
        await emu.start()
        # A generous TX status timeout: a loaded machine that stalls this loop between a write
        # and its status must not make these tests see a hung module (tests/faults does that).
        settings.setdefault("tx_status_timeout_s", GUARD_S)
        cfg = replace(
            RadioSettings(),
            port_file=str(port_file),
            api_mode=link_mode or emu_mode,
            **settings,  # type: ignore[arg-type]
        )
        rig = Rig(emu, None, None, rf)  # type: ignore[arg-type]

        def on_state(state: str) -> None:
            rig.states.append(state)
            rig.state_changed.set()

        rig.link = XBeeLink(cfg, on_state=on_state)
        rig.task = asyncio.create_task(rig.link.run())
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        await rig.link.close()
        async with asyncio.timeout(GUARD_S):
            await rig.task  # run() returns after close() and never raised
        await rig.emu.stop()


@pytest.mark.parametrize("mode", [1, 2])
async def test_1000_ticks_arrive_intact(rig_factory: Callable[..., object], mode: int) -> None:
    """At the tick rate the previous frame is always written before the next one comes: every
    frame arrives, none is replaced or dropped. The 16 ms spacing lives on the manual clock; the
    test only waits for each frame to come out of the pty before sending the next one."""
    rig: Rig = await rig_factory(mode)  # type: ignore[misc]
    await rig.wait_state("open")
    clock = ManualClock()
    for seq in range(1000):
        clock.advance(TICK_NS)
        commands = team(seq)
        rig.link.send(commands, encode_frames(seq, commands), clock.now_ns())
        async with asyncio.timeout(GUARD_S):
            got = await rig.rf.get()
        assert got.dest == 0xFFFF and not got.wide
        frame = decode_frame(got.data)
        assert frame.seq == seq
        assert frame.commands == tuple(commands)
    await until(lambda: rig.link.status().counters.get("tx_ok", 0) == 1000)
    c = rig.link.status().counters
    assert c["sent"] == 1000
    assert c.get("replaced", 0) == 0 and c.get("dropped_down", 0) == 0
    assert c["rx_garbage_bytes"] == 0 and c["rx_bad_checksums"] == 0
    assert "AP=" + str(mode) in rig.link.status().detail


async def test_a_burst_faster_than_the_port_replaces_never_queues(
    rig_factory: Callable[..., object],
) -> None:
    rig: Rig = await rig_factory(2)  # type: ignore[misc]
    await rig.wait_state("open")
    for seq in range(1000):  # no yield: the writer cannot keep up
        commands = team(seq)
        rig.link.send(commands, encode_frames(seq, commands), seq * TICK_NS)
    seqs: list[int] = []
    while not seqs or seqs[-1] != 999:
        async with asyncio.timeout(GUARD_S):
            seqs.append(decode_frame((await rig.rf.get()).data).seq)
    c = rig.link.status().counters
    assert seqs == sorted(seqs) and len(seqs) < 10  # the newest frame, not a backlog
    assert c["sent"] == 1000 and c["replaced"] >= 1000 - len(seqs) - 1


async def test_more_than_eleven_robots_go_in_two_frames_with_one_sequence(
    rig_factory: Callable[..., object],
) -> None:
    rig: Rig = await rig_factory(1)  # type: ignore[misc]
    await rig.wait_state("open")
    commands = team(5, n=16)
    rig.link.send(commands, encode_frames(42, commands), 0)
    async with asyncio.timeout(GUARD_S):
        first, second = (
            decode_frame((await rig.rf.get()).data),
            decode_frame((await rig.rf.get()).data),
        )
    assert first.seq == second.seq == 42
    assert first.commands + second.commands == tuple(commands)
    assert all(len(p) <= 100 for p in encode_frames(42, commands))


async def test_garbage_and_bad_frames_from_the_module_are_skipped(
    rig_factory: Callable[..., object],
) -> None:
    rig: Rig = await rig_factory(1)  # type: ignore[misc]
    await rig.wait_state("open")
    rig.emu.corrupt_output(3)  # the first three TX status frames carry a wrong checksum
    for seq in range(50):
        if seq >= 10:  # then garbage, some of it with false start bytes, before every frame
            rig.emu.write_raw(b"\x00noise\x7e\x00" if seq % 2 else b"\xff\xfe")
        commands = team(seq)
        rig.link.send(commands, encode_frames(seq, commands), seq * TICK_NS)
        async with asyncio.timeout(GUARD_S):
            assert decode_frame((await rig.rf.get()).data).seq == seq
        if seq == 9:
            await until(lambda: rig.link.status().counters.get("tx_ok", 0) == 7)
            assert rig.link.status().counters["rx_bad_checksums"] == 3
    # Every TX status after the garbage still arrives.
    await until(lambda: rig.link.status().counters.get("tx_ok", 0) == 47)
    c = rig.link.status().counters
    assert c["rx_garbage_bytes"] >= 20 * 2 + 20 * 8
    assert rig.link.status().state == "open"


async def test_tx_status_counts_cca_failures_and_missing_acks(
    rig_factory: Callable[..., object],
) -> None:
    rig: Rig = await rig_factory(2, address64=0x0013A20040A1B2C3)  # type: ignore[misc]
    await rig.wait_state("open")
    rig.emu.fail_cca(3)
    rig.emu.drop_rf(2)
    for seq in range(10):
        commands = team(seq, n=3)
        rig.link.send(commands, encode_frames(seq, commands), seq * TICK_NS)
        await until(lambda s=seq: statuses(rig) == s + 1)  # type: ignore[misc]
    c = rig.link.status().counters
    assert (c["tx_cca_failure"], c["tx_no_ack"], c["tx_ok"]) == (3, 2, 5)
    delivered = [rig.rf.get_nowait() for _ in range(rig.rf.qsize())]
    assert [decode_frame(p.data).seq for p in delivered] == [5, 6, 7, 8, 9]
    assert all(p.wide and p.dest == 0x0013A20040A1B2C3 for p in delivered)


async def test_unplug_during_a_burst_is_detected_at_once_and_the_link_comes_back(
    rig_factory: Callable[..., object], caplog: pytest.LogCaptureFixture
) -> None:
    rig: Rig = await rig_factory(1)  # type: ignore[misc]
    await rig.wait_state("open")
    seq = 0
    sent_at_detection: list[int] = []

    async def ticks() -> None:
        nonlocal seq
        while True:
            commands = team(seq)
            rig.link.send(commands, encode_frames(seq, commands), seq * TICK_NS)
            seq += 1
            await asyncio.sleep(0.002)  # pacing of the burst, not synchronisation

    burst = asyncio.create_task(ticks())
    try:
        for _ in range(20):
            async with asyncio.timeout(GUARD_S):
                await rig.rf.get()
        seq_at_unplug = seq
        t_unplug = time.monotonic()
        rig.emu.unplug()
        t_down = await rig.wait_state("down")
        sent_at_detection.append(seq)
        detail = rig.link.status().detail
        # Detected by the failed read or the failed write itself (whichever the loop runs first):
        # no timeout is involved, so at most a tick or two went by (a timeout-based detection
        # would need hundreds of them).
        assert "port lost" in detail
        assert "no data" in detail or "write failed" in detail, detail
        assert seq - seq_at_unplug <= 3
        # The tick goes on and its frames are dropped, never queued.
        await until(lambda: rig.link.status().counters.get("dropped_down", 0) >= 20)
        while not rig.rf.empty():
            rig.rf.get_nowait()
        t_replug = time.monotonic()
        rig.emu.replug()
        t_open = await rig.wait_state("open")
        seq_at_open = seq
        async with asyncio.timeout(GUARD_S):
            after = decode_frame((await rig.rf.get()).data).seq
        assert after >= seq_at_open - 1  # nothing from the dead period came through
        assert not burst.done()  # no exception escaped into the tick
    finally:
        burst.cancel()
        with pytest.raises(asyncio.CancelledError):
            await burst
    c = rig.link.status().counters
    assert c["losses"] == 1 and c["opens"] == 2
    # A failed write reaches the link as a counted transport error, not an asyncio traceback.
    assert not [r for r in caplog.records if r.name == "asyncio" and r.levelname == "ERROR"]
    detect_ms = (t_down - t_unplug) * 1e3
    back_ms = (t_open - t_replug) * 1e3
    print(f"unplug detected in {detect_ms:.2f} ms, back {back_ms:.1f} ms after the replug")
    assert detect_ms < 1000  # measured ~0.2 ms; only a sanity bound on a noisy machine
    assert back_ms < 3000  # measured ~50-100 ms (backoff wakes when the port reappears)


async def test_transport_errors_of_its_own_port_are_counted_and_others_pass_on(
    rig_factory: Callable[..., object],
) -> None:
    """pyserial-asyncio reports a failed write to the loop's exception handler before it calls
    ``connection_lost``; the link takes those reports for its own port while ``run()`` lasts, and
    hands everything else to the handler that was installed before it."""
    loop = asyncio.get_running_loop()
    seen: list[dict[str, object]] = []
    loop.set_exception_handler(lambda _loop, context: seen.append(context))
    try:
        rig: Rig = await rig_factory(1)  # type: ignore[misc]
        await rig.wait_state("open")
        proto = rig.link._proto
        assert proto is not None
        error = OSError(5, "Input/output error")
        loop.call_exception_handler(
            {"message": "Fatal write error", "exception": error, "protocol": proto}
        )
        assert rig.link.status().counters["transport_errors"] == 1 and seen == []
        bug = {
            "message": "protocol.resume_writing() failed",
            "exception": KeyError("x"),
            "protocol": proto,
        }
        loop.call_exception_handler(bug)
        other = {"message": "someone else's", "exception": error}
        loop.call_exception_handler(other)
        assert seen == [bug, other]
        await rig.link.close()
        async with asyncio.timeout(GUARD_S):
            await rig.task
        loop.call_exception_handler(other)  # run() ended: the previous handler is back
        assert seen == [bug, other, other]
    finally:
        loop.set_exception_handler(None)


async def test_refuses_a_module_in_the_other_api_mode(rig_factory: Callable[..., object]) -> None:
    rig: Rig = await rig_factory(emu_mode=1, link_mode=2, at_timeout_s=0.5)  # type: ignore[misc]
    await rig.wait_state("opening")
    await rig.wait_state("down")
    status = rig.link.status()
    assert "API mode 1" in status.detail and "radio.api_mode is 2" in status.detail
    rig.link.send(team(0), encode_frames(0, team(0)), 0)
    assert rig.link.status().counters["dropped_down"] == 1
    assert rig.emu.counters.rf_delivered == 0


async def test_a_mute_module_is_given_up_with_a_clear_message(
    rig_factory: Callable[..., object],
) -> None:
    rig: Rig = await rig_factory(emu_mode=1, at_timeout_s=0.1)  # type: ignore[misc]
    rig.emu.set_answering(False)
    await rig.wait_state("opening")
    await rig.wait_state("down")
    assert "no answer to AT AP" in rig.link.status().detail
    rig.emu.set_answering(True)
    await rig.wait_state("open")  # the backoff retries and gets in once the module answers


async def test_missing_port_retries_with_backoff(tmp_path: Path) -> None:
    cfg = RadioSettings(port=str(tmp_path / "no-such-tty"), reopen_min_s=0.01, reopen_max_s=0.04)
    link = XBeeLink(cfg)
    task = asyncio.create_task(link.run())
    await until(lambda: link.status().counters.get("reopen_attempts", 0) >= 4)
    link.send(team(0), encode_frames(0, team(0)), 0)
    status = link.status()
    assert status.state == "down" and "no-such-tty" in status.detail
    assert status.counters["dropped_down"] == 1
    await link.close()
    async with asyncio.timeout(GUARD_S):
        await task


async def test_emulator_answers_identity_and_refuses_unknown_commands() -> None:
    from susano_ai.radio import xbee

    emu = XBeeEmulator(api_mode=2)
    port = await emu.start()
    reader, writer = await _open_raw(port)
    try:
        for fid, cmd in enumerate(["AP", "HV", "VR", "MY", "CH", "ID", "QQ"], start=1):
            writer.write(xbee.encode(xbee.AtCommand(fid, cmd), 2))
        framer = xbee.XBeeFramer(api_mode=2)
        got: list[xbee.XBeeFrame] = []
        async with asyncio.timeout(GUARD_S):
            while len(got) < 7:
                got += framer.feed(await reader.read(256))
    finally:
        writer.close()
        await emu.stop()
    by_cmd = {f.command: f for f in got if isinstance(f, xbee.AtResponse)}
    assert by_cmd["AP"].value == b"\x02"
    assert by_cmd["CH"].value == b"\x0c" and len(by_cmd["ID"].value) == 2
    assert by_cmd["QQ"].status == xbee.AT_INVALID_COMMAND


async def _open_raw(port: str) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
    import serial_asyncio

    reader, writer = await serial_asyncio.open_serial_connection(url=port, baudrate=115200)
    return reader, writer


async def test_send_writes_exactly_the_payloads_it_is_given_one_frame_each(
    rig_factory: Callable[..., object],
) -> None:
    rig: Rig = await rig_factory(2)  # type: ignore[misc]
    await rig.wait_state("open")
    payloads = (b"\x7e\x7d\x11\x13", bytes(range(100)), b"")
    rig.link.send([], payloads, 0)
    async with asyncio.timeout(GUARD_S):
        got = [await rig.rf.get() for _ in payloads]
    assert tuple(p.data for p in got) == payloads
    ids = [p.frame_id for p in got]
    assert len(set(ids)) == 3 and 0 not in ids  # one frame, one frame id each
    await until(lambda: statuses(rig) == 3)
    assert rig.link.status().counters["sent"] == 1  # one tick


async def test_a_payload_over_100_bytes_is_counted_as_rejected_never_raised(
    rig_factory: Callable[..., object],
) -> None:
    rig: Rig = await rig_factory(1)  # type: ignore[misc]
    await rig.wait_state("open")
    rig.link.send([], (b"fits", bytes(101)), 0)  # the whole tick is refused, nothing written
    status = rig.link.status()
    assert status.counters["rejected"] == 1 and status.counters.get("sent", 0) == 0
    assert status.detail == "payload refused: 101-byte payload, an RF frame carries 100"
    commands = team(1)
    rig.link.send(commands, encode_frames(1, commands), TICK_NS)
    async with asyncio.timeout(GUARD_S):
        assert decode_frame((await rig.rf.get()).data).seq == 1  # the next tick goes out
    assert rig.emu.counters.rf_delivered == 1 and rig.link.status().state == "open"


async def test_null_link_counts_and_factory_picks_backends() -> None:
    null = make_link(RadioSettings(backend="none"), "blue")
    assert isinstance(null, NullLink)
    null.send([], (), 0)
    assert null.status().counters["sent"] == 1 and null.status().state == "disabled"
    await null.close()
    await null.run()  # returns at once after close()
    assert isinstance(make_link(RadioSettings(backend="xbee"), "blue"), XBeeLink)
    sim = make_link(RadioSettings(backend="sim"), "yellow")
    assert isinstance(sim, SimProtocolLink) and sim.port == 10302
    assert isinstance(make_link(RadioSettings(backend="grsim"), "yellow"), GrSimLink)


async def test_corrupted_rf_is_caught_by_the_payload_crc_and_replies_are_counted(
    rig_factory: Callable[..., object],
) -> None:
    from susano_ai.radio.payload import PayloadError

    rig: Rig = await rig_factory(2)  # type: ignore[misc]
    await rig.wait_state("open")
    rig.emu.corrupt_rf(1)
    for seq in range(2):
        commands = team(seq)
        rig.link.send(commands, encode_frames(seq, commands), seq * TICK_NS)
        async with asyncio.timeout(GUARD_S):
            got = await rig.rf.get()
        if seq == 0:
            with pytest.raises(PayloadError) as info:
                decode_frame(got.data)
            assert info.value.reason == "bad_checksum"
        else:
            assert decode_frame(got.data).seq == 1
    rig.emu.send_rx16(b"\x7e\x11 battery ok", source=0x0003)
    await until(lambda: rig.link.status().counters.get("rx_rf", 0) == 1)


def test_the_registry_names_every_backend_and_refuses_others() -> None:
    assert set(BACKENDS) == set(get_args(RadioBackend))
    with pytest.raises(ValueError, match="unknown radio backend 'pigeon'"):
        make_link(replace(RadioSettings(), backend="pigeon"), "blue")  # type: ignore[arg-type]
    made: list[tuple[str, object]] = []

    def fake(settings: RadioSettings, team_color: str, log: object) -> NullLink:
        made.append((team_color, log))
        return NullLink()

    link = make_link(RadioSettings(backend="xbee"), "yellow", "log", backends={"xbee": fake})
    assert isinstance(link, NullLink) and made == [("yellow", "log")]


def _radio_imports(path: Path) -> set[str]:
    """The susano_ai.radio modules ``path`` imports, at the top or inside functions."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from .x / from ..radio.x inside susano_ai/radio
                base = ".".join(["susano_ai", "radio"][: 3 - node.level] + ([base] if base else []))
            names = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        found |= {n.removeprefix("susano_ai.radio.") for n in names if n.startswith(RADIO)}
    return found & {p.stem for p in RADIO_DIR.glob("*.py")}


RADIO = "susano_ai.radio."
RADIO_DIR = Path(__file__).parent.parent / "susano_ai" / "radio"


def test_radio_modules_import_no_cycle_and_the_session_and_health_do_no_io() -> None:
    graph = {p.stem: _radio_imports(p) for p in RADIO_DIR.glob("*.py")}
    assert graph["backends"] >= {"link", "simlink", "base"}
    done: set[str] = set()

    def visit(module: str, path: tuple[str, ...]) -> None:
        assert module not in path, f"import cycle: {' -> '.join((*path, module))}"
        if module not in done:
            for imported in graph[module]:
                visit(imported, (*path, module))
            done.add(module)

    for module in graph:
        visit(module, ())
    for pure in ("session.py", "health.py"):
        tree = ast.parse((RADIO_DIR / pure).read_text())
        top = {
            name.split(".")[0]
            for node in ast.walk(tree)
            for name in (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
        }
        assert not top & {"asyncio", "socket", "serial", "serial_asyncio", "threading", "time"}
