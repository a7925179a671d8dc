"""Values the planner takes and returns. Distances mm, speeds m/s, angles rad."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Goal:
    """Where one robot should go: a target position and, optionally, a final heading."""

    x: float
    y: float
    theta: float | None = None
    keeper: bool = False
    # The robot that takes our restart (kick-off, free kick, penalty, ball placement): the one
    # the rules let near the ball. The goal source names it.
    kicker: bool = False
    # What the robot should do with the ball when it reaches it (the radio carries these):
    # a straight kick or a chip at this speed (m/s, 0 = none), the dribbler at this fraction 0..1.
    kick: float = 0.0
    chip: float = 0.0
    dribbler: float = 0.0


@dataclass(frozen=True, slots=True)
class Limits:
    """Caps that the situation puts in force on top of the planner's own: ``speed_cap`` (m/s) is
    never exceeded (1.5 m/s during STOP, 0 in HALT); ``avoid_ball_mm`` > 0 keeps that distance
    from the ball; ``avoid_opponent_area_mm`` > 0 keeps that distance (centre to area) from the
    opponent area; ``keep_out`` lists the rules' other keep-out discs."""

    speed_cap: float = 3.0
    avoid_ball_mm: float = 0.0
    avoid_opponent_area_mm: float = 0.0
    # Discs (x, y, r) the robot's centre must stay out of: the rules' keep-out shapes (a
    # placement's segment as a chain of discs), avoided like robots of radius r.
    keep_out: tuple[tuple[float, float, float], ...] = ()
    # Our ball placer (RULES.md §7: robots may enter the defense areas while placing): the
    # opponent area is no keep-out either (a robot that may enter its own, ``Goal.keeper``).
    enter_opponent_area: bool = False


@dataclass(frozen=True, slots=True)
class BodyVelocity:
    """A velocity command in the robot's frame: forward, left (m/s), angular (rad/s, CCW)."""

    forward: float
    left: float
    angular: float


@dataclass(frozen=True, slots=True)
class PlannerState:
    """What the planner carries from one tick to the next for one robot."""

    speed: float = 0.0  # SP(k-1), the ramped speed commanded last tick (m/s)
    cycles: int = 0  # ticks since the robot started moving toward this goal
    side: int = 0  # avoidance side held by hysteresis: +1 left of the DPL, -1 right, 0 none
    blocker_id: int = -1  # the obstacle the held side refers to (-1: none, virtual ones < -1)
    goal_x: float = float("nan")  # the goal the state belongs to (a new goal restarts the ramp)
    goal_y: float = float("nan")
    settled: bool = False


@dataclass(frozen=True, slots=True)
class Decision:
    """Every intermediate value of one planning step, so a recording can explain each tick.

    Positions are field coordinates in the project's frame (mm). ``nan`` marks "not applicable".
    """

    robot_id: int
    target_x: float  # the (possibly moved out of a penalty area) final target
    target_y: float
    dist_to_target: float  # X_T_DPL, Eq. 9 (mm)
    blocker_id: int  # obstacle blocking the DPL (-1 none; virtual penalty obstacles < -1)
    side: int  # chosen avoidance side: +1 left, -1 right, 0 none
    ttp_x: float  # temporal target position (nan when heading straight to the target)
    ttp_y: float
    inside_ecr: bool  # the Eq. 16 rule was used
    cap_distance: float  # Eq. 6 cap from the distance to the final target (m/s)
    cap_turning: float  # Eq. 18 cap from the circle through robot, TTP and target (m/s; inf = none)
    cap_rule: float  # the cap the rules put in force (m/s)
    sp_max: float  # min of the caps and the planner's SP_max (m/s)
    speed: float  # SP(k), the ramped speed (m/s)
    heading: float  # direction of travel in the field frame (rad)
    command: BodyVelocity  # what the robot is told, in its own frame
    settled: bool  # within the settle distance and slow: the robot holds still
    note: str = ""  # why, when something unusual happened (both sides closed, error, ...)
    cap_approach: float = float("nan")  # final-approach cap (m/s), replaces SP_min below 60 mm
    members: tuple[int, ...] = ()  # ids of the obstacle group avoided together (neighbour chain)
    waiting: bool = False  # both sides closed: the robot stops and waits
