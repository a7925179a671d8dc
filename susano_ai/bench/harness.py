"""Closed-loop planner harness: the planner every 16 ms against a kinematic omni robot.

The robot model: the body velocity command is turned into the field frame with the robot's TRUE
heading and executed one tick later (command latency); the velocity moves toward it by at most
``accel`` * dt per tick (a vector limit) and its magnitude is capped at ``max_speed``; position is
integrated with the new velocity. The planner sees the pose through seeded Gaussian vision noise
(``noise_mm`` per axis, ``noise_rad``) and the true velocity (a tracker's estimate). Obstacles
follow their script (``susano_ai.scenario.obstacle_position``); every own robot runs its own
planner and is an obstacle for the others; each is told the velocities planned for the robots
before it in the same tick (``plan(..., planned=...)``, used by the improved mode). The run ends
when every own robot has reached its target (true distance within ``settle_distance`` and true
speed under ``settle_speed`` while the planner reports settled) or at the scenario's timeout.

Pure: no clock unless a ``timer`` (integer ns, e.g. ``time.perf_counter_ns``) is passed, which
is used only to time the planner calls. Time, bound, ratio and path are those of the FIRST own
robot; ``reached`` needs every own robot there; distances, contacts, crashes and side switches
cover every own robot (against opponents and against each other, each pair once).

Distances: ``min_center_mm`` between centres, ``min_gap_mm`` the air between the two bodies
(centre distance minus the two 90 mm radii). A contact: a centre distance dropping under 180 mm.
A crash (RULES.md, the crash rule): a contact with an opponent whose relative velocity along the
centre line exceeds 1.5 m/s, with ours at fault (our speed higher, or within 0.3 m/s of theirs).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field

from ..field import Rect
from ..planner.improved import planned_velocity
from ..planner.planner import plan
from ..planner.types import Decision, Goal, Limits, PlannerState
from ..scenario import Scenario, obstacle_position
from ..settings import PlannerSettings
from ..units import s_to_ns
from ..world import RobotState, WorldState
from .bound import bang_bang_time, shortest_path

CONTACT_MM = 180.0
ROBOT_RADIUS_MM = 90.0
CRASH_SPEED = 1.5
CRASH_DRAWN = 0.3


@dataclass(frozen=True)
class SimParams:
    dt_s: float = 0.016
    accel: float = 3.0
    max_speed: float = 3.0
    latency_ticks: int = 1
    noise_mm: float = 2.0
    noise_rad: float = 0.005
    seed: int = 0


@dataclass(frozen=True)
class RunResult:
    """What one closed-loop run of a scenario gives (times s, distances mm)."""

    scenario: str
    reached: bool
    time_s: float  # time to settle (the run's length when not reached)
    bound_s: float
    bound_path_mm: float
    path_mm: float
    min_center_mm: float
    min_gap_mm: float
    contacts: int
    crashes: int
    side_switches: int
    team_side_switches: int
    robots: int
    robots_reached: int
    final_distance_mm: float
    compute_ns: tuple[int, ...]
    static: bool
    n_obstacles: int
    trace_x: tuple[float, ...] = ()
    trace_y: tuple[float, ...] = ()
    trace_speed: tuple[float, ...] = ()
    ttps: tuple[tuple[float, float], ...] = ()
    bound_path: tuple[tuple[float, float], ...] = ()
    obstacle_traces: tuple[tuple[tuple[float, float], ...], ...] = ()
    notes: tuple[str, ...] = field(default=())

    @property
    def ratio(self) -> float:
        if self.bound_s <= 0.0 or not math.isfinite(self.bound_s):
            return math.nan
        return self.time_s / self.bound_s


@dataclass
class _Body:
    x: float
    y: float
    th: float
    vx: float = 0.0
    vy: float = 0.0
    queue: list[tuple[float, float, float]] = field(default_factory=list)
    state: PlannerState = field(default_factory=PlannerState)
    reached: bool = False
    reach_t: float = math.nan


def forbidden_rects(scn: Scenario, keeper: bool) -> list[Rect]:
    """Penalty areas the robot may not enter (the bound's keep-out polygons). Each reaches back
    through the goal to beyond the field's outer edge: no path goes round behind the goal."""
    f = scn.field
    back = f.outer_area().x_max + 1000.0
    a = f.opponent_penalty_area()
    rects = [Rect(a.x_min, back, a.y_min, a.y_max)]
    if not keeper:
        a = f.own_penalty_area()
        rects.append(Rect(-back, a.x_max, a.y_min, a.y_max))
    return rects


def scenario_bound(
    scn: Scenario, params: SimParams, clearance: float = 250.0
) -> tuple[float, float, list[tuple[float, float]]]:
    """(bound_s, path_mm, path) for the first robot over the static obstacles, at the
    robot's acceleration and the lower of its speed limit and the scenario's speed cap."""
    robot = scn.robot
    circles = [o.pos for o in scn.obstacles if o.static]
    length, path = shortest_path(
        robot.start, robot.target, circles, forbidden_rects(scn, robot.keeper), clearance
    )
    vmax = min(params.max_speed, scn.speed_cap)
    return bang_bang_time(length, params.accel, vmax), length, path


def simulate(
    scn: Scenario,
    settings: PlannerSettings,
    params: SimParams = SimParams(),
    timer: Callable[[], int] | None = None,
    keep_trace: bool = True,
    bound: tuple[float, float, list[tuple[float, float]]] | None = None,
) -> RunResult:
    """Run ``scn`` closed loop (module docstring) and measure it."""
    rng = random.Random(params.seed)
    gauss = rng.gauss
    dt = params.dt_s
    dv_max = params.accel * dt
    limits = Limits(speed_cap=scn.speed_cap)
    bodies = [_Body(r.start[0], r.start[1], r.start_theta) for r in scn.robots]
    goals = [Goal(r.target[0], r.target[1], r.target_theta, r.keeper) for r in scn.robots]
    n_ticks = math.ceil(scn.timeout_s / dt)
    compute: list[int] = []
    xs: list[float] = []
    ys: list[float] = []
    sps: list[float] = []
    ttps: list[tuple[float, float]] = []
    obs_tr: list[list[tuple[float, float]]] = [[] for _ in scn.obstacles]
    notes: list[str] = []
    path = 0.0
    min_center = math.inf
    contacts = 0
    crashes = 0
    in_contact: set[tuple[int, int]] = set()
    switches = 0
    team_switches = 0
    last_side = [(-1, 0) for _ in bodies]
    n_own = len(bodies)
    nm = params.noise_mm
    nr = params.noise_rad
    zero_cmd = (0.0, 0.0, 0.0)
    t = 0.0
    for k in range(n_ticks + 1):
        t = k * dt
        obs = [obstacle_position(o, t) for o in scn.obstacles]
        # Each opponent's velocity as a tracker would see it (m/s): its last tick's motion.
        before = [
            obstacle_position(o, t - dt) if k else obstacle_position(o, t) for o in scn.obstacles
        ]
        opponents = tuple(
            RobotState(
                o.id,
                x + gauss(0.0, nm),
                y + gauss(0.0, nm),
                0.0,
                (x - px) / dt / 1e3,
                (y - py) / dt / 1e3,
            )
            for o, (x, y), (px, py) in zip(scn.obstacles, obs, before, strict=True)
        )
        own = tuple(
            RobotState(
                r.id, b.x + gauss(0.0, nm), b.y + gauss(0.0, nm), b.th + gauss(0.0, nr), b.vx, b.vy
            )
            for r, b in zip(scn.robots, bodies, strict=True)
        )
        world = WorldState(s_to_ns(t), own, opponents, None, scn.field)
        decisions: list[Decision] = []
        planned: dict[int, tuple[float, float]] = {}
        for i, b in enumerate(bodies):
            t0 = timer() if timer is not None else 0
            b.state, dec = plan(
                b.state, own[i], goals[i], world, scn.field, limits, settings, planned
            )
            if timer is not None:
                compute.append(timer() - t0)
            decisions.append(dec)
            planned[own[i].id] = planned_velocity(dec)
            c = dec.command
            b.queue.append((c.forward, c.left, c.angular))
        # metrics of the first robot, on the true state before this tick's motion
        p = bodies[0]
        dec0 = decisions[0]
        if keep_trace:
            xs.append(p.x)
            ys.append(p.y)
            sps.append(math.hypot(p.vx, p.vy))
            for j, q in enumerate(obs):
                obs_tr[j].append(q)
            if dec0.side != 0:
                ttps.append((dec0.ttp_x, dec0.ttp_y))
        if dec0.note and (not notes or notes[-1] != dec0.note):
            notes.append(dec0.note)
        for i, dec in enumerate(decisions):
            if dec.side != 0:
                held = last_side[i]
                if dec.blocker_id == held[0] and dec.side != held[1]:
                    switches += 1
                    team_switches += dec.blocker_id >= 100
                last_side[i] = (dec.blocker_id, dec.side)
        # every own robot against every opponent and every later own robot: (x, y, vx, vy) m/s
        movers = [(b.x, b.y, b.vx, b.vy) for b in bodies] + [
            (x, y, (x - px) / dt / 1e3, (y - py) / dt / 1e3)
            for (x, y), (px, py) in zip(obs, before, strict=True)
        ]
        for i in range(n_own):
            ax, ay, avx, avy = movers[i]
            for j in range(i + 1, len(movers)):
                ox, oy, ovx, ovy = movers[j]
                d = math.hypot(ox - ax, oy - ay)
                min_center = min(min_center, d)
                if d >= CONTACT_MM:
                    in_contact.discard((i, j))
                    continue
                if (i, j) in in_contact:
                    continue
                contacts += 1
                in_contact.add((i, j))
                if j >= n_own and _our_crash(ax, ay, avx, avy, ox, oy, ovx, ovy, d):
                    crashes += 1
        for i, b in enumerate(bodies):
            goal = scn.robots[i].target
            true_dist = math.hypot(goal[0] - b.x, goal[1] - b.y)
            if (
                not b.reached
                and decisions[i].settled
                and true_dist <= settings.settle_distance
                and math.hypot(b.vx, b.vy) < settings.settle_speed
            ):
                b.reached = True
                b.reach_t = t
        if all(b.reached for b in bodies):
            break
        for b in bodies:
            fwd, left, ang = b.queue.pop(0) if len(b.queue) > params.latency_ticks else zero_cmd
            ct = math.cos(b.th)
            st = math.sin(b.th)
            wx = fwd * ct - left * st
            wy = fwd * st + left * ct
            ddx = wx - b.vx
            ddy = wy - b.vy
            dn = math.hypot(ddx, ddy)
            if dn > dv_max:
                ddx *= dv_max / dn
                ddy *= dv_max / dn
            b.vx += ddx
            b.vy += ddy
            sp = math.hypot(b.vx, b.vy)
            if sp > params.max_speed:
                b.vx *= params.max_speed / sp
                b.vy *= params.max_speed / sp
            nx = b.x + b.vx * dt * 1000.0
            ny = b.y + b.vy * dt * 1000.0
            if b is p:
                path += math.hypot(nx - b.x, ny - b.y)
            b.x, b.y = nx, ny
            b.th = math.remainder(b.th + ang * dt, 2.0 * math.pi)
    p = bodies[0]
    goal0 = scn.robot.target
    if bound is None:
        bound = scenario_bound(scn, params, settings.r_cr)
    bound_s, bound_len, bound_path = bound
    return RunResult(
        scenario=scn.name,
        reached=all(b.reached for b in bodies),
        time_s=p.reach_t if p.reached else t,
        bound_s=bound_s,
        bound_path_mm=bound_len,
        path_mm=path,
        min_center_mm=min_center,
        min_gap_mm=min_center - 2.0 * ROBOT_RADIUS_MM,
        contacts=contacts,
        crashes=crashes,
        side_switches=switches,
        team_side_switches=team_switches,
        robots=n_own,
        robots_reached=sum(1 for b in bodies if b.reached),
        final_distance_mm=math.hypot(goal0[0] - p.x, goal0[1] - p.y),
        compute_ns=tuple(compute),
        static=all(o.static for o in scn.obstacles)
        and all(r.start == r.target for r in scn.robots[1:]),
        n_obstacles=len(scn.obstacles) + len(scn.robots) - 1,
        trace_x=tuple(xs),
        trace_y=tuple(ys),
        trace_speed=tuple(sps),
        ttps=tuple(ttps),
        bound_path=tuple(bound_path),
        obstacle_traces=tuple(tuple(tr) for tr in obs_tr),
        notes=tuple(notes),
    )


def _our_crash(
    ax: float, ay: float, avx: float, avy: float,
    ox: float, oy: float, ovx: float, ovy: float, d: float,
) -> bool:  # fmt: skip
    """The crash rule for a touch between ours (a) and an opponent (o), d the centre distance
    (mm), velocities m/s: the relative velocity along the centre line above 1.5 m/s, ours at
    fault (faster, or within 0.3 m/s of the other: drawn)."""
    if d < 1e-9:
        return False
    ux = (ox - ax) / d
    uy = (oy - ay) / d
    closing = (avx - ovx) * ux + (avy - ovy) * uy
    if closing <= CRASH_SPEED:
        return False
    return math.hypot(avx, avy) > math.hypot(ovx, ovy) - CRASH_DRAWN
