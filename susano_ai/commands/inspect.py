"""``susano-ai inspect``: what a recording (MCAP) or a league log holds, in one summary.

The summary is plain data (:func:`inspect_recording`, :func:`inspect_league_log`): printed for a
person, or as JSON with ``--json``. Everything comes from the file itself: tick records (lateness,
late and missed ticks, safety and referee states over time, the radio link, per-robot tracked
motion, stage costs, game states, the game layer's roles, skills and kicks), the raw vision and
referee datagrams (packets per camera; game events, goals, score, fouls and cards) and the
recorder's gap markers.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from google.protobuf.message import DecodeError

from ..logfile import LogFileError, LogReader
from ..proto import ssl_gc_referee_message_pb2 as ref_pb
from ..proto import ssl_vision_wrapper_pb2 as vision_pb
from ..recording.reader import RecordingError, RecordingReader
from ..recording.records import proto_to_gap, proto_to_tick
from ..recording.writer import METADATA_RUN, TOPIC_GAP
from ..stats import percentile
from ..tick.record import TOPIC_REFEREE, TOPIC_TICK, TOPIC_VISION, TickRecord
from . import subparser

# The label replay gives its output recordings (``susano-ai/run`` metadata).
REPLAY_LABEL = "replay"
# A robot's top speed is the highest speed it held over this many consecutive ticks (about 80 ms
# at 16 ms): one tracking spike does not count.
SPEED_WINDOW = 5
# Within this distance of its decision's target a robot is "on target" (the sim summary's 20 mm).
ON_TARGET_MM = 20.0
# A robot that moves more than this between two ticks was re-identified, not driven: not counted
# in its distance.
JUMP_MM = 500.0

LOG_TYPES = {
    0: "blank",
    1: "unknown",
    2: "vision_2010",
    3: "referee_2013",
    4: "vision_2014",
    5: "tracker_2020",
    6: "index_2021",
}


def register(sub: Any) -> None:
    p = subparser(
        sub,
        "inspect",
        "summarise a recording (MCAP) or a league log: timing, vision, radio, robots",
        "Summarise what a recording holds, without writing code: duration, ticks, late and\n"
        "missed ticks, tick lateness p50/p99/max, vision packets and rate per camera, rejections\n"
        "by reason, referee commands and safety states over time, the referee's game events,\n"
        "goals, score, fouls and cards, radio frames, TX status and link outages, per robot its\n"
        "distance, top speed (held for 5 ticks, not a one-frame spike) and time on target, the\n"
        "game layer's roles, skills and kicks, stage costs, game states and recorder gaps.\n"
        "A league log (SSL_LOG_FILE, .log or .log.gz) gives its records, vision and referee.\n\n"
        "examples:\n"
        "  susano-ai inspect recordings/susano-20261213-101500.mcap\n"
        "  susano-ai inspect match.log.gz --json",
    )
    p.add_argument("file", type=Path, help="an MCAP recording or an SSL league log file")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=_inspect)


def _inspect(args: argparse.Namespace) -> int:
    path: Path = args.file
    if not path.is_file():
        print(f"susano-ai inspect: {path}: no such file", file=sys.stderr)
        return 2
    try:
        with path.open("rb") as fh:
            head = fh.read(12)
        league = head == b"SSL_LOG_FILE" or head[:2] == b"\x1f\x8b"
        summary = inspect_league_log(path) if league else inspect_recording(path)
    except (RecordingError, LogFileError, OSError) as exc:
        print(f"susano-ai inspect: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        sys.stdout.write(render(summary))
    return 0


# ---------------------------------------------------------------------------------------------
# Pieces


def _us(values: Sequence[int]) -> dict[str, float]:
    """p50 / p99 / max of nanosecond values, in microseconds."""
    if not values:
        return {"p50_us": 0.0, "p99_us": 0.0, "max_us": 0.0}
    ordered = sorted(values)
    return {
        "p50_us": round(percentile(ordered, 50) / 1e3, 1),
        "p99_us": round(percentile(ordered, 99) / 1e3, 1),
        "max_us": round(ordered[-1] / 1e3, 1),
    }


def segments(times_s: Sequence[float], values: Sequence[str]) -> list[list[Any]]:
    """``[start_s, value]`` each time the value changes (the first one included)."""
    out: list[list[Any]] = []
    for t, v in zip(times_s, values, strict=True):
        if not out or out[-1][1] != v:
            out.append([round(t, 3), v])
    return out


def top_speed(speeds: Sequence[float], window: int = SPEED_WINDOW) -> float:
    """The highest speed held over ``window`` consecutive samples (max of the rolling minimum);
    with fewer samples, their minimum."""
    if not speeds:
        return 0.0
    if len(speeds) < window:
        return min(speeds)
    return max(min(speeds[i : i + window]) for i in range(len(speeds) - window + 1))


def _camera_packets(payloads: Iterable[tuple[int, bytes]]) -> tuple[dict[str, Any], int]:
    """Per camera id: packets and rate (Hz over its own span); also the geometry packets."""
    times: dict[int, list[int]] = {}
    geometry = 0
    for t_ns, data in payloads:
        packet = vision_pb.SSL_WrapperPacket()
        try:
            packet.ParseFromString(data)
        except DecodeError:
            continue
        if packet.HasField("geometry"):
            geometry += 1
        if packet.HasField("detection"):
            times.setdefault(packet.detection.camera_id, []).append(t_ns)
    cams: dict[str, Any] = {}
    for cam, ts in sorted(times.items()):
        span = (ts[-1] - ts[0]) / 1e9
        rate = (len(ts) - 1) / span if span > 0 else 0.0
        cams[str(cam)] = {"packets": len(ts), "rate_hz": round(rate, 2)}
    return cams, geometry


def _referee(payloads: Iterable[tuple[int, bytes]], t0_ns: int) -> dict[str, Any]:
    """From the game controller's packets: commands and stages over time, its game events (each
    new ``status_message``: the embedded simulator's referee names every goal, foul, card and
    placement there), every goal (when the score went up), and the last score, cards and
    fouls of each team."""
    times: list[float] = []
    commands: list[str] = []
    stages: list[str] = []
    events: list[list[Any]] = []
    goals: list[list[Any]] = []
    score: dict[str, int] = {}
    teams: dict[str, dict[str, int]] = {}
    status = ""
    packets = 0
    for t_ns, data in payloads:
        msg = ref_pb.Referee()
        try:
            msg.ParseFromString(data)
        except DecodeError:
            continue
        packets += 1
        t = (t_ns - t0_ns) / 1e9
        times.append(t)
        commands.append(ref_pb.Referee.Command.Name(msg.command))
        stages.append(ref_pb.Referee.Stage.Name(msg.stage))
        if msg.status_message != status:
            status = msg.status_message
            if status:
                events.append([round(t, 3), status])
        now = {"blue": msg.blue.score, "yellow": msg.yellow.score}
        for name in ("blue", "yellow"):
            if score and now[name] > score[name]:
                goals.append([round(t, 3), name, now["blue"], now["yellow"]])
        score = now
        teams = {name: _team(getattr(msg, name)) for name in ("blue", "yellow")}
    return {
        "packets": packets,
        "commands": segments(times, commands),
        "stages": segments(times, stages),
        "events": events,
        "goals": goals,
        "score": score,
        "teams": teams,
    }


def _team(info: Any) -> dict[str, int]:
    return {
        "score": info.score,
        "fouls": info.foul_counter,
        "yellow_cards": info.yellow_cards,
        "red_cards": info.red_cards,
        "ball_placement_failures": info.ball_placement_failures,
        "timeouts_left": info.timeouts,
    }


# ---------------------------------------------------------------------------------------------
# MCAP recordings


def inspect_recording(path: Path) -> dict[str, Any]:
    """The summary of an MCAP recording (see the module docstring)."""
    reader = RecordingReader(path)
    ticks: list[TickRecord] = []
    vision: list[tuple[int, bytes]] = []
    referee: list[tuple[int, bytes]] = []
    gaps = []
    for m in reader.messages([TOPIC_TICK, TOPIC_VISION, TOPIC_REFEREE, TOPIC_GAP]):
        if m.message is None:
            continue
        if m.topic == TOPIC_TICK:
            ticks.append(proto_to_tick(m.message))
        elif m.topic == TOPIC_GAP:
            gaps.append(proto_to_gap(m.message))
        else:
            pair = (int(m.message.t_recv_ns), bytes(m.message.data))
            (vision if m.topic == TOPIC_VISION else referee).append(pair)
    report = reader.report
    ticks.sort(key=lambda r: r.tick)
    t0 = ticks[0].t_ns if ticks else 0
    times = [(r.t_ns - t0) / 1e9 for r in ticks]
    duration = times[-1] if times else 0.0
    last = ticks[-1] if ticks else None
    counts = dict(last.counts) if last is not None else {}
    cams, geometry = _camera_packets(vision)
    run = report.metadata.get(METADATA_RUN, {})
    summary: dict[str, Any] = {
        "file": str(path),
        "kind": "mcap",
        "label": run.get("label", ""),
        "start_time": run.get("start_time", ""),
        "complete": report.complete,
        "read_error": report.error,
        "topics": dict(sorted(report.topic_counts.items())),
        "duration_s": round(duration, 3),
        "ticks": _ticks(ticks, counts),
        "vision": {
            "packets": len(vision),
            "geometry_packets": geometry,
            "cameras": cams,
            "rejections": _prefixed(counts, ("vision_rejected.",)),
            "dropped": _edge_losses(counts, "vision"),
        },
        "referee": {
            **_referee(referee, t0),
            "rejections": _prefixed(counts, ("referee_rejected.",)),
            "dropped": _edge_losses(counts, "referee"),
            "commands_in_force": segments(times, [r.referee_command for r in ticks]),
        },
        "radio": _radio(ticks, times),
        "safety": _states(times, [r.safety for r in ticks], ticks),
        "game_states": _states(times, [r.game_state for r in ticks], ticks),
        "robots": _robots(ticks),
        "play": _play(ticks),
        "stages": {
            name: _us([r.stage_ns[name] for r in ticks if name in r.stage_ns])
            for name in sorted({k for r in ticks for k in r.stage_ns})
        },
        "recording_gaps": {
            "gaps": len(gaps),
            "ticks_lost": sum(g.ticks for g in gaps),
            "datagrams_lost": sum(g.datagrams for g in gaps),
        },
        "counts": counts,
    }
    return summary


def _ticks(ticks: Sequence[TickRecord], counts: dict[str, int]) -> dict[str, Any]:
    indices = [r.tick for r in ticks]
    not_recorded = (indices[-1] - indices[0] + 1 - len(indices)) if indices else 0
    return {
        "count": len(ticks),
        "first": indices[0] if indices else None,
        "last": indices[-1] if indices else None,
        "not_recorded": not_recorded,
        "late": counts.get("late_ticks", 0),
        "missed": counts.get("missed_ticks", 0),
        "overruns": counts.get("overruns", 0),
        "lateness": _us([r.lateness_ns for r in ticks]),
    }


def _prefixed(counts: dict[str, int], prefixes: tuple[str, ...]) -> dict[str, int]:
    return {
        k.split(".", 1)[1]: v for k, v in sorted(counts.items()) if k.startswith(prefixes) and v
    }


# A datagram edge's losses before the decoder (docs/recording.md, the edge counters).
EDGE_LOSSES = ("rejected_sender", "kernel_dropped", "queue_dropped", "receive_errors")


def _edge_losses(counts: dict[str, int], edge: str) -> dict[str, int]:
    return {k: counts[f"{edge}.{k}"] for k in EDGE_LOSSES if counts.get(f"{edge}.{k}", 0)}


def _play(ticks: Sequence[TickRecord]) -> dict[str, Any]:
    """The game layer's part (``goals.source = "play"``; empty otherwise): per robot the
    seconds in each role and skill, and the kicks and chips it asked for (one per start)."""
    period = _period_s(ticks)
    roles: dict[int, Counter[str]] = {}
    skills: dict[int, Counter[str]] = {}
    kicks: Counter[int] = Counter()
    chips: Counter[int] = Counter()
    asking: dict[int, str] = {}  # robot -> "kick" / "chip" asked for the tick before
    for rec in ticks:
        now: dict[int, str] = {}
        for i in rec.intents:
            roles.setdefault(i.robot_id, Counter())[i.role] += 1
            skills.setdefault(i.robot_id, Counter())[i.skill] += 1
            kind = "kick" if i.kick > 0 else "chip" if i.chip > 0 else ""
            if kind:
                now[i.robot_id] = kind
                if asking.get(i.robot_id) != kind:
                    (kicks if kind == "kick" else chips)[i.robot_id] += 1
        asking = now
    if not roles:
        return {}

    def seconds(c: Counter[str]) -> dict[str, float]:
        return {k: round(n * period, 3) for k, n in sorted(c.items())}

    return {
        "robots": {
            str(rid): {
                "roles": seconds(roles[rid]),
                "skills": seconds(skills[rid]),
                "kicks": kicks[rid],
                "chips": chips[rid],
            }
            for rid in sorted(roles)
        },
        "kicks": sum(kicks.values()),
        "chips": sum(chips.values()),
    }


def _states(times: Sequence[float], values: Sequence[str], ticks: Sequence[TickRecord]) -> Any:
    """Changes over time and the seconds spent in each state (tick count x the median period)."""
    period = _period_s(ticks)
    seconds = Counter(values)
    return {
        "changes": segments(times, values),
        "seconds": {k: round(n * period, 3) for k, n in sorted(seconds.items())},
    }


def _period_s(ticks: Sequence[TickRecord]) -> float:
    if len(ticks) < 2:
        return 0.0
    steps = sorted(b.t_ns - a.t_ns for a, b in itertools.pairwise(ticks))
    return steps[len(steps) // 2] / 1e9


def _radio(ticks: Sequence[TickRecord], times: Sequence[float]) -> dict[str, Any]:
    link = ticks[-1].link if ticks else None
    counters = dict(link.counters) if link is not None else {}
    outages: list[list[Any]] = []  # the link down after it was first open: start, end, state
    start: float | None = None
    state = ""
    opened: float | None = None
    for t, r in zip(times, ticks, strict=True):
        up = r.link.state in ("open", "replay")
        if up and opened is None:
            opened = t
        if opened is None:
            continue  # still opening at start: not an outage
        if not up and start is None:
            start, state = t, r.link.state
        elif up and start is not None:
            outages.append([round(start, 3), round(t, 3), state])
            start = None
    if start is not None:
        outages.append([round(start, 3), round(times[-1], 3), state])
    return {
        "backend": link.backend if link is not None else "",
        "open_at_s": None if opened is None else round(opened, 3),
        "frames": sum(len(r.radio_frames) for r in ticks),
        "ticks_with_frames": sum(1 for r in ticks if r.radio_frames),
        "tx_status": {k: v for k, v in sorted(counters.items()) if k.startswith("tx_")},
        "counters": dict(sorted(counters.items())),
        "outages": outages,
    }


def _robots(ticks: Sequence[TickRecord]) -> dict[str, Any]:
    """Per own robot: distance driven (tracked), top speed held for SPEED_WINDOW ticks, seconds
    within ON_TARGET_MM of its decision's target."""
    period = _period_s(ticks)
    last: dict[int, tuple[float, float]] = {}
    dist: dict[int, float] = {}
    speeds: dict[int, list[float]] = {}
    on_target: dict[int, int] = {}
    for rec in ticks:
        if rec.world is None:
            continue
        targets = {d.robot_id: (d.target_x, d.target_y) for d in rec.decisions}
        for r in rec.world.own:
            if not (math.isfinite(r.x) and math.isfinite(r.y)):
                continue
            pos = (r.x, r.y)
            step = math.dist(last[r.id], pos) if r.id in last else 0.0
            dist[r.id] = dist.get(r.id, 0.0) + (step if step <= JUMP_MM else 0.0)
            last[r.id] = pos
            speeds.setdefault(r.id, []).append(math.hypot(r.vx, r.vy))
            tgt = targets.get(r.id)
            near = tgt is not None and math.dist(pos, tgt) <= ON_TARGET_MM
            on_target[r.id] = on_target.get(r.id, 0) + int(near)
    return {
        str(rid): {
            "distance_m": round(dist[rid] / 1000.0, 3),
            "top_speed": round(top_speed(speeds[rid]), 3),
            "top_speed_one_frame": round(max(speeds[rid]), 3),
            "on_target_s": round(on_target[rid] * period, 3),
        }
        for rid in sorted(dist)
    }


# ---------------------------------------------------------------------------------------------
# League logs


def inspect_league_log(path: Path) -> dict[str, Any]:
    """The summary of an SSL league log: records by type, time span, vision and referee."""
    reader = LogReader(path)
    types: Counter[str] = Counter()
    vision: list[tuple[int, bytes]] = []
    referee: list[tuple[int, bytes]] = []
    first: int | None = None
    last = 0
    for record in reader:
        types[LOG_TYPES.get(record.type, f"type_{record.type}")] += 1
        first = record.t_ns if first is None else min(first, record.t_ns)
        last = max(last, record.t_ns)
        if record.type == 4:
            vision.append((record.t_ns, record.payload))
        elif record.type == 3:
            referee.append((record.t_ns, record.payload))
    t0 = first or 0
    cams, geometry = _camera_packets(vision)
    return {
        "file": str(path),
        "kind": "league_log",
        "complete": reader.problem is None,
        "read_error": reader.problem or "",
        "indexed": reader.indexed,
        "records": reader.count,
        "record_types": dict(sorted(types.items())),
        "duration_s": round((last - t0) / 1e9, 3) if first is not None else 0.0,
        "start_unix_ns": first,
        "vision": {"packets": len(vision), "geometry_packets": geometry, "cameras": cams},
        "referee": _referee(referee, t0),
    }


# ---------------------------------------------------------------------------------------------
# For a person


def render(s: dict[str, Any]) -> str:
    """The summary as text."""
    out = [f"{s['file']}: {'finished' if s['complete'] else 'not finished'}"]
    if s["read_error"]:
        out.append(f"  reading stopped early: {s['read_error']}")
    out.append(f"duration {s['duration_s']:.1f} s")
    if s["kind"] == "league_log":
        kinds = ", ".join(f"{k} {n}" for k, n in s["record_types"].items())
        out.append(f"records {s['records']}: {kinds}")
    else:
        if s["label"] or s["start_time"]:
            out.append(f"run {s['label'] or '-'}, started {s['start_time'] or '-'}")
        t = s["ticks"]
        lat = t["lateness"]
        out.append(
            f"ticks {t['count']} (late {t['late']}, missed {t['missed']}, overruns "
            f"{t['overruns']}, not recorded {t['not_recorded']}); lateness p50 "
            f"{lat['p50_us']:.0f} us, p99 {lat['p99_us']:.0f} us, max {lat['max_us']:.0f} us"
        )
        if s["label"] == REPLAY_LABEL:
            out.append(
                "  a replay's output: the lateness is the replayed recording's, the late and "
                "missed counts are not counted offline"
            )
    v = s["vision"]
    cams = ", ".join(
        f"camera {c}: {x['packets']} ({x['rate_hz']:.1f} Hz)" for c, x in v["cameras"].items()
    )
    out.append(f"vision {v['packets']} packets ({v['geometry_packets']} with geometry); {cams}")
    if v.get("rejections"):
        out.append("  rejected: " + _pairs(v["rejections"]))
    if v.get("dropped"):
        out.append("  not decoded: " + _pairs(v["dropped"]))
    r = s["referee"]
    out.append(f"referee {r['packets']} packets; commands: " + _changes(r["commands"]))
    out += _game_lines(r)
    if s["kind"] == "league_log":
        return "\n".join(out) + "\n"
    if r.get("rejections"):
        out.append("  rejected: " + _pairs(r["rejections"]))
    if r.get("dropped"):
        out.append("  not decoded: " + _pairs(r["dropped"]))
    radio = s["radio"]
    out.append(
        f"radio ({radio['backend']}) {radio['frames']} frames; TX status: "
        + (_pairs(radio["tx_status"]) or "none")
        + f"; outages {len(radio['outages'])}"
    )
    for start, end, state in radio["outages"]:
        out.append(f"  link {state} from {start:.1f} s to {end:.1f} s")
    out.append("safety: " + _changes(s["safety"]["changes"]))
    if any(s["game_states"]["seconds"]):
        out.append("game: " + _changes(s["game_states"]["changes"]))
    for rid, x in s["robots"].items():
        out.append(
            f"robot {rid}: {x['distance_m']:.2f} m, top speed {x['top_speed']:.2f} m/s, "
            f"on target {x['on_target_s']:.1f} s"
        )
    out += _play_lines(s["play"])
    stages = ", ".join(
        f"{k} {x['p50_us']:.0f}/{x['p99_us']:.0f}/{x['max_us']:.0f}" for k, x in s["stages"].items()
    )
    out.append(f"stages (us p50/p99/max): {stages}")
    g = s["recording_gaps"]
    if g["gaps"]:
        out.append(
            f"recorder gaps {g['gaps']}: {g['ticks_lost']} ticks, {g['datagrams_lost']} datagrams"
        )
    return "\n".join(out) + "\n"


def _game_lines(r: dict[str, Any]) -> list[str]:
    """The referee's game events, goals, score, cards and fouls (when it sent any)."""
    out = []
    if r["events"]:
        out.append("  events: " + _changes([[t, text] for t, text in r["events"]]))
    if r["goals"]:
        out.append(
            "  goals: "
            + ", ".join(f"{team} at {t:.1f} s ({b}:{y})" for t, team, b, y in r["goals"])
        )
    if r["score"]:
        out.append(f"  score blue {r['score']['blue']} : yellow {r['score']['yellow']}")
    for name, team in r.get("teams", {}).items():
        if team["fouls"] or team["yellow_cards"] or team["red_cards"]:
            out.append(
                f"  {name}: fouls {team['fouls']}, yellow cards {team['yellow_cards']}, "
                f"red cards {team['red_cards']}"
            )
    return out


def _play_lines(play: dict[str, Any]) -> list[str]:
    """The game layer's roles and skills per robot, and the kicks it asked for."""
    if not play:
        return []
    out = [f"play: {play['kicks']} kicks and {play['chips']} chips asked for"]
    for rid, x in play["robots"].items():
        roles = ", ".join(f"{k} {v:.1f} s" for k, v in x["roles"].items())
        skills = ", ".join(f"{k} {v:.1f} s" for k, v in x["skills"].items())
        out.append(f"  robot {rid}: roles {roles}; skills {skills}")
    return out


def _pairs(d: dict[str, Any]) -> str:
    return ", ".join(f"{k} {v}" for k, v in d.items())


def _changes(changes: list[list[Any]]) -> str:
    if not changes:
        return "none"
    shown = [f"{v or '-'} at {t:.1f} s" for t, v in changes[:12]]
    more = f" (+{len(changes) - 12} more)" if len(changes) > 12 else ""
    return ", ".join(shown) + more
