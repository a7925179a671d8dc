"""What a run did, read from its tick records: per robot, whether and when it reached its
target, how close it came to any opponent, how far it drove. Used by ``susano-ai sim`` for its
closing summary and by the full-stack tests."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

from .tick.record import TickRecord


@dataclass
class RobotRun:
    id: int
    target: tuple[float, float]
    reached: bool = False
    time_s: float = math.nan  # from the first tick to the first tick settled on the target
    final_error_mm: float = math.nan
    min_clearance_mm: float = math.inf  # to the nearest opponent centre, over the whole run
    path_mm: float = 0.0
    max_speed: float = 0.0  # tracked, m/s
    sides: frozenset[int] = frozenset()  # avoidance sides used (+1 left, -1 right)
    ttps: int = 0  # ticks heading for a temporal target position

    def line(self) -> str:
        state = f"reached in {self.time_s:4.1f} s" if self.reached else "NOT reached"
        clear = "-" if math.isinf(self.min_clearance_mm) else f"{self.min_clearance_mm:.0f} mm"
        return (
            f"robot {self.id}: {state}, final error {self.final_error_mm:5.1f} mm, "
            f"min clearance {clear}, path {self.path_mm / 1000:.2f} m, "
            f"top speed {self.max_speed:.2f} m/s"
        )


def summarize(
    ticks: Iterable[TickRecord],
    targets: Mapping[int, tuple[float, float]],
    *,
    tolerance_mm: float = 20.0,
    speed_tol: float = 0.05,
) -> list[RobotRun]:
    """Per robot of ``targets``: reached = within ``tolerance_mm`` of its final target and slower
    than ``speed_tol`` at some tick after that target was set (tracked state). The final target
    is the last one the planner worked toward (a scenario script may change it during the run);
    ``targets`` gives it for a robot that never got a decision.

    It reads ``ticks`` twice: a one-shot iterator is read into memory first; a re-iterable one
    (a list, :class:`susano_ai.recording.reader.TickFile` for a long recording) is not."""
    source: Iterable[TickRecord] = list(ticks) if iter(ticks) is ticks else ticks

    class _WithWorld:
        def __iter__(self) -> Iterator[TickRecord]:
            return (rec for rec in source if rec.world is not None)

    recs = _WithWorld()
    final = dict(targets)
    since: dict[int, int] = {}  # index of the tick from which the final target held
    for i, rec in enumerate(recs):
        for d in rec.decisions:
            if d.robot_id not in final:
                continue
            goal = (d.target_x, d.target_y)
            if d.robot_id not in since or math.dist(goal, final[d.robot_id]) > 1.0:
                since[d.robot_id] = i
            final[d.robot_id] = goal
    runs = {rid: RobotRun(rid, final[rid]) for rid in targets}
    last: dict[int, tuple[float, float]] = {}
    sides: dict[int, set[int]] = {rid: set() for rid in targets}
    t0 = next((rec.t_ns for rec in recs), 0)
    for i, rec in enumerate(recs):
        assert rec.world is not None
        for robot in rec.world.own:
            run = runs.get(robot.id)
            if run is None:
                continue
            if robot.id in last and not run.reached:  # after that, only tracking noise adds up
                run.path_mm += math.dist(last[robot.id], (robot.x, robot.y))
            last[robot.id] = (robot.x, robot.y)
            speed = math.hypot(robot.vx, robot.vy)
            run.max_speed = max(run.max_speed, speed)
            err = math.dist((robot.x, robot.y), run.target)
            run.final_error_mm = err
            settled = err <= tolerance_mm and speed < speed_tol
            if not run.reached and settled and i >= since.get(robot.id, 0):
                run.reached = True
                run.time_s = (rec.t_ns - t0) / 1e9
            for opp in rec.world.opponents:
                gap = math.hypot(opp.x - robot.x, opp.y - robot.y)
                run.min_clearance_mm = min(run.min_clearance_mm, gap)
        for d in rec.decisions:
            if d.robot_id in runs:
                if d.side:
                    sides[d.robot_id].add(d.side)
                if math.isfinite(d.ttp_x):
                    runs[d.robot_id].ttps += 1
    for rid, run in runs.items():
        run.sides = frozenset(sides[rid])
    return [runs[rid] for rid in sorted(runs)]
