"""``susano-ai bench match``: whole matches in one process, stepped time, no sockets.

Per seed: a :class:`~susano_ai.sim.core.SimulatorCore` (the own team blue on the negative
half, the opponent yellow), the simulator's game controller (``sim.referee.MatchReferee``),
our ``TickCore`` fed the simulator's vision packets and the referee packets as datagrams at
their due times (its radio payloads go back through ``SimulatorCore.receive_radio``), and the
opponent: ``baseline`` (``susano_ai.sim.baseline``) or ``self`` (a second TickCore configured
as yellow, driving its robots through the simulation protocol). The core is stepped physics
step by physics step as fast as the CPU allows, the ticks every ``tick.period_ms`` of
simulated time.

Reported per seed and in total: goals_for, goals_against, fouls_for / fouls_against by type,
at_fault_crashes, defense_area_fouls, stop_fouls, shots, shots_on_target, passes,
passes_completed, placements, placements_ok (within match.placement_timeout_s),
placements_within_15s, placement_time_s_mean, possession (our share of
the time the ball is in play, by last touch) and tick_us_p99 (our tick's compute time), with
kicks (every kick the physics made while the ball was in play). Shots come from the kicks: a
kick toward the opponent goal line within 1 m of a post is a shot (on target between the
posts). A pass is a kick the kicker's game layer meant as one (the kicking robot's intent in its
last tick was the skill ``pass``: not a clearance, a dribbling push or an advance); for a team
without a game layer (the baseline) any kick that is not a shot. A pass is completed when the
next robot to touch the ball is a team mate; a pass that goes out of play first is not.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
import time
import typing
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import MATCH_PLANNER, Config, ConfigError, load_config
from ..datagram import Datagram
from ..radio.simlink import robot_control
from ..settings import GoalSettings, TeamColor
from ..sim.baseline import Baseline
from ..sim.core import SimulatorCore
from ..sim.referee import CRASHES, DEFENSE_AREA_FOULS, PLAYING, STOP_FOULS, MatchReferee
from ..stats import percentile
from ..tick.core import TickCore, TickInputs
from ..tick.record import RobotIntent
from ..units import ms_to_ns, s_to_ns

OWN: TeamColor = "blue"
OPP: TeamColor = "yellow"
SHOT_WIDE_MM = 1000.0  # a kick toward the goal line within this of a post is a shot
PLACEMENT_BAR_S = 15.0  # placements_within_15s: succeeded in at most this long (issue 13's bar)
PASS_SKILL = "pass"  # the game layer's name of a kick meant for a team mate (docs/play.md)
SENDER_SIM = "127.0.0.1:10006"
SENDER_GC = "127.0.0.1:10003"


# The per-seed counts that add up over the seeds (and the table's columns after the seed).
COUNTED = (
    "goals_for",
    "goals_against",
    "at_fault_crashes",
    "defense_area_fouls",
    "stop_fouls",
    "shots",
    "shots_on_target",
    "kicks",
    "passes",
    "passes_completed",
    "placements",
    "placements_ok",
    "placements_within_15s",
)


def goal_sources() -> tuple[str, ...]:
    hint = typing.get_type_hints(GoalSettings)["source"]
    return tuple(str(a) for a in typing.get_args(hint))


def default_goal_source() -> str:
    return "play" if "play" in goal_sources() else "formation"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--minutes", type=float, default=5.0, help="playing time per match (5)")
    parser.add_argument("--seeds", type=int, default=1, help="matches, seeds 0..N-1 (1)")
    parser.add_argument("--opponent", choices=("baseline", "self"), default="baseline")
    parser.add_argument(
        "--goals",
        choices=goal_sources(),
        default=None,
        help=f"our goal source (default {default_goal_source()})",
    )
    parser.add_argument(
        "--robots", type=int, default=None, help="robots per team (default sim.robots_per_team)"
    )
    parser.add_argument(
        "--json", nargs="?", const="-", default=None, metavar="FILE", help="report as JSON"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="matches played at once, one process each (1); the results do not depend on it",
    )


@dataclass
class KickStats:
    """Shots, passes and possession of both teams, from the physics' kicks and touches (and,
    for a team with a game layer, the skill each robot had in its last tick: ``note``)."""

    field_half_length: float
    goal_half_width: float
    attacks: dict[TeamColor, float]  # x of the goal line each team attacks
    skills: dict[TeamColor, dict[int, str]] = field(default_factory=dict)  # layered teams
    kicks: Counter[str] = field(default_factory=Counter)
    shots: Counter[str] = field(default_factory=Counter)
    on_target: Counter[str] = field(default_factory=Counter)
    passes: Counter[str] = field(default_factory=Counter)
    completed: Counter[str] = field(default_factory=Counter)
    possession_ns: Counter[str] = field(default_factory=Counter)
    _kicks: int = 0
    _touch_ns: int = -1
    _pass_from: tuple[TeamColor, int] | None = None
    _last_team: TeamColor | None = None

    def step(self, core: SimulatorCore, playing: bool, dt_ns: int) -> None:
        ball = core.world.ball
        if ball.last_touch_slot >= 0 and ball.last_touch_ns != self._touch_ns:
            self._touch_ns = ball.last_touch_ns
            who = ball.last_touch
            if who is not None:
                self._last_team = who[0]
                if self._pass_from is not None and who != self._pass_from:
                    if who[0] == self._pass_from[0]:
                        self.completed[who[0]] += 1
                    self._pass_from = None
        if ball.kicks != self._kicks:
            self._kicks = ball.kicks
            who = ball.last_touch
            if who is not None and playing:
                self._kick(who, ball.x, ball.y, ball.vx, ball.vy)
        if not playing:
            self._pass_from = None
        elif self._last_team is not None:
            self.possession_ns[self._last_team] += dt_ns

    def note(self, team: TeamColor, intents: typing.Iterable[RobotIntent]) -> None:
        """The skills of a team with a game layer, from its last tick's intents."""
        self.skills[team] = {i.robot_id: i.skill for i in intents}

    def _kick(self, who: tuple[TeamColor, int], x: float, y: float, vx: float, vy: float) -> None:
        team = who[0]
        self.kicks[team] += 1
        gx = self.attacks[team]
        toward = vx * gx > 0.0
        if toward and abs(vx) > 1e-6:
            y_cross = y + vy * (gx - x) / vx
            if abs(y_cross) <= self.goal_half_width + SHOT_WIDE_MM:
                self.shots[team] += 1
                self.on_target[team] += abs(y_cross) <= self.goal_half_width
                self._pass_from = None
                return
        skills = self.skills.get(team)
        if skills is not None and skills.get(who[1]) != PASS_SKILL:
            self._pass_from = None  # a clearance, a push or an advance: not a pass
            return
        self.passes[team] += 1
        self._pass_from = who


def _config(args: argparse.Namespace, seed: int, color: TeamColor) -> Config:
    half_s = max(1.0, args.minutes * 60.0 / 2.0)
    source = args.goals or default_goal_source()
    side = "negative" if color == OWN else "positive"
    mine = [
        f"sim.seed={seed}",
        "referee.enabled=true",
        f'goals.source="{source}"',
        f"match.half_s={half_s}",
        "match.half_time_s=0",
        f'team.color="{color}"',
        f'team.side="{side}"',
        "team.keeper_id=0",
        "recording.enabled=false",
        "match.auto_placement=false",
        *MATCH_PLANNER,  # as config/match.toml: a match plays by the crash rule
    ]
    if args.robots is not None:
        mine.append(f"sim.robots_per_team={args.robots}")
    paths = list(args.config) or ["sim"]
    return load_config(paths, mine + list(args.overrides))


@dataclass
class _Team:
    core: TickCore
    color: TeamColor
    vision: list[Datagram] = field(default_factory=list)
    referee: list[Datagram] = field(default_factory=list)
    tick: int = 0


def play_match(args: argparse.Namespace, seed: int) -> dict[str, Any]:
    """One match; its report (plain data)."""
    cfg = _config(args, seed, OWN)
    core = SimulatorCore(cfg)
    # the teams place the ball themselves (our placement skill is part of what is measured);
    # the baseline cannot, so the simulator places for it
    placers = frozenset({OWN, OPP}) if args.opponent == "self" else frozenset({OWN})
    referee = MatchReferee.for_core(core, cfg.match, placers=placers)
    ours = _Team(TickCore(cfg, perf_ns=time.perf_counter_ns), OWN)
    theirs: _Team | None = None
    baseline: Baseline | None = None
    if args.opponent == "self":
        ycfg = _config(args, seed, OPP)
        theirs = _Team(TickCore(ycfg, perf_ns=time.perf_counter_ns), OPP)
    else:
        baseline = Baseline(OPP, "positive", cfg.geometry, keeper_id=0)
    f = cfg.geometry
    stats = KickStats(f.half_length, f.goal_width / 2.0, {OWN: f.half_length, OPP: -f.half_length})
    period = ms_to_ns(cfg.tick.period_ms)
    limit_ns = s_to_ns(cfg.match.half_s * 6.0 + 600.0)
    next_tick = 0
    tick_ns: list[int] = []
    teams = [ours] + ([theirs] if theirs is not None else [])
    layered = {OWN: ours.core.layer is not None}
    layered[OPP] = theirs is not None and theirs.core.layer is not None
    t_wall = time.perf_counter()
    while not referee.finished and core.t_ns < limit_ns:
        core.step()
        t = core.t_ns
        packets = referee.step(t, core)
        vision = core.due_packets(t)
        for team in teams:
            team.referee.extend(Datagram(t, p, SENDER_GC) for p in packets)
            team.vision.extend(Datagram(t, p, SENDER_SIM) for p in vision)
        stats.step(core, referee.phase in PLAYING, core.dt_ns)
        if t < next_tick:
            continue
        next_tick += period
        p0 = time.perf_counter_ns()
        out = _tick(ours, t)
        tick_ns.append(time.perf_counter_ns() - p0)
        if layered[OWN]:
            stats.note(OWN, out.intents)
        for frame in out.frames:
            core.receive_radio(frame)
        if theirs is not None:
            other = _tick(theirs, t)
            if layered[OPP]:
                stats.note(OPP, other.intents)
            core.handle_robot_control(OPP, robot_control(other.commands, cfg.radio))
        elif baseline is not None:
            taker = referee.restart.team if referee.restart is not None else None
            baseline.drive(core, referee.command, referee.ball_in_play, taker, referee.designated)
    wall = time.perf_counter() - t_wall
    return _report(seed, referee, stats, tick_ns, core.t_ns, wall)


def _tick(team: _Team, t: int) -> Any:
    inputs = TickInputs(vision=tuple(team.vision), referee=tuple(team.referee))
    team.vision.clear()
    team.referee.clear()
    out = team.core.step(team.tick, t, inputs)
    team.tick += 1
    return out


def _report(
    seed: int,
    referee: MatchReferee,
    stats: KickStats,
    tick_ns: list[int],
    sim_ns: int,
    wall_s: float,
) -> dict[str, Any]:
    us, them = referee.teams[OWN], referee.teams[OPP]
    poss_total = stats.possession_ns[OWN] + stats.possession_ns[OPP]
    times = us.placement_times_s
    return {
        "seed": seed,
        "goals_for": us.score,
        "goals_against": them.score,
        "fouls_for": dict(sorted(us.by_type.items())),
        "fouls_against": dict(sorted(them.by_type.items())),
        "at_fault_crashes": sum(n for k, n in us.by_type.items() if k in CRASHES),
        "defense_area_fouls": sum(n for k, n in us.by_type.items() if k in DEFENSE_AREA_FOULS),
        "stop_fouls": sum(n for k, n in us.by_type.items() if k in STOP_FOULS),
        "shots": stats.shots[OWN],
        "shots_on_target": stats.on_target[OWN],
        "kicks": stats.kicks[OWN],
        "passes": stats.passes[OWN],
        "passes_completed": stats.completed[OWN],
        "placements": us.placements,
        "placements_ok": us.placements_ok,
        "placements_within_15s": sum(t <= PLACEMENT_BAR_S for t in times),
        "placement_time_s_mean": round(sum(times) / len(times), 3) if times else None,
        "possession": round(stats.possession_ns[OWN] / poss_total, 3) if poss_total else None,
        "tick_us_p99": round(percentile([v / 1e3 for v in tick_ns], 99.0), 1),
        "opponent": {
            "shots": stats.shots[OPP],
            "shots_on_target": stats.on_target[OPP],
            "kicks": stats.kicks[OPP],
            "passes": stats.passes[OPP],
            "passes_completed": stats.completed[OPP],
            "at_fault_crashes": sum(n for k, n in them.by_type.items() if k in CRASHES),
            "defense_area_fouls": sum(
                n for k, n in them.by_type.items() if k in DEFENSE_AREA_FOULS
            ),
        },
        "finished": referee.finished,
        "sim_time_s": round(sim_ns * 1e-9, 1),
        "wall_s": round(wall_s, 1),
        "_placement_times": times,
        "_tick_ns": tick_ns,
    }


def total(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The sums over the seeds (means for possession and placement time; p99 over all ticks)."""
    out: dict[str, Any] = {"seeds": len(runs)}
    for key in COUNTED:
        out[key] = sum(r[key] for r in runs)
    for key in ("fouls_for", "fouls_against"):
        c: Counter[str] = Counter()
        for r in runs:
            c.update(r[key])
        out[key] = dict(sorted(c.items()))
    times = [t for r in runs for t in r["_placement_times"]]
    out["placement_time_s_mean"] = round(sum(times) / len(times), 3) if times else None
    poss = [r["possession"] for r in runs if r["possession"] is not None]
    out["possession"] = round(sum(poss) / len(poss), 3) if poss else None
    ticks = [t for r in runs for t in r["_tick_ns"]]
    out["tick_us_p99"] = round(percentile([v / 1e3 for v in ticks], 99.0), 1)
    diffs = [r["goals_for"] - r["goals_against"] for r in runs]
    out["wins"] = sum(d > 0 for d in diffs)
    out["draws"] = sum(d == 0 for d in diffs)
    out["losses"] = sum(d < 0 for d in diffs)
    out["goal_difference_mean"] = round(sum(diffs) / len(diffs), 3) if diffs else 0.0
    return out


def _play_all(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every seed's match, in seed order; with ``--jobs`` above 1 in worker processes (each
    match is deterministic in its seed, so the reports are the same either way)."""
    seeds = range(args.seeds)
    jobs = min(args.jobs, args.seeds)
    if jobs == 1:
        return [play_match(args, seed) for seed in seeds]
    _config(args, 0, OWN)  # a bad configuration fails here, once
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(jobs) as pool:
        return pool.starmap(play_match, [(args, seed) for seed in seeds])


def _public(run: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in run.items() if not k.startswith("_")}


def run(args: argparse.Namespace) -> int:
    if not args.minutes > 0.0 or args.seeds < 1:
        print(
            "susano-ai bench match: --minutes must be positive, --seeds at least 1", file=sys.stderr
        )
        return 2
    if args.jobs < 1:
        print("susano-ai bench match: --jobs must be at least 1", file=sys.stderr)
        return 2
    try:
        runs = _play_all(args)
    except ConfigError as exc:
        print(f"susano-ai bench match: {exc}", file=sys.stderr)
        return 2
    summary = {
        "opponent": args.opponent,
        "goals": args.goals or default_goal_source(),
        "minutes": args.minutes,
        "runs": [_public(r) for r in runs],
        "total": total(runs),
    }
    if args.json is not None:
        text = json.dumps(summary, indent=2)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n")
    if args.json != "-":
        _print_table(summary)
    return 0


def _print_table(summary: dict[str, Any]) -> None:
    print(
        f"bench match: {summary['minutes']:g} min, opponent {summary['opponent']}, "
        f"goals source {summary['goals']}"
    )
    cols = (
        "seed",
        *COUNTED,
        "possession",
        "tick_us_p99",
        "sim_time_s",
        "wall_s",
    )
    short = (
        "seed",
        "for",
        "agn",
        "crash",
        "defA",
        "stop",
        "shots",
        "onT",
        "kicks",
        "pass",
        "passOK",
        "plc",
        "plcOK",
        "plc15",
        "poss",
        "p99us",
        "sim_s",
        "wall_s",
    )
    print("  ".join(f"{c:>6s}" for c in short))
    for r in summary["runs"]:
        print("  ".join(f"{_cell(r.get(c)):>6s}" for c in cols))
    t = summary["total"]
    print("  ".join(f"{_cell(t.get(c, 'all' if c == 'seed' else '')):>6s}" for c in cols))
    print(
        f"wins {t['wins']}  draws {t['draws']}  losses {t['losses']}  "
        f"goal difference mean {t['goal_difference_mean']:+.2f}  "
        f"placement time mean {t['placement_time_s_mean']}"
    )
    print(f"fouls for:     {t['fouls_for'] or '-'}")
    print(f"fouls against: {t['fouls_against'] or '-'}")


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}" if not math.isnan(v) else "nan"
    return str(v)
