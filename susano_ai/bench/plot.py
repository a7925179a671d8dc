"""PNG plots of closed-loop planner runs, in the manner of the paper's Figs. 12 and 13: field
lines, penalty areas, obstacles with their R_CR and E_CR circles, the robot's trace coloured by
speed, the TTPs, and the bound's shortest path."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle

from ..plotting import PAPER_STYLE, draw_clearance, draw_field
from ..scenario import Scenario
from ..settings import PlannerSettings
from .harness import RunResult


def plot_run(scn: Scenario, result: RunResult, settings: PlannerSettings, path: str | Path) -> Path:
    """Write one PNG of ``result`` to ``path`` and return the path."""
    out = Path(path)
    fig, ax = plt.subplots(figsize=(9.0, 7.0), dpi=110)
    try:
        draw_field(ax, scn.field, PAPER_STYLE)
        for k, tr in enumerate(result.obstacle_traces):
            if not tr:
                continue
            moving = not scn.obstacles[k].static
            if moving:
                ax.plot([p[0] for p in tr], [p[1] for p in tr], color="goldenrod", lw=0.8, ls=":")
            x, y = tr[-1] if moving else tr[0]
            draw_clearance(ax, x, y, settings.r_cr, settings.e_cr)
            ax.add_patch(Circle((x, y), scn.field.robot_radius, color="gold", alpha=0.8))
        for r in scn.robots[1:]:
            ax.plot(*r.start, marker="o", color="tab:blue", ms=4, alpha=0.5)
        if result.bound_path:
            ax.plot(
                [p[0] for p in result.bound_path],
                [p[1] for p in result.bound_path],
                color="grey",
                lw=1.0,
                ls="--",
                label="bound path",
            )
        xs, ys, sp = result.trace_x, result.trace_y, result.trace_speed
        if len(xs) > 1:
            segs = [((xs[i], ys[i]), (xs[i + 1], ys[i + 1])) for i in range(len(xs) - 1)]
            lc = LineCollection(segs, cmap="viridis", lw=2.2)
            lc.set_array(list(sp[:-1]))
            lc.set_clim(0.0, 3.0)
            ax.add_collection(lc)
            fig.colorbar(lc, ax=ax, shrink=0.7, label="robot speed (m/s)")
        if result.ttps:
            step = max(1, len(result.ttps) // 60)
            pts = result.ttps[::step]
            ax.scatter(
                [p[0] for p in pts],
                [p[1] for p in pts],
                marker="x",
                s=14,
                color="crimson",
                lw=0.8,
                label="TTP",
                zorder=5,
            )
        start = scn.robot.start
        target = scn.robot.target
        ax.plot(*start, marker="o", color="tab:blue", ms=7, label="start")
        ax.plot(*target, marker="*", color="tab:red", ms=12, label="target")
        _limits(ax, scn, result)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ratio = result.ratio
        ax.set_title(
            f"{scn.name}: {'reached' if result.reached else 'NOT reached'} in "
            f"{result.time_s:.2f} s (bound {result.bound_s:.2f} s, ratio {ratio:.2f})\n"
            f"path {result.path_mm:.0f} mm, min gap {result.min_gap_mm:.0f} mm "
            f"(centres {result.min_center_mm:.0f}), contacts {result.contacts}, "
            f"crashes {result.crashes}, side switches {result.side_switches}",
            fontsize=9,
        )
        ax.legend(loc="best", fontsize=7)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
    finally:
        plt.close(fig)
    return out


def _limits(ax: Any, scn: Scenario, result: RunResult) -> None:
    xs = [*result.trace_x, scn.robot.start[0], scn.robot.target[0]]
    ys = [*result.trace_y, scn.robot.start[1], scn.robot.target[1]]
    for tr in result.obstacle_traces:
        xs.extend(p[0] for p in tr)
        ys.extend(p[1] for p in tr)
    margin = 900.0
    outer = scn.field.outer_area()
    x0 = max(min(xs) - margin, outer.x_min)
    x1 = min(max(xs) + margin, outer.x_max)
    y0 = max(min(ys) - margin, outer.y_min)
    y1 = min(max(ys) + margin, outer.y_max)
    if not all(math.isfinite(v) for v in (x0, x1, y0, y1)):
        x0, x1, y0, y1 = outer.x_min, outer.x_max, outer.y_min, outer.y_max
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
