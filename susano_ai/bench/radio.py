"""``susano-ai bench radio``: the cost of one tick's radio output for 11 robots.

Per tick: ``encode_frame`` (the payload), the XBee API frame (``XBeeSession.transmit``: a TX16
broadcast with the next frame id, escaped in API mode 2), and ``os.write`` of the frame to a
pseudo-terminal with the emulated XBee reading the other end (or to /dev/null). Between ticks
the benchmark waits, untimed, for the emulator to receive the frame, as the 16 ms tick would.
A second pass times ``XBeeLink.send`` itself (the session's framing plus the hand-off to the
pyserial-asyncio transport, whose write happens right after in the event loop).
Medians and 99th percentiles in µs; the target is a total under 50 µs.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from ..radio.emulator import RfPayload, XBeeEmulator
from ..radio.link import XBeeLink
from ..radio.payload import encode_frame, encode_frames
from ..radio.session import XBeeSession
from ..radio.types import RobotCommand
from ..settings import RadioSettings
from ..stats import median, percentile

TARGET_US = 50.0


def _stats(values: list[float]) -> dict[str, float]:
    return {
        "median": round(median(values), 2),
        "p99": round(percentile(values, 99), 2),
        "max": round(max(values), 2),
    }


def _commands(tick: int) -> list[RobotCommand]:
    return [
        RobotCommand(
            i,
            forward=((tick + i) % 300) / 100 - 1.5,
            left=((tick * 3 + i) % 300) / 100 - 1.5,
            angular=((tick * 7 + i) % 1200) / 100 - 6.0,
            kick=3.0 if (tick + i) % 50 == 0 else 0.0,
            dribbler=0.5 if i % 3 == 0 else 0.0,
        )
        for i in range(11)
    ]


async def _bench_mode(mode: int, ticks: int, target: str) -> dict[str, Any]:
    timer = time.perf_counter_ns
    got: asyncio.Queue[RfPayload] = asyncio.Queue()
    emu = XBeeEmulator(api_mode=mode, on_rf=got.put_nowait)
    encode_us: list[float] = []
    frame_us: list[float] = []
    write_us: list[float] = []
    total_us: list[float] = []
    send_us: list[float] = []
    session = XBeeSession(RadioSettings(api_mode=mode))
    await emu.start()
    try:
        fd = os.open(target if target == "/dev/null" else emu.port, os.O_RDWR | os.O_NOCTTY)
        try:
            for tick in range(ticks):
                commands = _commands(tick)
                t0 = timer()
                payload = encode_frame(tick, commands)
                t1 = timer()
                frame = session.transmit((payload,))
                t2 = timer()
                os.write(fd, frame)
                t3 = timer()
                encode_us.append((t1 - t0) / 1e3)
                frame_us.append((t2 - t1) / 1e3)
                write_us.append((t3 - t2) / 1e3)
                total_us.append((t3 - t0) / 1e3)
                if target != "/dev/null":
                    async with asyncio.timeout(5.0):
                        await got.get()  # untimed: the frame went through the pty
        finally:
            os.close(fd)
        # Second pass: the link the tick really calls (payload encoded by the tick, as there).
        with tempfile.TemporaryDirectory() as tmp:
            port_file = Path(tmp) / "port"
            port_file.write_text(emu.port)
            opened = asyncio.Event()
            link = XBeeLink(
                RadioSettings(port_file=str(port_file), api_mode=mode),
                on_state=lambda state: opened.set() if state == "open" else None,
            )
            task = asyncio.create_task(link.run())
            try:
                async with asyncio.timeout(5.0):
                    await opened.wait()
                while not got.empty():
                    got.get_nowait()
                for tick in range(ticks):
                    commands = _commands(tick)
                    frames = encode_frames(tick, commands)
                    t0 = timer()
                    link.send(commands, frames, tick * 16_000_000)
                    send_us.append((timer() - t0) / 1e3)
                    async with asyncio.timeout(5.0):
                        await got.get()
            finally:
                await link.close()
                await task
    finally:
        await emu.stop()
    return {
        "api_mode": mode,
        "payload_bytes": len(encode_frame(0, _commands(0))),
        "encode_us": _stats(encode_us),
        "frame_us": _stats(frame_us),
        "write_us": _stats(write_us),
        "total_us": _stats(total_us),
        "link_send_us": _stats(send_us),
    }


def run_radio_bench(
    ticks: int = 5000, modes: tuple[int, ...] = (1, 2), target: str = "pty"
) -> dict[str, Any]:
    results = [asyncio.run(_bench_mode(mode, ticks, target)) for mode in modes]
    return {"bench": "radio", "robots": 11, "ticks": ticks, "target": target, "modes": results}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--ticks", type=int, default=5000, metavar="N", help="ticks per mode (5000)"
    )
    parser.add_argument(
        "--mode", choices=["1", "2", "both"], default="both", help="XBee API mode (both)"
    )
    parser.add_argument(
        "--target",
        choices=["pty", "/dev/null"],
        default="pty",
        help="write to a pty with the emulated XBee on the other end (default) or /dev/null",
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args: argparse.Namespace) -> int:
    if args.ticks < 1:
        print("susano-ai bench radio: --ticks must be at least 1")
        return 2
    modes = (1, 2) if args.mode == "both" else (int(args.mode),)
    try:
        result = run_radio_bench(args.ticks, modes, args.target)
    except (OSError, TimeoutError) as exc:
        print(f"susano-ai bench radio: {exc}")
        return 1
    if getattr(args, "json", False):
        print(json.dumps(result))
        return 0
    print(f"radio: 11 robots, {result['ticks']} ticks per mode, written to {args.target}")
    for m in result["modes"]:
        t = m["total_us"]
        verdict = "within" if t["median"] < TARGET_US else "ABOVE"
        lines = [f"  API mode {m['api_mode']} ({m['payload_bytes']}-byte payload):"]
        for label, key in (("encode", "encode_us"), ("frame", "frame_us"), ("write", "write_us")):
            lines.append(
                f"    {label:<7} median {m[key]['median']:6.2f} µs  p99 {m[key]['p99']:6.2f}"
            )
        lines.append(
            f"    total   median {t['median']:6.2f} µs  p99 {t['p99']:6.2f}  "
            f"({verdict} the {TARGET_US:.0f} µs target)"
        )
        send = m["link_send_us"]
        lines.append(f"    XBeeLink.send  median {send['median']:6.2f} µs  p99 {send['p99']:6.2f}")
        print("\n".join(lines))
    return 0
