"""``susano-ai bench planner``: every scenario closed loop through the harness, with metrics.

Per scenario and planner mode (``--mode paper|improved|both``): reached (every own robot, in
every seed), time to settle, the bang-bang bound over the shortest clear path and the ratio of
the two (median and max over the seeds), path length, ``min_center_mm`` (between centres) and
``min_gap_mm`` (the air between the bodies), contacts (centres under 180 mm), crashes (contacts
with an opponent above 1.5 m/s along the centre line, ours at fault), side switches (the chosen
side changing for the same blocker; ``team_switches``: against a teammate), and the planner's
compute time per call (mean, p99; over ``--repeat`` runs of every seed). ``--seeds N`` runs
the noise seeds ``--seed`` .. ``--seed + N - 1``. A terminal table, ``--json`` JSON lines (one
object per scenario and mode, then ``{"summary": {...}}`` per mode), ``--plot DIR`` one PNG each.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from ..config import CONFIG_DIR, ConfigError
from ..scenario import Scenario, load_scenarios
from ..settings import PlannerMode, PlannerSettings
from ..stats import median, percentile
from .bound import shortest_path
from .harness import (
    ROBOT_RADIUS_MM,
    RunResult,
    SimParams,
    forbidden_rects,
    scenario_bound,
    simulate,
)

DEFAULT_SCENARIOS = CONFIG_DIR / "scenarios"
P99_TARGET_US = 100.0
# The issue 14 bars: air gap to static and to moving robots (mm), time ratio on the static
# scenarios around robots (the penalty-area ones are reported, not judged).
MIN_GAP_STATIC_MM = 100.0
MIN_GAP_MOVING_MM = 50.0
RATIO_TARGET = 1.15
MODES: tuple[PlannerMode, ...] = ("paper", "improved")


def run_planner_bench(
    scenarios: list[Scenario],
    settings: PlannerSettings,
    params: SimParams | None = None,
    repeat: int = 1,
    seeds: int = 1,
) -> list[tuple[Scenario, RunResult, dict[str, Any]]]:
    """Run each scenario with ``seeds`` noise seeds from ``params.seed``, each ``repeat``
    times (the same seed: the same trajectory; the compute times of every run are pooled), and
    return (scenario, the first seed's run, metrics row over the seeds)."""
    params = params or SimParams()
    out = []
    for scn in scenarios:
        bound = scenario_bound(scn, params, settings.r_cr)
        runs: list[RunResult] = []
        times: list[float] = []
        for k in range(max(seeds, 1)):
            p = dataclasses.replace(params, seed=params.seed + k)
            for rep in range(max(repeat, 1)):
                res = simulate(scn, settings, p, time.perf_counter_ns, k == 0, bound)
                if rep == 0:
                    runs.append(res)
                times.extend(ns / 1000.0 for ns in res.compute_ns)
        row = metrics_row(runs, times)
        row["mode"] = settings.mode
        row["penalty"] = _penalty_scenario(scn, params)
        row["imposed_gap_mm"] = _imposed_gap(scn)
        out.append((scn, runs[0], row))
    return out


def _imposed_gap(scn: Scenario) -> float:
    """The smallest air gap the scenario itself imposes (mm): a start or a target closer than
    the bar to a standing robot (tests of a robot starting or ending inside a circle)."""
    gap = math.inf
    points = [p for r in scn.robots for p in (r.start, r.target)]
    for o in scn.obstacles:
        if o.static:
            for p in points:
                gap = min(gap, math.dist(o.pos, p) - 2.0 * ROBOT_RADIUS_MM)
    return round(gap, 1)


def _penalty_scenario(scn: Scenario, params: SimParams) -> bool:
    """True when the bound's path bends round a penalty area (the bound ignores its corners)."""
    robot = scn.robot
    circles = [o.pos for o in scn.obstacles if o.static]
    free, _ = shortest_path(robot.start, robot.target, circles, [], 250.0)
    with_areas, _ = shortest_path(
        robot.start, robot.target, circles, forbidden_rects(scn, robot.keeper), 250.0
    )
    return with_areas > free + 1.0


def metrics_row(runs: list[RunResult], compute_us: list[float]) -> dict[str, Any]:
    """The JSON object of one scenario over its seeds' runs (the first run's path)."""
    res = runs[0]
    ratios = [r.ratio for r in runs if r.reached and math.isfinite(r.ratio)]
    center = min(r.min_center_mm for r in runs)
    gap = min(r.min_gap_mm for r in runs)
    return {
        "scenario": res.scenario,
        "reached": all(r.reached for r in runs),
        "runs": len(runs),
        "runs_reached": sum(1 for r in runs if r.reached),
        "time_s": round(median([r.time_s for r in runs]), 3),
        "bound_s": round(res.bound_s, 3),
        "ratio": round(median(ratios), 3) if ratios else math.nan,
        "ratio_max": round(max(ratios), 3) if ratios else math.nan,
        "path_mm": round(res.path_mm, 1),
        "bound_path_mm": round(res.bound_path_mm, 1),
        "min_center_mm": round(center, 1) if math.isfinite(center) else None,
        "min_gap_mm": round(gap, 1) if math.isfinite(gap) else None,
        "contacts": sum(r.contacts for r in runs),
        "runs_with_contact": sum(1 for r in runs if r.contacts),
        "crashes": sum(r.crashes for r in runs),
        "side_switches": sum(r.side_switches for r in runs),
        "team_switches": sum(r.team_side_switches for r in runs),
        "final_distance_mm": round(max(r.final_distance_mm for r in runs), 1),
        "compute_us_mean": round(sum(compute_us) / len(compute_us), 2) if compute_us else None,
        "compute_us_p99": round(percentile(compute_us, 99), 2) if compute_us else None,
        "compute_calls": len(compute_us),
        "obstacles": res.n_obstacles,
        "robots": res.robots,
        "static": res.static,
    }


def summary(
    rows: list[dict[str, Any]], paper: list[dict[str, Any]] | None = None
) -> dict[str, Any]:
    """The issue 14 bars over one mode's rows: every target reached, no contact, no crash; the
    time ratio at most 1.15 on the static scenarios around robots (not the penalty-area ones);
    the air gap at least 100 mm on static scenarios and 50 mm on moving ones; no side switch
    against a teammate; with ``paper`` (the paper mode's rows), no moving scenario with a
    contact where the paper's mode has none; compute p99 under 100 us with >= 11 obstacles."""
    static = [r for r in rows if r["static"]]
    around = [r for r in static if not r.get("penalty")]
    big = [r["compute_us_p99"] for r in rows if r["obstacles"] >= 11 and r["compute_us_p99"]]
    ratios = [r["ratio"] for r in rows if r["reached"] and math.isfinite(r["ratio"])]
    around_max = [r["ratio_max"] for r in around if math.isfinite(r["ratio_max"])]

    def gap_ok(r: dict[str, Any]) -> bool:
        bar = MIN_GAP_STATIC_MM if r["static"] else MIN_GAP_MOVING_MM
        bar = min(bar, r["imposed_gap_mm"] - 10.0)
        return r["min_gap_mm"] is None or r["min_gap_mm"] >= bar

    p99_11 = max(big) if big else None
    out: dict[str, Any] = {
        "mode": rows[0].get("mode") if rows else None,
        "scenarios": len(rows),
        "reached": sum(1 for r in rows if r["reached"]),
        "contacts": sum(r["contacts"] for r in rows),
        "crashes": sum(r["crashes"] for r in rows),
        "side_switches": sum(r["side_switches"] for r in rows),
        "team_switches": sum(r["team_switches"] for r in rows),
        "ratio_median": round(median(ratios), 3) if ratios else None,
        "ratio_max": round(max(ratios), 3) if ratios else None,
        "ratio_max_static_around_robots": max(around_max) if around_max else None,
        "ratio_ok": bool(around_max) and max(around_max) <= RATIO_TARGET,
        "gap_ok": all(gap_ok(r) for r in rows),
        "gap_failures": [r["scenario"] for r in rows if not gap_ok(r)],
        "compute_us_p99_11_obstacles": p99_11,
        "compute_ok": p99_11 is not None and p99_11 < P99_TARGET_US,
    }
    out["static_ok"] = all(r["reached"] and r["contacts"] == 0 and gap_ok(r) for r in static)
    if paper is not None:
        clean = {r["scenario"] for r in paper if not r["static"] and r["contacts"] == 0}
        worse = [r["scenario"] for r in rows if r["scenario"] in clean and r["contacts"]]
        out["moving_worse_than_paper"] = worse
    out["all_ok"] = (
        out["reached"] == len(rows)
        and out["contacts"] == 0
        and out["crashes"] == 0
        and out["team_switches"] == 0
        and out["ratio_ok"]
        and out["gap_ok"]
        and not out.get("moving_worse_than_paper")
    )
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scenarios",
        metavar="PATH",
        default=str(DEFAULT_SCENARIOS),
        help="a scenario file or a folder of them (default config/scenarios/)",
    )
    parser.add_argument("--json", action="store_true", help="JSON lines instead of a table")
    parser.add_argument("--plot", metavar="DIR", help="write one PNG per scenario into DIR")
    parser.add_argument(
        "--repeat", type=int, default=1, metavar="N", help="runs per scenario for timing (1)"
    )
    parser.add_argument("--seed", type=int, default=0, help="first vision noise seed (0)")
    parser.add_argument(
        "--seeds", type=int, default=1, metavar="N", help="noise seeds per scenario (1)"
    )
    parser.add_argument(
        "--mode",
        choices=("paper", "improved", "both"),
        default=None,
        help="planner mode (default: the config's planner.mode); both: side by side",
    )


def run(args: argparse.Namespace) -> int:
    from ..commands import config_from_args

    if not 1 <= args.repeat <= 1000 or not 1 <= args.seeds <= 1000:
        print("susano-ai bench planner: --repeat and --seeds must be in 1..1000", file=sys.stderr)
        return 2
    config = config_from_args(args, default_profiles=("sim",))
    try:
        scenarios = load_scenarios(args.scenarios)
    except ConfigError as exc:
        print(f"susano-ai bench planner: {exc}", file=sys.stderr)
        return 2
    for scn in (s for s in scenarios if s.scripted):
        print(
            f"skipping {scn.name}: a scripted scenario (waypoints, schedule) is for sim",
            file=sys.stderr,
        )
    scenarios = [s for s in scenarios if not s.scripted]
    if not scenarios:
        print("susano-ai bench planner: no start-to-target scenario to run", file=sys.stderr)
        return 2
    mode = args.mode or config.planner.mode
    modes = MODES if mode == "both" else tuple(m for m in MODES if m == mode)
    params = SimParams(seed=args.seed)
    by_mode: dict[PlannerMode, list[tuple[Scenario, RunResult, dict[str, Any]]]] = {}
    for m in modes:
        settings = dataclasses.replace(config.planner, mode=m)
        by_mode[m] = run_planner_bench(scenarios, settings, params, args.repeat, args.seeds)
    paper_rows = [row for _, _, row in by_mode["paper"]] if "paper" in by_mode else None
    summaries = {}
    for m in modes:
        rows = [row for _, _, row in by_mode[m]]
        summaries[m] = summary(rows, paper_rows if m != "paper" else None)
    if args.plot:
        from .plot import plot_run

        for m in modes:
            suffix = f"-{m}" if len(modes) > 1 else ""
            for scn, res, _ in by_mode[m]:
                plot_run(scn, res, config.planner, Path(args.plot) / f"{scn.name}{suffix}.png")
    if args.json:
        for i in range(len(scenarios)):
            for m in modes:
                print(json.dumps(by_mode[m][i][2]))
        for m in modes:
            print(json.dumps({"summary": summaries[m]}))
    else:
        print(_table(by_mode, summaries, modes))
    return 0


def _table(
    by_mode: dict[PlannerMode, list[tuple[Scenario, RunResult, dict[str, Any]]]],
    summaries: dict[PlannerMode, dict[str, Any]],
    modes: tuple[PlannerMode, ...],
) -> str:
    head = (
        f"{'scenario':30} {'mode':8} {'reached':>7} {'time s':>6} {'bound':>6} {'ratio':>5} "
        f"{'max':>5} {'center':>6} {'gap':>5} {'cont':>4} {'crash':>5} {'switch':>6} "
        f"{'team':>4} {'mean us':>7} {'p99 us':>7}"
    )
    lines = [head, "-" * len(head)]
    n = len(next(iter(by_mode.values())))
    for i in range(n):
        for m in modes:
            r = by_mode[m][i][2]
            center = "-" if r["min_center_mm"] is None else f"{r['min_center_mm']:.0f}"
            gap = "-" if r["min_gap_mm"] is None else f"{r['min_gap_mm']:.0f}"
            reached = f"{r['runs_reached']}/{r['runs']}"
            lines.append(
                f"{r['scenario']:30} {m:8} {reached:>7} {r['time_s']:6.2f} "
                f"{r['bound_s']:6.2f} {r['ratio']:5.2f} {r['ratio_max']:5.2f} {center:>6} "
                f"{gap:>5} {r['contacts']:4d} {r['crashes']:5d} {r['side_switches']:6d} "
                f"{r['team_switches']:4d} {r['compute_us_mean'] or 0:7.1f} "
                f"{r['compute_us_p99'] or 0:7.1f}"
            )
    lines.append("-" * len(head))
    for m in modes:
        s = summaries[m]
        lines.append(
            f"{m}: {s['reached']}/{s['scenarios']} reached; contacts {s['contacts']}, crashes "
            f"{s['crashes']}, team switches {s['team_switches']}; ratio median "
            f"{s['ratio_median']}, max {s['ratio_max']}, static around robots max "
            f"{s['ratio_max_static_around_robots']} ({'OK' if s['ratio_ok'] else 'over'} "
            f"{RATIO_TARGET}); gap {'OK' if s['gap_ok'] else 'FAILED ' + str(s['gap_failures'])}"
            f"; p99 with >= 11 obstacles {s['compute_us_p99_11_obstacles']} us "
            f"({'OK' if s['compute_ok'] else 'over'} {P99_TARGET_US:.0f} us)"
            + (
                f"; moving worse than paper {s['moving_worse_than_paper']}"
                if "moving_worse_than_paper" in s
                else ""
            )
        )
    return "\n".join(lines)
