"""``susano-ai bench soak``: the simulator and the daemon for a long run, robots moving throughout.

It writes a scenario in which every robot shuttles between two spots on a timed schedule (a new
target every ``--leg-s`` seconds) among looping opponents, runs ``susano-ai sim`` on it as a child
process for ``--minutes``, samples the resident memory of the daemon process (and of the
simulator it starts) from ``/proc``, and reads the recording afterwards. Reported per window of
``--window-minutes``: ticks, missed and late ticks, lateness p50 / p99 / max, how far the robots
drove, the resident memory, and every loss counter of the tick records (drops, rejections,
errors) as its increase in that window; at the end the totals, the memory growth and whether the
recording is complete.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..proto import susano_record_pb2 as pb
from ..recording.reader import RecordingReader
from ..recording.records import proto_to_tick
from ..stats import percentile
from ..tick.record import TOPIC_TICK, TickRecord
from ..vision.multicast import free_udp_port

# Counter names that count something lost, refused or gone wrong (a substring match).
LOSS_WORDS = (
    "drop",
    "lost",
    "reject",
    "error",
    "overflow",
    "missed",
    "late",
    "fail",
    "gap",
    "restart",
)
ROBOTS = ((1, -3000.0, 3000.0, -2400.0), (2, -3000.0, 3000.0, 0.0), (3, -3000.0, 3000.0, 2400.0))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--minutes", type=float, default=60.0, help="length of the run (60)")
    parser.add_argument(
        "--window-minutes", type=float, default=10.0, help="report window (10 minutes)"
    )
    parser.add_argument("--leg-s", type=float, default=5.0, help="seconds per shuttle leg (5)")
    parser.add_argument("--sample-s", type=float, default=5.0, help="memory sample period (5)")
    parser.add_argument(
        "--dir", type=Path, default=None, help="where the recording goes (a temporary folder)"
    )
    parser.add_argument("--keep", action="store_true", help="keep the recording afterwards")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="report as JSON")


def scenario_toml(minutes: float, leg_s: float) -> str:
    """Three robots crossing the field and back on a timed schedule among two looping
    opponents, for ``minutes`` (plus a little)."""
    legs = min(int(minutes * 60.0 / leg_s) + 2, int(3600.0 / leg_s))  # schedules end at 1 h
    lines = [
        'name = "soak"',
        'field = "div-a-2026"',
        f"timeout_s = {min(3600.0, max(20.0, minutes * 60.0 + 30.0)):.1f}",
    ]
    for rid, x0, x1, y in ROBOTS:
        schedule = ", ".join(
            f"[{(k + 1) * leg_s:.1f}, {x1 if k % 2 == 0 else x0:.1f}, {y:.1f}]" for k in range(legs)
        )
        lines += [
            "",
            "[[robots]]",
            f"id = {rid}",
            f"start = [{x0:.1f}, {y:.1f}]",
            f"target = [{x1:.1f}, {y:.1f}]",
            f"schedule = [{schedule}]",
        ]
    for oid, (px, py, wx, wy) in enumerate(
        ((0.0, -1200.0, 0.0, 1200.0), (1500.0, 2000.0, 1500.0, -2000.0))
    ):
        lines += [
            "",
            "[[obstacles]]",
            f"id = {oid}",
            f"pos = [{px:.1f}, {py:.1f}]",
            f"waypoints = [[{wx:.1f}, {wy:.1f}]]",
            "speed = 0.8",
            "loop = true",
        ]
    lines += ["", "[[obstacles]]", "id = 2", "pos = [-1000.0, 1200.0]"]
    return "\n".join(lines) + "\n"


def rss_kib(pid: int) -> int | None:
    """Resident memory of a process (KiB), from /proc; None when it is gone or not told."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    m = re.search(r"^VmRSS:\s+(\d+) kB", text, re.M)
    return int(m.group(1)) if m else None


def children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


@dataclass
class Sampler:
    """Samples the daemon's (and its children's) resident memory every ``period_s``."""

    pid: int
    period_s: float
    samples: list[tuple[float, int, int]] = field(default_factory=list)  # (s, daemon, sim)
    _stop: threading.Event = field(default_factory=threading.Event)

    def run(self) -> None:
        t0 = time.monotonic()
        while not self._stop.wait(self.period_s):
            own = rss_kib(self.pid)
            if own is None:
                return
            sim = sum(rss_kib(c) or 0 for c in children(self.pid))
            self.samples.append((time.monotonic() - t0, own, sim))

    def stop(self) -> None:
        self._stop.set()


@dataclass
class Window:
    start_s: float
    ticks: int = 0
    lateness_ns: list[int] = field(default_factory=list)
    distance_mm: float = 0.0
    counts_first: dict[str, int] = field(default_factory=dict)
    counts_last: dict[str, int] = field(default_factory=dict)

    def report(self, rss: list[tuple[float, int, int]], length_s: float) -> dict[str, Any]:
        lat = self.lateness_ns
        inside = [s for s in rss if self.start_s <= s[0] < self.start_s + length_s]
        losses = {
            k: v - self.counts_first.get(k, 0)
            for k, v in sorted(self.counts_last.items())
            if is_loss(k)
        }
        return {
            "start_min": round(self.start_s / 60.0, 2),
            "ticks": self.ticks,
            "missed_ticks": losses.get("missed_ticks", 0),
            "late_ticks": losses.get("late_ticks", 0),
            "lateness_us": {
                "p50": round(percentile(lat, 50) / 1e3, 1) if lat else None,
                "p99": round(percentile(lat, 99) / 1e3, 1) if lat else None,
                "max": round(max(lat) / 1e3, 1) if lat else None,
            },
            "distance_m": round(self.distance_mm / 1000.0, 1),
            "rss_mib": round(inside[-1][1] / 1024.0, 1) if inside else None,
            "losses": {k: v for k, v in losses.items() if v},
        }


def is_loss(name: str) -> bool:
    return any(word in name for word in LOSS_WORDS)


def windows(ticks: Iterable[TickRecord], length_s: float) -> Iterator[Window]:
    """The tick records cut into windows of ``length_s`` from the first tick."""
    t0: int | None = None
    current: Window | None = None
    last_pos: dict[int, tuple[float, float]] = {}
    for rec in ticks:
        t0 = rec.t_ns if t0 is None else t0
        start = math.floor((rec.t_ns - t0) / 1e9 / length_s) * length_s
        if current is None or start != current.start_s:
            if current is not None:
                yield current
            current = Window(start, counts_first=dict(current.counts_last if current else {}))
        current.ticks += 1
        current.lateness_ns.append(rec.lateness_ns)
        current.counts_last = dict(rec.counts)
        if rec.world is not None:
            for r in rec.world.own:
                if r.id in last_pos:
                    current.distance_mm += math.dist(last_pos[r.id], (r.x, r.y))
                last_pos[r.id] = (r.x, r.y)
    if current is not None:
        yield current


def run(args: argparse.Namespace) -> int:
    if not (args.minutes > 0 and args.window_minutes > 0 and args.leg_s > 0):
        print("susano-ai bench soak: --minutes, --window-minutes, --leg-s must be positive")
        return 2
    with tempfile.TemporaryDirectory(prefix="susano-soak-") as tmp:
        where = args.dir if args.dir is not None else Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        scenario = Path(tmp) / "soak.toml"
        scenario.write_text(scenario_toml(args.minutes, args.leg_s))
        report = _soak(args, scenario, where)
        if report is None:
            return 1
        if args.keep and args.dir is None:
            print("susano-ai bench soak: --keep needs --dir (the temporary folder goes away)")
    _print(report)
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0 if report["recording_complete"] else 1


def _soak(args: argparse.Namespace, scenario: Path, where: Path) -> dict[str, Any] | None:
    cmd = [sys.executable, "-m", "susano_ai", "sim", "--scenario", str(scenario)]
    for path in args.config:
        cmd += ["--config", path]
    port = free_udp_port()  # loopback and ephemeral ports only: it runs beside anything
    private = [
        f'recording.dir="{where}"',
        "control.enabled=false",
        f"vision.port={port}",
        f"sim.vision_port={port}",
        "sim.control_port=0",
        "sim.blue_port=0",
        "sim.yellow_port=0",
        f'sim.xbee_port_file="{scenario.parent / "xbee-port"}"',
    ]
    for item in [*args.overrides, *private]:
        cmd += ["--set", item]
    cmd += ["--duration", str(args.minutes * 60.0)]
    print(f"soak: {args.minutes:g} min of `susano-ai sim` on a shuttle scenario", flush=True)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    sampler = Sampler(proc.pid, args.sample_s)
    thread = threading.Thread(target=sampler.run, daemon=True)
    thread.start()
    recording: Path | None = None
    assert proc.stdout is not None
    try:
        for line in proc.stdout:
            if line.startswith("recording: "):
                recording = Path(line.split(": ", 1)[1].strip())
    finally:
        code = proc.wait()
        sampler.stop()
        thread.join()
    if recording is None or not recording.exists():
        print(f"susano-ai bench soak: the run wrote no recording (exit {code})", file=sys.stderr)
        return None
    length = args.window_minutes * 60.0
    reader = RecordingReader(recording)
    ticks = (
        proto_to_tick(m.message)
        for m in reader.messages([TOPIC_TICK])
        if isinstance(m.message, pb.TickRecord)
    )
    parts = [w.report(sampler.samples, length) for w in windows(ticks, length)]
    complete = reader.report.complete
    # the memory while the match ran: after --minutes the daemon stops and `sim` reads the
    # recording back for its summary, which is not the run's own footprint
    rss = [x for x in sampler.samples if x[0] <= args.minutes * 60.0] or sampler.samples
    totals: dict[str, int] = {}
    for w in parts:
        for k, v in w["losses"].items():
            totals[k] = totals.get(k, 0) + v
    report = {
        "minutes": args.minutes,
        "exit_code": code,
        "recording": str(recording),
        "recording_bytes": recording.stat().st_size,
        "recording_complete": complete and code == 0,
        "ticks": sum(w["ticks"] for w in parts),
        "rss_mib_first": round(rss[0][1] / 1024.0, 1) if rss else None,
        "rss_mib_last": round(rss[-1][1] / 1024.0, 1) if rss else None,
        "rss_growth_mib": round((rss[-1][1] - rss[0][1]) / 1024.0, 1) if rss else None,
        "simulator_rss_mib_last": round(rss[-1][2] / 1024.0, 1) if rss else None,
        "losses": totals,
        "windows": parts,
    }
    if not args.keep:
        recording.unlink(missing_ok=True)
    return report


def _print(report: dict[str, Any]) -> None:
    print(
        f"{report['ticks']} ticks, recording {report['recording_bytes'] / 1e6:.0f} MB "
        f"({'complete' if report['recording_complete'] else 'INCOMPLETE'}), "
        f"daemon RSS {report['rss_mib_first']} -> {report['rss_mib_last']} MiB "
        f"(growth {report['rss_growth_mib']} MiB)"
    )
    print("window  ticks  missed  late  lateness p50/p99/max us   driven m  RSS MiB  losses")
    for w in report["windows"]:
        lat = w["lateness_us"]
        losses = ", ".join(f"{k} {v}" for k, v in w["losses"].items()) or "none"
        print(
            f"{w['start_min']:6.1f}  {w['ticks']:5d}  {w['missed_ticks']:6d}  {w['late_ticks']:4d}"
            f"  {lat['p50']!s:>7} / {lat['p99']!s:>7} / {lat['max']!s:>7}"
            f"  {w['distance_m']:8.1f}  {w['rss_mib']!s:>7}  {losses}"
        )
    print("losses over the run:", json.dumps(report["losses"]) if report["losses"] else "none")
