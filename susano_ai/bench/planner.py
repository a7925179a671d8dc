"""``susano-ai bench planner``: every scenario closed loop through the harness, with metrics.

Per scenario: reached, time to settle, the bang-bang bound over the shortest clear path and the
ratio of the two, path length, minimum clearance to any obstacle centre, contacts (centres under
180 mm), side switches (the chosen side changing for the same blocker), and the planner's
compute time per call (mean, p99; over ``--repeat`` runs). A terminal table, ``--json`` JSON
lines (one object per scenario, then ``{"summary": {...}}``), ``--plot DIR`` one PNG each.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from ..config import CONFIG_DIR, ConfigError
from ..scenario import Scenario, load_scenarios
from ..settings import PlannerSettings
from ..stats import median, percentile
from .harness import RunResult, SimParams, scenario_bound, simulate

DEFAULT_SCENARIOS = CONFIG_DIR / "scenarios"
MIN_CLEARANCE_MM = 200.0
P99_TARGET_US = 100.0


def run_planner_bench(
    scenarios: list[Scenario],
    settings: PlannerSettings,
    params: SimParams | None = None,
    repeat: int = 1,
) -> list[tuple[Scenario, RunResult, dict[str, Any]]]:
    """Run each scenario ``repeat`` times (the same seed: the same trajectory; the compute
    times of every run are pooled) and return (scenario, first run, metrics row)."""
    params = params or SimParams()
    out = []
    for scn in scenarios:
        bound = scenario_bound(scn, params, settings.r_cr)
        first: RunResult | None = None
        times: list[float] = []
        for _ in range(max(repeat, 1)):
            res = simulate(scn, settings, params, time.perf_counter_ns, True, bound)
            first = first or res
            times.extend(ns / 1000.0 for ns in res.compute_ns)
        assert first is not None
        out.append((scn, first, metrics_row(first, times)))
    return out


def metrics_row(res: RunResult, compute_us: list[float]) -> dict[str, Any]:
    """The JSON object of one scenario."""
    return {
        "scenario": res.scenario,
        "reached": res.reached,
        "time_s": round(res.time_s, 3),
        "bound_s": round(res.bound_s, 3),
        "ratio": round(res.ratio, 3),
        "path_mm": round(res.path_mm, 1),
        "bound_path_mm": round(res.bound_path_mm, 1),
        "min_clearance_mm": round(res.min_clearance_mm, 1)
        if math.isfinite(res.min_clearance_mm)
        else None,
        "contacts": res.contacts,
        "side_switches": res.side_switches,
        "final_distance_mm": round(res.final_distance_mm, 1),
        "compute_us_mean": round(sum(compute_us) / len(compute_us), 2) if compute_us else None,
        "compute_us_p99": round(percentile(compute_us, 99), 2) if compute_us else None,
        "compute_calls": len(compute_us),
        "obstacles": res.n_obstacles,
        "static": res.static,
    }


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Pass criteria over all rows: static scenarios reached, no contacts, clearance >= 200 mm;
    compute p99 under 100 us on the scenarios with at least 11 obstacles."""
    static = [r for r in rows if r["static"]]
    big = [r["compute_us_p99"] for r in rows if r["obstacles"] >= 11 and r["compute_us_p99"]]
    ratios = [r["ratio"] for r in rows if r["reached"] and math.isfinite(r["ratio"])]
    ok_static = all(
        r["reached"]
        and r["contacts"] == 0
        and (r["min_clearance_mm"] is None or r["min_clearance_mm"] >= MIN_CLEARANCE_MM)
        for r in static
    )
    p99_11 = max(big) if big else None
    return {
        "scenarios": len(rows),
        "reached": sum(1 for r in rows if r["reached"]),
        "static_ok": ok_static,
        "contacts": sum(r["contacts"] for r in rows),
        "side_switches": sum(r["side_switches"] for r in rows),
        "ratio_median": round(median(ratios), 3) if ratios else None,
        "ratio_max": round(max(ratios), 3) if ratios else None,
        "compute_us_p99_11_obstacles": p99_11,
        "compute_ok": p99_11 is not None and p99_11 < P99_TARGET_US,
    }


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
    parser.add_argument("--seed", type=int, default=0, help="vision noise seed (0)")


def run(args: argparse.Namespace) -> int:
    from ..commands import config_from_args

    if not 1 <= args.repeat <= 1000:
        print("susano-ai bench planner: --repeat must be in 1..1000", file=sys.stderr)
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
    results = run_planner_bench(scenarios, config.planner, SimParams(seed=args.seed), args.repeat)
    rows = [row for _, _, row in results]
    summ = summary(rows)
    if args.plot:
        from .plot import plot_run

        for scn, res, _ in results:
            plot_run(scn, res, config.planner, Path(args.plot) / f"{scn.name}.png")
    if args.json:
        for row in rows:
            print(json.dumps(row))
        print(json.dumps({"summary": summ}))
    else:
        print(_table(rows, summ))
    return 0


def _table(rows: list[dict[str, Any]], summ: dict[str, Any]) -> str:
    head = (
        f"{'scenario':32} {'reached':>7} {'time s':>7} {'bound s':>7} {'ratio':>6} "
        f"{'path mm':>8} {'min clr':>7} {'contact':>7} {'switch':>6} {'mean us':>7} {'p99 us':>7}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        clr = "-" if r["min_clearance_mm"] is None else f"{r['min_clearance_mm']:.0f}"
        lines.append(
            f"{r['scenario']:32} {'yes' if r['reached'] else 'NO':>7} {r['time_s']:7.2f} "
            f"{r['bound_s']:7.2f} {r['ratio']:6.2f} {r['path_mm']:8.0f} {clr:>7} "
            f"{r['contacts']:7d} {r['side_switches']:6d} {r['compute_us_mean'] or 0:7.1f} "
            f"{r['compute_us_p99'] or 0:7.1f}"
        )
    lines.append("-" * len(head))
    p99 = summ["compute_us_p99_11_obstacles"]
    lines.append(
        f"{summ['reached']}/{summ['scenarios']} reached; static scenarios "
        f"{'OK' if summ['static_ok'] else 'FAILED'} (reached, no contact, clearance >= 200 mm); "
        f"ratio median {summ['ratio_median']}, max {summ['ratio_max']}; "
        f"p99 with >= 11 obstacles {p99} us ({'OK' if summ['compute_ok'] else 'over'} "
        f"{P99_TARGET_US:.0f} us)"
    )
    return "\n".join(lines)
