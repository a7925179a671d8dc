"""The tick record types: what one tick used and did, the safety states and the topics.

Pure dataclasses in the project's units (positions mm, velocities m/s, angles rad, times integer
ns); the protobuf converters live in :mod:`susano_ai.recording.records`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ..planner.types import Decision
from ..radio.types import LinkStatus
from ..world import WorldState

__all__ = [
    "DATAGRAM_TOPICS",
    "SAFETY_HALT",
    "SAFETY_OK",
    "SAFETY_SHUTDOWN",
    "SAFETY_STATES",
    "SAFETY_VISION_STALE",
    "TOPIC_CONTROL",
    "TOPIC_REFEREE",
    "TOPIC_SCENE",
    "TOPIC_TICK",
    "TOPIC_VISION",
    "LinkStatus",
    "RawDatagram",
    "RobotIntent",
    "TickRecord",
]

# Topics of a recording (docs/recording.md describes each).
TOPIC_TICK = "/tick"
TOPIC_VISION = "/vision/raw"
TOPIC_REFEREE = "/referee/raw"
TOPIC_SCENE = "/scene"
# Live control commands (JSON text, the control socket's request) stamped with the tick that
# applied them: replay re-applies them at the same tick.
TOPIC_CONTROL = "/control/raw"
DATAGRAM_TOPICS = (TOPIC_VISION, TOPIC_REFEREE, TOPIC_CONTROL)

# The safety states a tick reports.
SAFETY_OK = "ok"
SAFETY_VISION_STALE = "vision_stale"
SAFETY_HALT = "halt"
SAFETY_SHUTDOWN = "shutdown"
SAFETY_STATES = (SAFETY_OK, SAFETY_VISION_STALE, SAFETY_HALT, SAFETY_SHUTDOWN)


@dataclass(frozen=True, slots=True)
class RobotIntent:
    """What the game layer (docs/play.md) made of one robot this tick: its role, skill and the
    skill's phase, the skill's target point (mm) and the kick, chip (m/s) and dribbler (0..1)
    it asked for (before the rules layer)."""

    robot_id: int
    role: str
    skill: str
    phase: str
    target_x: float
    target_y: float
    kick: float = 0.0
    chip: float = 0.0
    dribbler: float = 0.0


@dataclass(frozen=True, slots=True)
class TickRecord:
    """Everything one tick used and did. ``world`` is None before the first vision frame.

    ``lateness_ns`` is ``t_ns - scheduled_ns``; ``vision_age_ns`` is -1 before any vision.
    ``stage_ns`` holds per-stage costs (ingest, predict, plan, encode, send, record: ns);
    ``counts`` holds running counters (vision rejections by reason, late ticks, overruns...).
    """

    tick: int
    t_ns: int
    scheduled_ns: int
    lateness_ns: int
    predict_ns: int
    vision_age_ns: int
    safety: str
    referee_command: str
    world: WorldState | None
    decisions: tuple[Decision, ...] = ()
    radio_frames: tuple[bytes, ...] = ()
    link: LinkStatus = field(default_factory=LinkStatus)
    stage_ns: Mapping[str, int] = field(default_factory=dict)
    counts: Mapping[str, int] = field(default_factory=dict)
    errors: tuple[str, ...] = ()
    # The game state (docs/rules.md) and, per robot, the constraints in force ("" / empty in
    # recordings made before the rules layer).
    game_state: str = ""
    constraints: Mapping[int, tuple[str, ...]] = field(default_factory=dict)
    # Per robot the game layer's role, skill and intent (empty unless goals.source = "play").
    intents: tuple[RobotIntent, ...] = ()


@dataclass(frozen=True, slots=True)
class RawDatagram:
    """One raw network datagram with its receive time (injected clock, ns)."""

    t_recv_ns: int
    data: bytes
    source: str = ""
