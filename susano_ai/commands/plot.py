"""``susano-ai plot RECORDING``: pictures of a recording (PNG, matplotlib's Agg renderer)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..field import FieldGeometry
from ..recording.reader import RecordingError, RecordingReader
from ..recording.records import proto_to_tick
from ..tick.record import TOPIC_TICK, TickRecord
from . import subparser

DESCRIPTION = """\
Read a recording (a finished file through its index, or a torn one -- the daemon was killed --
up to its last complete chunk) and write three PNGs to --out (default: next to the recording):

  STEM-field.png     the field (project frame, own goal left), each own robot's trace coloured
                     by its tracked speed (m/s), opponents in grey, the ball in orange, the
                     temporal target positions (TTPs, x) and the targets (stars)
  STEM-speed.png     per own robot over time (s): the commanded ramped speed SP(k), the cap in
                     force SP_max, the rule cap and the tracked speed (m/s)
  STEM-lateness.png  tick lateness (us): histogram with p50 / p99 / max, and over time

Exit status: 0 written, 1 the recording has no ticks, 2 the file cannot be read.
"""

_MAX_ROBOT_PANELS = 16


def register(sub: Any) -> None:
    parser = subparser(sub, "plot", "draw PNG plots of a recording", DESCRIPTION)
    parser.add_argument("recording", type=Path, metavar="RECORDING", help="an .mcap file")
    parser.add_argument(
        "--out", type=Path, default=None, metavar="DIR", help="where the PNGs go (default: beside)"
    )
    parser.add_argument("--dpi", type=int, default=110, help="resolution of the PNGs (110)")
    parser.set_defaults(func=run)


@dataclass
class RobotSeries:
    t: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)


@dataclass
class DecisionSeries:
    t: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    sp_max: list[float] = field(default_factory=list)
    cap_rule: list[float] = field(default_factory=list)
    ttp: list[tuple[float, float]] = field(default_factory=list)
    targets: list[tuple[float, float]] = field(default_factory=list)


@dataclass
class PlotData:
    """What the plots need, gathered in one pass over the ticks (times in s from the first)."""

    ticks: int = 0
    geometry: FieldGeometry | None = None
    own: dict[int, RobotSeries] = field(default_factory=dict)
    opponents: dict[int, RobotSeries] = field(default_factory=dict)
    ball: RobotSeries = field(default_factory=RobotSeries)
    decisions: dict[int, DecisionSeries] = field(default_factory=dict)
    lateness_us: list[float] = field(default_factory=list)
    lateness_t: list[float] = field(default_factory=list)


def collect(ticks: Iterable[TickRecord]) -> PlotData:
    data = PlotData()
    t0: int | None = None
    for rec in ticks:
        if t0 is None:
            t0 = rec.t_ns
        t = (rec.t_ns - t0) / 1e9
        data.ticks += 1
        data.lateness_us.append(rec.lateness_ns / 1e3)
        data.lateness_t.append(t)
        world = rec.world
        if world is not None:
            data.geometry = world.field
            for group, robots in ((data.own, world.own), (data.opponents, world.opponents)):
                for r in robots:
                    s = group.setdefault(r.id, RobotSeries())
                    s.t.append(t)
                    s.x.append(r.x)
                    s.y.append(r.y)
                    s.speed.append(math.hypot(r.vx, r.vy))
            if world.ball is not None:
                data.ball.t.append(t)
                data.ball.x.append(world.ball.x)
                data.ball.y.append(world.ball.y)
                data.ball.speed.append(math.hypot(world.ball.vx, world.ball.vy))
        for d in rec.decisions:
            ds = data.decisions.setdefault(d.robot_id, DecisionSeries())
            ds.t.append(t)
            ds.speed.append(d.speed)
            ds.sp_max.append(d.sp_max)
            ds.cap_rule.append(d.cap_rule)
            if math.isfinite(d.ttp_x) and math.isfinite(d.ttp_y):
                ds.ttp.append((d.ttp_x, d.ttp_y))
            target = (d.target_x, d.target_y)
            if (
                math.isfinite(d.target_x)
                and math.isfinite(d.target_y)
                and (not ds.targets or ds.targets[-1] != target)
            ):
                ds.targets.append(target)
    return data


def plot_field(data: PlotData, title: str, path: Path, dpi: int) -> None:
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    from ..plotting import PITCH_STYLE, draw_field

    fig = Figure(figsize=(12, 9.2))
    ax = fig.add_subplot()
    if data.geometry is not None:
        draw_field(ax, data.geometry, PITCH_STYLE)
        outer = data.geometry.outer_area()
        ax.set_xlim(outer.x_min, outer.x_max)
        ax.set_ylim(outer.y_min, outer.y_max)
        ax.set_aspect("equal")
    vmax = max((max(s.speed) for s in data.own.values() if s.speed), default=1.0)
    vmax = max(vmax, 0.1) if math.isfinite(vmax) else 3.0
    mappable = None
    for rid, s in sorted(data.own.items()):
        pts = np.column_stack([s.x, s.y])
        if len(pts) >= 2:
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            lc = LineCollection(list(segs), cmap="plasma", linewidths=2.2, zorder=3)
            lc.set_array(np.asarray(s.speed[1:]))
            lc.set_clim(0.0, vmax)
            ax.add_collection(lc)
            mappable = lc
        ax.plot(s.x[0], s.y[0], "o", color="white", markersize=5, zorder=4)
        ax.plot(s.x[-1], s.y[-1], "o", color="#1565c0", markersize=9, zorder=5)
        ax.annotate(str(rid), (s.x[-1], s.y[-1]), color="white", fontsize=7, ha="center",
                    va="center", zorder=6)  # fmt: skip
    for s in data.opponents.values():
        ax.plot(s.x, s.y, color="#bdbdbd", linewidth=0.8, alpha=0.7, zorder=2)
        ax.plot(s.x[-1], s.y[-1], "o", color="#fdd835", markersize=9, zorder=5)
    if data.ball.x:
        ax.plot(data.ball.x, data.ball.y, color="#ff9800", linewidth=0.8, zorder=2)
        ax.plot(data.ball.x[-1], data.ball.y[-1], "o", color="#ff6d00", markersize=5, zorder=6)
    first = True
    for ds in data.decisions.values():
        if ds.ttp:
            step = max(1, len(ds.ttp) // 200)
            tx, ty = zip(*ds.ttp[::step], strict=True)
            ax.plot(tx, ty, "x", color="#00e676", markersize=4, zorder=4,
                    label="TTP" if first else None)  # fmt: skip
        if ds.targets:
            gx, gy = zip(*ds.targets, strict=True)
            ax.plot(gx, gy, "*", color="#e040fb", markersize=13, markeredgecolor="white",
                    markeredgewidth=0.6, zorder=7,
                    label="target" if first else None)  # fmt: skip
        first = first and not (ds.ttp or ds.targets)
    if mappable is not None:
        fig.colorbar(mappable, ax=ax, shrink=0.7, label="own robot tracked speed (m/s)")
    if any(ds.ttp or ds.targets for ds in data.decisions.values()):
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("x (mm, own goal at negative x)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)


def plot_speed(data: PlotData, title: str, path: Path, dpi: int) -> None:
    from matplotlib.figure import Figure

    ids = sorted(data.decisions)[:_MAX_ROBOT_PANELS] or sorted(data.own)[:_MAX_ROBOT_PANELS]
    n = max(1, len(ids))
    cols = 1 if n == 1 else 2 if n <= 6 else 3
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(5.5 * cols, 2.3 * rows + 0.8))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
    for k, rid in enumerate(ids):
        ax = axes[k // cols][k % cols]
        ds = data.decisions.get(rid)
        if ds is not None:
            ax.plot(ds.t, _clip(ds.sp_max), color="#e53935", linewidth=1.0, label="SP_max (cap)")
            ax.plot(ds.t, _clip(ds.cap_rule), "--", color="#8e24aa", linewidth=0.9,
                    label="rule cap")  # fmt: skip
            ax.plot(ds.t, ds.speed, color="#1e88e5", linewidth=1.6, label="commanded SP(k)")
        s = data.own.get(rid)
        if s is not None:
            ax.plot(s.t, s.speed, color="#43a047", linewidth=0.8, alpha=0.8, label="tracked")
        ax.set_title(f"robot {rid}", fontsize=9)
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7, loc="upper right")
    for k in range(len(ids), rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    for row in axes:
        row[0].set_ylabel("speed (m/s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)


def _clip(values: list[float], hi: float = 10.0) -> list[float]:
    """Caps may be inf ("none"): draw them at the top of the axis instead of not at all."""
    return [min(v, hi) if not math.isnan(v) else math.nan for v in values]


def lateness_summary(lateness_us: list[float]) -> dict[str, float]:
    if not lateness_us:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0}
    arr = np.asarray(lateness_us)
    return {
        "p50": float(np.percentile(arr, 50)),
        "p99": float(np.percentile(arr, 99)),
        "max": float(arr.max()),
    }


def plot_lateness(data: PlotData, title: str, path: Path, dpi: int) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2))
    ax_hist, ax_time = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.4]})
    summary = lateness_summary(data.lateness_us)
    ax_hist.hist(data.lateness_us, bins=60, color="#546e7a")
    ax_hist.set_yscale("log")
    for name, colour in (("p50", "#43a047"), ("p99", "#fb8c00"), ("max", "#e53935")):
        ax_hist.axvline(summary[name], color=colour, linestyle="--",
                        label=f"{name} {summary[name]:.0f} us")  # fmt: skip
    ax_hist.set_xlabel("tick lateness (us)")
    ax_hist.set_ylabel("ticks")
    ax_hist.legend(fontsize=8)
    ax_time.plot(data.lateness_t, data.lateness_us, ".", markersize=2, color="#37474f")
    ax_time.set_xlabel("time (s)")
    ax_time.set_ylabel("lateness (us)")
    ax_time.grid(alpha=0.3)
    fig.suptitle(f"{title}: {data.ticks} ticks")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)


def run(args: argparse.Namespace) -> int:
    path: Path = args.recording
    out: Path = args.out if args.out is not None else path.parent
    reader = RecordingReader(path)
    try:
        ticks = (proto_to_tick(m.message) for m in reader.messages([TOPIC_TICK]) if m.message)
        data = collect(ticks)
    except RecordingError as exc:
        print(f"susano-ai plot: {exc}", file=sys.stderr)
        return 2
    rep = reader.report
    state = "finished" if rep.complete else f"unfinished ({rep.error or 'no footer'})"
    print(f"{path}: {state}; {data.ticks} ticks from {rep.chunks} chunks")
    if data.ticks == 0:
        print("susano-ai plot: the recording has no ticks", file=sys.stderr)
        return 1
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"susano-ai plot: cannot create {out}: {exc.strerror}", file=sys.stderr)
        return 2
    stem = path.stem
    title = path.name + ("" if rep.complete else " (unfinished)")
    written = []
    for suffix, fn in (("field", plot_field), ("speed", plot_speed), ("lateness", plot_lateness)):
        target = out / f"{stem}-{suffix}.png"
        fn(data, title, target, args.dpi)
        written.append(target)
    late = lateness_summary(data.lateness_us)
    print(f"lateness p50 {late['p50']:.0f} us, p99 {late['p99']:.0f} us, max {late['max']:.0f} us")
    for target in written:
        print(f"wrote {target}")
    return 0
