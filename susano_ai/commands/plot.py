"""``susano-ai plot RECORDING``: pictures of a recording (PNG, matplotlib's Agg renderer)."""

from __future__ import annotations

import argparse
import json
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
from . import invocation, subparser
from .inspect import REPLAY_LABEL

DESCRIPTION = """\
Read a recording (a finished file through its index, or a torn one -- the daemon was killed --
up to its last complete chunk) and write PNGs to --out (default: next to the recording):

  STEM-field.png     the field (project frame, own goal left), zoomed to where the robots
                     moved (--field: the whole field): each own robot's trace coloured by its
                     tracked speed (m/s) with its id at the trace's start, a dotted line from
                     the robot to each target it was given (stars; a moving target again
                     every 250 mm), the temporal target positions (TTPs, x); opponents
                     yellow with their traces; at each own robot's closest approach to an
                     opponent, that opponent's R_CR (solid) and E_CR (dashed) circles; the
                     penalty areas' virtual obstacles the planner went round, with theirs;
                     the ball's trace in orange and the kicks (^) and chips (v) asked for
  STEM-speed.png     per own robot over time (s): the commanded ramped speed SP(k), the cap in
                     force SP_max, the rule cap and the tracked speed (m/s)
  STEM-lateness.png  tick lateness (us): histogram with p50 / p99 / max, and over time; not
                     for a replay's output (its lateness is the recording's or none at all)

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
    parser.add_argument(
        "--field", action="store_true", help="show the whole field instead of zooming in"
    )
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
    # where the robot was when each target was set (the start of its line to the target)
    target_from: list[tuple[float, float]] = field(default_factory=list)
    blockers: set[int] = field(default_factory=set)  # virtual obstacle ids that blocked it


@dataclass
class Approach:
    """An own robot's closest approach to an opponent: distance (mm), both positions."""

    dist: float
    robot: tuple[float, float]
    opponent: tuple[float, float]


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
    closest: dict[int, Approach] = field(default_factory=dict)
    kicks: list[tuple[float, float, str]] = field(default_factory=list)  # x, y, kick or chip
    r_cr: float = 250.0  # the planner's radii (mm), from the recording's config
    e_cr: float = 300.0
    virtual_inset: float = 100.0
    offline: bool = False  # written by replay: no lateness figure


# A target is drawn again once it moved this far from the last one drawn: a scenario's targets
# are each drawn, the game layer's (which follow the ball every tick) do not fill the picture.
TARGET_STEP_MM = 250.0
BALL_COLOR = "#ff5722"  # deep orange: apart from the yellow opponents


def collect(ticks: Iterable[TickRecord]) -> PlotData:
    data = PlotData()
    t0: int | None = None
    kicking: set[int] = set()  # robots asking for a kick last tick (one marker per kick)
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
            _approaches(data, world.own, world.opponents)
            _kicks(data, rec, kicking)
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
            if d.blocker_id < -1:
                ds.blockers.add(d.blocker_id)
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
                and (not ds.targets or math.dist(ds.targets[-1], target) > TARGET_STEP_MM)
            ):
                ds.targets.append(target)
                me = world.own_robot(d.robot_id) if world is not None else None
                ds.target_from.append((me.x, me.y) if me is not None else target)
    return data


def _approaches(data: PlotData, own: Iterable[Any], opponents: Iterable[Any]) -> None:
    opps = [(o.x, o.y) for o in opponents if math.isfinite(o.x) and math.isfinite(o.y)]
    for r in own:
        for ox, oy in opps:
            gap = math.hypot(ox - r.x, oy - r.y)
            best = data.closest.get(r.id)
            if best is None or gap < best.dist:
                data.closest[r.id] = Approach(gap, (r.x, r.y), (ox, oy))


def _kicks(data: PlotData, rec: TickRecord, kicking: set[int]) -> None:
    """A marker where an own robot first asks for a kick or a chip (the game layer's intents,
    in recordings that have them)."""
    assert rec.world is not None
    now: set[int] = set()
    for intent in getattr(rec, "intents", ()):
        if intent.kick > 0 or intent.chip > 0:
            now.add(intent.robot_id)
            me = rec.world.own_robot(intent.robot_id)
            if intent.robot_id not in kicking and me is not None:
                data.kicks.append((me.x, me.y, "kick" if intent.kick > 0 else "chip"))
    kicking.clear()
    kicking.update(now)


ZOOM_MARGIN_MM = 700.0  # around what moved, when zoomed in
OPPONENT_COLOR = "#fdd835"  # yellow, as in Foxglove and the simulator


def plot_field(data: PlotData, title: str, path: Path, dpi: int, whole: bool = False) -> None:
    field_figure(data, title, whole=whole).savefig(path, dpi=dpi)


def field_figure(data: PlotData, title: str, *, whole: bool = False) -> Any:
    """The field figure (a matplotlib ``Figure``): see DESCRIPTION for what it shows."""
    from matplotlib.figure import Figure

    from ..plotting import PITCH_STYLE, draw_field

    fig = Figure(figsize=(12, 9.2))
    ax = fig.add_subplot()
    if data.geometry is not None:
        draw_field(ax, data.geometry, PITCH_STYLE)
        ax.set_aspect("equal")
    mappable = _own_traces(ax, data)
    for s in data.opponents.values():
        ax.plot(s.x, s.y, color=OPPONENT_COLOR, linewidth=0.8, alpha=0.6, zorder=2)
        ax.plot(s.x[-1], s.y[-1], "o", color=OPPONENT_COLOR, markersize=9, zorder=5)
    _clearances(ax, data)
    if data.ball.x:
        ax.plot(data.ball.x, data.ball.y, color=BALL_COLOR, linewidth=1.3, zorder=6, label="ball")
        ax.plot(data.ball.x[-1], data.ball.y[-1], "o", color=BALL_COLOR, markersize=6,
                markeredgecolor="white", zorder=6)  # fmt: skip
    for k, (x, y, kind) in enumerate(data.kicks):
        marker = "^" if kind == "kick" else "v"
        ax.plot(x, y, marker, color="#ff3d00", markersize=8, markeredgecolor="white", zorder=8,
                label="kick / chip" if k == 0 else None)  # fmt: skip
    _targets(ax, data)
    if mappable is not None:
        fig.colorbar(mappable, ax=ax, shrink=0.7, label="own robot tracked speed (m/s)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=8)
    _limits(ax, data, whole)
    ax.set_xlabel("x (mm, own goal at negative x)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def _own_traces(ax: Any, data: PlotData) -> Any:
    from matplotlib.collections import LineCollection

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
        # the id where the trace starts, above everything, so traces can be told apart
        ax.annotate(str(rid), (s.x[0], s.y[0]), xytext=(-8, 8), textcoords="offset points",
                    color="white", fontsize=9, fontweight="bold", ha="center", va="center",
                    zorder=10, gid=f"id-{rid}",
                    bbox={"boxstyle": "round,pad=0.2", "fc": "#1565c0", "ec": "none"})  # fmt: skip
    return mappable


def _targets(ax: Any, data: PlotData) -> None:
    first = True
    for rid, ds in sorted(data.decisions.items()):
        if ds.ttp:
            step = max(1, len(ds.ttp) // 200)
            tx, ty = zip(*ds.ttp[::step], strict=True)
            ax.plot(tx, ty, "x", color="#00e676", markersize=4, zorder=4,
                    label="TTP" if first else None)  # fmt: skip
        for (fx, fy), (gx, gy) in zip(ds.target_from, ds.targets, strict=True):
            ax.plot([fx, gx], [fy, gy], ":", color="#e040fb", linewidth=1.0, zorder=3,
                    gid=f"to-target-{rid}")  # fmt: skip
        if ds.targets:
            sx, sy = zip(*ds.targets, strict=True)
            ax.plot(sx, sy, "*", color="#e040fb", markersize=13, markeredgecolor="white",
                    markeredgewidth=0.6, zorder=7,
                    label="target" if first else None)  # fmt: skip
        first = first and not (ds.ttp or ds.targets)


def _clearances(ax: Any, data: PlotData) -> None:
    """R_CR / E_CR circles at each own robot's closest approach to an opponent, and round the
    virtual obstacles of the penalty areas that blocked a robot."""
    from ..plotting import draw_clearance

    first = True
    for rid, a in sorted(data.closest.items()):
        draw_clearance(ax, *a.opponent, data.r_cr, data.e_cr, color="#f9a825",
                       label="R_CR / E_CR at closest approach" if first else None)  # fmt: skip
        ax.plot([a.robot[0], a.opponent[0]], [a.robot[1], a.opponent[1]], "-", color="#f9a825",
                linewidth=0.8, zorder=4, gid=f"closest-{rid}")  # fmt: skip
        first = False
    blocked = set().union(*(ds.blockers for ds in data.decisions.values()))
    first = True
    for x, y in virtual_obstacles_of(data, blocked):
        draw_clearance(ax, x, y, data.r_cr, data.e_cr, body_radius=30.0, color="#26c6da",
                       label="virtual obstacle" if first else None)  # fmt: skip
        first = False


def virtual_obstacles_of(data: PlotData, ids: set[int]) -> list[tuple[float, float]]:
    """The positions (mm) of the penalty areas' virtual obstacles with the given ids (the
    planner's +P / -P, docs/planner.md: ``planner.virtual_obstacle_inset`` inside each area's
    front corners; -2/-3 own area, -4/-5 the opponent's)."""
    f = data.geometry
    if f is None or not ids:
        return []
    front = f.length / 2.0 - f.penalty_depth + data.virtual_inset
    side = f.penalty_width / 2.0 - data.virtual_inset
    where = {-2: (-front, side), -3: (-front, -side), -4: (front, side), -5: (front, -side)}
    return [where[i] for i in sorted(ids) if i in where]


def _limits(ax: Any, data: PlotData, whole: bool) -> None:
    """Zoom to what the own robots did (traces, targets, the circles drawn), or the whole
    field; never beyond the field's outer edge."""
    f = data.geometry
    outer = f.outer_area() if f is not None else None
    xs: list[float] = []
    ys: list[float] = []
    for s in data.own.values():
        xs += s.x
        ys += s.y
    for ds in data.decisions.values():
        xs += [p[0] for p in ds.targets]
        ys += [p[1] for p in ds.targets]
    reach = data.e_cr
    for a in data.closest.values():
        xs += [a.opponent[0] - reach, a.opponent[0] + reach]
        ys += [a.opponent[1] - reach, a.opponent[1] + reach]
    blocked = set().union(*(ds.blockers for ds in data.decisions.values()))
    for x, y in virtual_obstacles_of(data, blocked):
        xs += [x - reach, x + reach]
        ys += [y - reach, y + reach]
    pts = [(x, y) for x, y in zip(xs, ys, strict=True) if math.isfinite(x) and math.isfinite(y)]
    if outer is not None and (whole or not pts):
        ax.set_xlim(outer.x_min, outer.x_max)
        ax.set_ylim(outer.y_min, outer.y_max)
        return
    if not pts:
        return
    x0 = min(p[0] for p in pts) - ZOOM_MARGIN_MM
    x1 = max(p[0] for p in pts) + ZOOM_MARGIN_MM
    y0 = min(p[1] for p in pts) - ZOOM_MARGIN_MM
    y1 = max(p[1] for p in pts) + ZOOM_MARGIN_MM
    if outer is not None:
        x0, x1 = max(x0, outer.x_min), min(x1, outer.x_max)
        y0, y1 = max(y0, outer.y_min), min(y1, outer.y_max)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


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
        if _league_log(path):
            print(
                f"susano-ai plot: {path} is an SSL league log: replay it into a recording "
                f"first ({invocation('replay')} {path} --config ... --out X.mcap), then plot that",
                file=sys.stderr,
            )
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
    _from_metadata(data, rep.metadata)
    written = [out / f"{stem}-field.png", out / f"{stem}-speed.png"]
    plot_field(data, title, written[0], args.dpi, whole=args.field)
    plot_speed(data, title, written[1], args.dpi)
    if data.offline:
        print("no lateness figure: an offline replay's ticks ran on the recording's clock")
    else:
        written.append(out / f"{stem}-lateness.png")
        plot_lateness(data, title, written[2], args.dpi)
        late = lateness_summary(data.lateness_us)
        print(
            f"lateness p50 {late['p50']:.0f} us, p99 {late['p99']:.0f} us, max {late['max']:.0f} us"
        )
    for target in written:
        print(f"wrote {target}")
    return 0


def _league_log(path: Path) -> bool:
    try:
        with path.open("rb") as fh:
            head = fh.read(12)
    except OSError:
        return False
    return head == b"SSL_LOG_FILE" or head[:2] == b"\x1f\x8b"


def _from_metadata(data: PlotData, metadata: Any) -> None:
    """The planner's radii from the stored config; a replay's output is offline."""
    meta = metadata if isinstance(metadata, dict) else {}
    run = meta.get("susano-ai/run", {})
    data.offline = data.offline or run.get("label") == REPLAY_LABEL
    try:
        planner = json.loads(meta.get("susano-ai/config", {}).get("json", "{}")).get("planner", {})
    except ValueError:
        return
    if isinstance(planner, dict):
        data.r_cr = float(planner.get("r_cr", data.r_cr))
        data.e_cr = float(planner.get("e_cr", data.e_cr))
        data.virtual_inset = float(planner.get("virtual_obstacle_inset", data.virtual_inset))
