"""Scenarios: a field, own robots with start and target, scripted obstacles. TOML files, shared by
the planner benchmark, the embedded simulator and the daemon's scenario goal source.

Format (mm, rad, m/s, s)::

    name = "paper-fig12a"           # optional, defaults to the file name
    field = "div-a-2019"            # a shipped field profile by name, or a .toml path
    timeout_s = 15.0                # optional, default 20
    speed_cap = 3.0                 # optional rule cap in force for the whole run (m/s)
    description = "..."             # optional

    [robot]                         # one own robot, and/or a list [[robots]] of them
    id = 0                          # optional (default: 0, or the list position)
    start = [-1500.0, 200.0]
    start_theta = 0.0               # optional
    target = [-4500.0, 4300.0]
    target_theta = 1.57             # optional final heading
    keeper = false                  # optional

    [[obstacles]]                   # opponents
    id = 3                          # optional (default: the list position)
    pos = [-3450.0, 2250.0]
    vel = [0.0, 0.0]                # optional: constant velocity (m/s), forever
    # or: waypoints = [[x, y], ...] with speed = 1.0 (m/s): from pos through each waypoint at
    # constant speed, then stopping on the last one, or with loop = true back to pos and round
    # again.

A scenario with both ``[robot]`` and ``[[robots]]`` has the ``[robot]`` one first. Every problem
raises :class:`susano_ai.config.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .config import CONFIG_DIR, ConfigError, is_shipped_name, load_field_profile
from .field import FieldGeometry

SCENARIOS_DIR = CONFIG_DIR / "scenarios"  # the shipped ones (config/scenarios/ in the repository)

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class ScenarioRobot:
    id: int
    start: Point
    target: Point
    start_theta: float = 0.0
    target_theta: float | None = None
    keeper: bool = False
    # For the daemon's scenario script (the benchmark drives start -> target only): points
    # visited in order before the target, each once the robot has settled on it; and timed
    # targets (t_s after the start, x, y) that replace the robot's goal at that time.
    waypoints: tuple[Point, ...] = ()
    schedule: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True, slots=True)
class ScenarioObstacle:
    id: int
    pos: Point
    vel: Point = (0.0, 0.0)
    waypoints: tuple[Point, ...] = ()
    speed: float = 0.0
    loop: bool = False

    @property
    def static(self) -> bool:
        return not self.waypoints and self.vel == (0.0, 0.0)


@dataclass(frozen=True, slots=True)
class Scenario:
    name: str
    field: FieldGeometry
    robots: tuple[ScenarioRobot, ...]
    obstacles: tuple[ScenarioObstacle, ...]
    timeout_s: float = 20.0
    speed_cap: float = 3.0
    description: str = ""
    source: str = ""

    @property
    def keeper_id(self) -> int:
        """Our keeper for the rules: the robot marked ``keeper``, else an id no robot of the
        scenario has (the rules then let none of them into our defense area)."""
        marked = [r.id for r in self.robots if r.keeper]
        if marked:
            return min(marked)
        used = {r.id for r in self.robots}
        return next(i for i in range(16) if i not in used) if len(used) < 16 else 0

    @property
    def scripted(self) -> bool:
        """Some robot has waypoints or timed targets: a script for the daemon (``susano-ai
        sim``), not a start-to-target run the planner benchmark can measure."""
        return any(r.waypoints or r.schedule for r in self.robots)

    @property
    def robot(self) -> ScenarioRobot:
        """The primary robot (the first one), the one the benchmark measures."""
        return self.robots[0]


def obstacle_position(obstacle: ScenarioObstacle, t_s: float) -> Point:
    """Where ``obstacle`` is at ``t_s`` seconds after the start (mm)."""
    x, y = obstacle.pos
    if not obstacle.waypoints:
        return x + obstacle.vel[0] * 1000.0 * t_s, y + obstacle.vel[1] * 1000.0 * t_s
    path = [obstacle.pos, *obstacle.waypoints]
    if obstacle.loop:
        path.append(obstacle.pos)
    lengths = [math.dist(a, b) for a, b in itertools.pairwise(path)]
    total = sum(lengths)
    travelled = max(t_s, 0.0) * obstacle.speed * 1000.0
    if total <= 0.0:
        return path[-1]
    if obstacle.loop:
        travelled %= total
    elif travelled >= total:
        return path[-1]
    for (a, b), seg in zip(itertools.pairwise(path), lengths, strict=True):
        if travelled <= seg and seg > 0.0:
            f = travelled / seg
            return a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f
        travelled -= seg
    return path[-1]


# ---------------------------------------------------------------------------------------------
# Loading


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate one scenario file."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such scenario file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None
    return parse_scenario(data, str(p), default_name=p.stem)


def parse_scenario(data: dict[str, Any], where: str, default_name: str = "scenario") -> Scenario:
    """Validate a scenario table (as read from TOML); ``where`` names it in errors."""
    known = {"name", "field", "timeout_s", "speed_cap", "description", "robot", "robots"}
    known.add("obstacles")
    _check_keys(data, known, where, "")
    name = _str(data.get("name", default_name), where, "name")
    field_name = _str(data.get("field", "div-a-2026"), where, "field")
    field = load_field_profile(field_name, f"{where}: field")
    timeout = _num(data.get("timeout_s", 20.0), where, "timeout_s")
    if not 0.0 < timeout <= 3600.0:
        raise ConfigError(f"{where}: timeout_s: {timeout} is not in (0, 3600]")
    cap = _num(data.get("speed_cap", 3.0), where, "speed_cap")
    if not 0.0 <= cap <= 10.0:
        raise ConfigError(f"{where}: speed_cap: {cap} is not in [0, 10]")
    description = _str(data.get("description", ""), where, "description")

    robots: list[ScenarioRobot] = []
    if "robot" in data:
        robots.append(_robot(data["robot"], where, "robot", 0))
    if "robots" in data:
        items = data["robots"]
        if not isinstance(items, list):
            raise ConfigError(f"{where}: robots: expected an array of tables ([[robots]])")
        for i, item in enumerate(items):
            robots.append(_robot(item, where, f"robots[{i}]", len(robots)))
    if not robots:
        raise ConfigError(f"{where}: robot: a scenario needs a [robot] or [[robots]] table")
    _unique([r.id for r in robots], where, "robots")

    obstacles: list[ScenarioObstacle] = []
    items = data.get("obstacles", [])
    if not isinstance(items, list):
        raise ConfigError(f"{where}: obstacles: expected an array of tables ([[obstacles]])")
    for i, item in enumerate(items):
        obstacles.append(_obstacle(item, where, f"obstacles[{i}]", i))
    _unique([o.id for o in obstacles], where, "obstacles")
    return Scenario(name, field, tuple(robots), tuple(obstacles), timeout, cap, description, where)


def load_scenarios(path: str | Path) -> list[Scenario]:
    """A scenario file, or every ``*.toml`` in a folder (sorted by file name)."""
    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.toml"))
        if not files:
            raise ConfigError(f"{p}: no *.toml scenario files in this folder")
        return [load_scenario(f) for f in files]
    return [load_scenario(p)]


def find_scenario(name_or_path: str) -> Scenario:
    """A shipped scenario by bare name (config/scenarios/NAME.toml in the installed package), or
    a scenario file by path, relative to the current folder."""
    if not is_shipped_name(name_or_path):
        return load_scenario(name_or_path)
    candidate = SCENARIOS_DIR / f"{name_or_path}.toml"
    if candidate.is_file():
        return load_scenario(candidate)
    names = ", ".join(sorted(f.stem for f in SCENARIOS_DIR.glob("*.toml")))
    raise ConfigError(
        f"scenario '{name_or_path}': not found (shipped: {names}; a file of your own is a path"
        " ending in .toml)"
    )


def _robot(item: Any, where: str, key: str, default_id: int) -> ScenarioRobot:
    if not isinstance(item, dict):
        raise ConfigError(f"{where}: {key}: expected a table")
    known = {"id", "start", "start_theta", "target", "target_theta", "keeper"}
    known |= {"waypoints", "schedule"}
    _check_keys(item, known, where, key + ".")
    for required in ("start", "target"):
        if required not in item:
            raise ConfigError(f"{where}: missing key '{key}.{required}'")
    rid = _int(item.get("id", default_id), where, f"{key}.id")
    start = _point(item["start"], where, f"{key}.start")
    target = _point(item["target"], where, f"{key}.target")
    theta = _num(item.get("start_theta", 0.0), where, f"{key}.start_theta")
    tt = item.get("target_theta")
    target_theta = None if tt is None else _num(tt, where, f"{key}.target_theta")
    keeper = item.get("keeper", False)
    if not isinstance(keeper, bool):
        raise ConfigError(f"{where}: {key}.keeper: expected true or false, got {keeper!r}")
    raw = item.get("waypoints", [])
    if not isinstance(raw, list):
        raise ConfigError(f"{where}: {key}.waypoints: expected an array of [x, y] points")
    waypoints = tuple(_point(w, where, f"{key}.waypoints[{i}]") for i, w in enumerate(raw))
    raw = item.get("schedule", [])
    if not isinstance(raw, list):
        raise ConfigError(f"{where}: {key}.schedule: expected an array of [t_s, x, y]")
    schedule = []
    for i, entry in enumerate(raw):
        if not isinstance(entry, list) or len(entry) != 3:
            raise ConfigError(f"{where}: {key}.schedule[{i}]: expected [t_s, x, y]")
        t = _num(entry[0], where, f"{key}.schedule[{i}][0]")
        if not 0.0 <= t <= 3600.0:
            raise ConfigError(f"{where}: {key}.schedule[{i}]: time {t} is not in [0, 3600] s")
        x, y = _point(entry[1:], where, f"{key}.schedule[{i}]")
        schedule.append((t, x, y))
    schedule.sort()
    return ScenarioRobot(
        rid, start, target, theta, target_theta, keeper, waypoints, tuple(schedule)
    )


def _obstacle(item: Any, where: str, key: str, default_id: int) -> ScenarioObstacle:
    if not isinstance(item, dict):
        raise ConfigError(f"{where}: {key}: expected a table")
    _check_keys(item, {"id", "pos", "vel", "waypoints", "speed", "loop"}, where, key + ".")
    if "pos" not in item:
        raise ConfigError(f"{where}: missing key '{key}.pos'")
    oid = _int(item.get("id", default_id), where, f"{key}.id")
    pos = _point(item["pos"], where, f"{key}.pos")
    vel = _point(item.get("vel", [0.0, 0.0]), where, f"{key}.vel")
    raw = item.get("waypoints", [])
    if not isinstance(raw, list):
        raise ConfigError(f"{where}: {key}.waypoints: expected an array of [x, y] points")
    waypoints = tuple(_point(w, where, f"{key}.waypoints[{i}]") for i, w in enumerate(raw))
    speed = _num(item.get("speed", 0.0), where, f"{key}.speed")
    loop = item.get("loop", False)
    if not isinstance(loop, bool):
        raise ConfigError(f"{where}: {key}.loop: expected true or false, got {loop!r}")
    if waypoints and vel != (0.0, 0.0):
        raise ConfigError(f"{where}: {key}: give either vel or waypoints, not both")
    if waypoints and not 0.0 < speed <= 10.0:
        raise ConfigError(f"{where}: {key}.speed: waypoints need a speed in (0, 10] m/s")
    if not waypoints and ("speed" in item or "loop" in item):
        raise ConfigError(f"{where}: {key}: speed and loop only apply with waypoints")
    if math.hypot(*vel) > 10.0:
        raise ConfigError(f"{where}: {key}.vel: faster than 10 m/s")
    return ScenarioObstacle(oid, pos, vel, waypoints, speed, loop)


def _check_keys(table: dict[str, Any], known: set[str], where: str, prefix: str) -> None:
    for k in table:
        if k not in known:
            names = ", ".join(sorted(known))
            raise ConfigError(f"{where}: unknown key '{prefix}{k}' (known: {names})")


def _unique(ids: list[int], where: str, key: str) -> None:
    seen: set[int] = set()
    for i in ids:
        if i in seen:
            raise ConfigError(f"{where}: {key}: id {i} is used twice")
        seen.add(i)


def _num(value: Any, where: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: {key}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{where}: {key}: expected a finite number, got {value!r}")
    return float(value)


def _int(value: Any, where: str, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{where}: {key}: expected an integer, got {value!r}")
    if not 0 <= value <= 99:
        raise ConfigError(f"{where}: {key}: id {value} is not in 0..99")
    return value


def _str(value: Any, where: str, key: str) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{where}: {key}: expected a string, got {value!r}")
    return value


def _point(value: Any, where: str, key: str) -> Point:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ConfigError(f"{where}: {key}: expected [x, y], got {value!r}")
    x = _num(value[0], where, f"{key}[0]")
    y = _num(value[1], where, f"{key}[1]")
    if abs(x) > 1e5 or abs(y) > 1e5:
        raise ConfigError(f"{where}: {key}: [{x}, {y}] is far off any field")
    return x, y
