"""The simulator's game controller: runs a match beside a :class:`SimulatorCore` (pure).

:class:`MatchReferee` is stepped with the simulation time (``step(t_ns, core)``, as often as the
caller steps the core: every physics step in ``bench match``, every slice in the simulator's
edge) and returns the encoded ``Referee`` packets due: one at once on every new command, and one
every ``match.packet_period_ms`` otherwise, as the real game controller sends them. Commands
follow its conventions: ``command_counter`` +1 per new command, ``command_timestamp`` fixed per
command, ``packet_timestamp`` rising (µs on the clock ``epoch_ns`` + simulation time).

The match (SSL-Vision's frame; which goal each team defends comes from the own team's side):
stages first half, half time, second half, post game (``match.half_s`` of playing time each: the
clock runs only with the ball in play); each half starts with a kick-off (STOP, the ball put on
the centre spot, PREPARE_KICKOFF, NORMAL_START, FORCE_START after ``match.force_start_s`` when
the kicker does not kick). A goal: the score, STOP, then a kick-off for the team that conceded.
The ball out (RULES.md §11): STOP, a free kick for the opponent of the last toucher at the
rule's restart spot, the ball placed by the simulator (``match.auto_placement``, a teleport
through the core) or by that team (BALL_PLACEMENT with ``designated_position``, checked against
``match.placement_tolerance_mm``, at rest, within ``match.placement_timeout_s``; a failure gives
the free kick and the placement to the other team, a second failure is placed by the simulator).
A penalty kick (RULES.md §6) is PENALTY_KICK_FAILED, then a goal kick for the defenders, when its
ball leaves the field outside the goal, rolls 90 degrees or more off the way it was kicked, or is
still in play after ``match.penalty_s``.
No progress (RULES.md §2): while the game runs (the ball in play, neither team restarting), the
ball kept within 100 mm of one point for ``match.no_progress_s`` is NO_PROGRESS_IN_GAME (a
"stoppage" event, not a foul): STOP, then FORCE_START with the ball where it lay, or at the
nearest free-kick spot where that is no legal restart point. Timeouts on request
(:meth:`MatchReferee.request_timeout`) at the next stoppage.

Fouls, both teams, as RULES.md §8-10 has them: BOT_CRASH_UNIQUE / BOT_CRASH_DRAWN (the physics'
contacts: the approach speed along the centre line above 1.5 m/s, the faster robot at fault,
both when their speeds differ by less than 0.3 m/s; a free kick for the other team when
``match.crash_stops``), BOT_TOO_FAST_IN_STOP (after the 2 s grace, once per robot per stoppage),
BOT_TOO_CLOSE_IN_STOP (closer than 500 mm to the ball in STOP after the grace; recorded, not
counted: the rules give no automatic sanction), DEFENDER_TOO_CLOSE_TO_KICK_POINT (the kicker's
timer restarts), DEFENDER_IN_DEFENSE_AREA (a penalty), KEEPER_HELD_BALL (the ball inside a team's
own defense area for longer than ``match.keeper_held_s`` while the game runs: a free kick for
the other team from the nearest free-kick spot), ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA and
BOT_KICKED_BALL_TOO_FAST (non-stopping), ATTACKER_DOUBLE_TOUCHED_BALL (a free kick, not counted),
BOT_INTERFERED_PLACEMENT (+10 s placement time, one counted per placement). Every third counted
foul is a yellow card (a third active one: a red card), which lowers ``max_allowed_bots`` for
``match.yellow_card_s`` of playing time. Every goal, out, foul, card, placement and stoppage is a
:class:`MatchEvent` (with the robots and positions) in :attr:`MatchReferee.events` and the
packets' ``status_message`` (PROTOCOLS.md does not give GameEvent's fields).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from ..field import FieldGeometry, Rect
from ..referee import TeamValues, encode_referee
from ..settings import MatchSettings, Side, TeamColor
from ..units import ms_to_ns, s_to_ns
from .core import SimulatorCore, other_color
from .physics import Pose, robot_of
from .protocol import BallTeleport, SimulatorControl, encode_simulator_command

ROBOT_RADIUS = 90.0
BALL_RADIUS = 21.5
STOP_SPEED = 1.5  # m/s
STOP_DISTANCE = 500.0  # mm from the robot's side to the ball
GRACE_S = 2.0
# A penalty kick's ball rolls "the way it was kicked" once this fast (m/s), and is turned when it
# then rolls this fast at 90 degrees or more off that way (RULES.md §6).
PENALTY_ROLL_SPEED = 0.5
CRASH_SPEED = 1.5
CRASH_DRAWN = 0.3
MAX_KICK_SPEED = 6.5
BALL_MOVED_MM = 50.0
PLACEMENT_CLEAR_MM = 50.0  # robots keep this from the ball for the placer's free kick
PLACEMENT_FREE_MM = 500.0  # the non-placing team keeps this from the ball-target segment
PLACEMENT_EXTRA_S = 10.0  # per interference
SKIP_PLACEMENT_MM = 1000.0
SKIP_PLACEMENT_DEFENSE_MM = 700.0
LINE_MARGIN = 200.0
DEFENSE_MARGIN = 1000.0
MAX_PLACEMENT_FAILURES = 5
# Robot placement's preconditions: a ball this near two walls lies in a corner; beyond the goal
# line and within this of the goal's width, behind the goal (RULES.md §7).
CORNER_MM = 300.0
# No progress: the ball "stays" while it keeps within this of where the stall began (the real
# game controller's tolerance, 0.1 m); a ball moved further starts a new stall from there.
STALL_RADIUS_MM = 100.0
CARDS_FOR_RED = 2  # a card while this many are active is red

# Fouls counted in the foul counter (the others are recorded only).
COUNTED = frozenset(
    {
        "BOT_CRASH_UNIQUE",
        "BOT_CRASH_DRAWN",
        "BOT_TOO_FAST_IN_STOP",
        "DEFENDER_TOO_CLOSE_TO_KICK_POINT",
        "ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA",
        "BOT_KICKED_BALL_TOO_FAST",
        "BOT_INTERFERED_PLACEMENT",
        "KEEPER_HELD_BALL",
    }
)
STOP_FOULS = frozenset({"BOT_TOO_FAST_IN_STOP", "BOT_TOO_CLOSE_IN_STOP"})
DEFENSE_AREA_FOULS = frozenset(
    {"DEFENDER_IN_DEFENSE_AREA", "ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA"}
)
CRASHES = frozenset({"BOT_CRASH_UNIQUE", "BOT_CRASH_DRAWN"})

# Phases in which the ball may be played (the match clock runs in the first three).
RUNNING, KICKOFF, FREE_KICK, PENALTY = "running", "kickoff", "free_kick", "penalty"
STOPPED, PREPARE, PLACEMENT, TIMEOUT, BREAK, POST = (
    "stopped",
    "prepare",
    "placement",
    "timeout",
    "break",
    "post",
)
PLAYING = frozenset({RUNNING, KICKOFF, FREE_KICK, PENALTY})
CLOCK_RUNS = frozenset({RUNNING, KICKOFF, FREE_KICK})


@dataclass(frozen=True, slots=True)
class MatchEvent:
    """One thing the referee saw or decided. ``team``: the offending team of a foul or card, the
    scoring team of a goal, the team that gets the restart of an out; ``robots`` the robots
    involved with their positions (color, id, x, y mm); ``x, y`` where it happened (the ball,
    or the robot for a robot's foul)."""

    t_ns: int
    kind: str  # goal, out, foul, card, placement, timeout, stage, stoppage
    type: str  # GOAL, BALL_LEFT_FIELD_TOUCH_LINE, BOT_CRASH_UNIQUE, NO_PROGRESS_IN_GAME, ...
    team: TeamColor | None
    x: float
    y: float
    robots: tuple[tuple[TeamColor, int, float, float], ...] = ()
    counted: bool = False
    detail: tuple[tuple[str, Any], ...] = ()

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kind": self.kind,
            "type": self.type,
            "team": self.team,
            "x": round(self.x, 1),
            "y": round(self.y, 1),
            "robots": [
                {"color": c, "id": i, "x": round(x, 1), "y": round(y, 1)}
                for c, i, x, y in self.robots
            ],
        }
        if self.kind == "foul":
            out["counted"] = self.counted
        for k, v in self.detail:
            out[k] = v
        return out


@dataclass(frozen=True, slots=True)
class Restart:
    """What follows a stoppage: ``kind`` kickoff, free_kick, penalty or force_start, for
    ``team`` (None: force_start), with the ball at ``spot`` (vision mm)."""

    kind: str
    team: TeamColor | None
    spot: tuple[float, float]


@dataclass(slots=True)
class TeamRecord:
    """One team's side of the match, as the Referee packet's TeamInfo carries it."""

    name: str
    goalkeeper: int
    timeouts: int
    timeout_left_s: float
    score: int = 0
    fouls: int = 0  # the foul counter
    yellow_cards: int = 0
    red_cards: int = 0
    card_left_s: list[float] = field(default_factory=list)  # active yellow cards
    placement_failures: int = 0
    placements: int = 0
    placements_ok: int = 0
    placement_times_s: list[float] = field(default_factory=list)
    by_type: Counter[str] = field(default_factory=Counter)  # every foul recorded

    def values(self, max_robots: int) -> TeamValues:
        return TeamValues(
            name=self.name,
            score=self.score,
            red_cards=self.red_cards,
            yellow_card_times_us=tuple(round(s * 1e6) for s in self.card_left_s),
            yellow_cards=self.yellow_cards,
            timeouts=self.timeouts,
            timeout_time_us=round(self.timeout_left_s * 1e6),
            goalkeeper=self.goalkeeper,
            foul_counter=self.fouls,
            ball_placement_failures=self.placement_failures,
            can_place_ball=self.placement_failures < MAX_PLACEMENT_FAILURES,
            max_allowed_bots=self.max_allowed_bots(max_robots),
            ball_placement_failures_reached=self.placement_failures >= MAX_PLACEMENT_FAILURES,
        )

    def max_allowed_bots(self, max_robots: int) -> int:
        return max(0, max_robots - len(self.card_left_s) - self.red_cards)


@dataclass(slots=True)
class _Placement:
    team: TeamColor
    restart: Restart
    start_ns: int
    deadline_ns: int
    attempt: int  # 1: the free kick's team, 2: the other team after a failure
    # since when each robot of the other team is in the way (-1: its stay has been called)
    inside_ns: dict[tuple[TeamColor, int], int] = field(default_factory=dict)
    interfered: bool = False


def _dist_point_segment(
    px: float, py: float, a: tuple[float, float], b: tuple[float, float]
) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n2 = dx * dx + dy * dy
    t = 0.0 if n2 <= 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / n2))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


class MatchReferee:
    """A match, refereed; see the module's docstring. ``own_color`` / ``own_side``: the
    simulator's own team and the half of SSL-Vision's x axis holding its goal (the other team
    defends the other goal). ``keepers``: each team's goalkeeper id. ``placers``: the teams
    that place the ball themselves when ``match.auto_placement`` is off (a team that cannot,
    such as the baseline, has its placements done by the simulator; default both)."""

    def __init__(
        self,
        settings: MatchSettings,
        field: FieldGeometry,
        *,
        own_color: TeamColor,
        own_side: Side,
        keepers: dict[TeamColor, int] | None = None,
        epoch_ns: int = 0,
        placers: frozenset[TeamColor] = frozenset({"blue", "yellow"}),
    ) -> None:
        self.s = settings
        self.placers = placers
        self.field = field
        self.epoch_ns = epoch_ns
        opp = other_color(own_color)
        other_side: Side = "positive" if own_side == "negative" else "negative"
        self.side: dict[TeamColor, Side] = {own_color: own_side, opp: other_side}
        keepers = keepers or {}
        self.teams: dict[TeamColor, TeamRecord] = {
            c: TeamRecord(
                name=settings.blue_name if c == "blue" else settings.yellow_name,
                goalkeeper=keepers.get(c, 0),
                timeouts=settings.timeouts,
                timeout_left_s=settings.timeout_total_s,
            )
            for c in ("blue", "yellow")
        }
        self.events: list[MatchEvent] = []
        self._drained = 0
        self.stage = "NORMAL_FIRST_HALF_PRE"
        self.command = "HALT"
        self.next_command: str | None = None
        self.designated: tuple[float, float] | None = None
        self.command_counter = 0
        self.command_ts_us = 0
        self.packet_ts_us = 0
        self.phase = STOPPED
        self.phase_ns = 0  # when the phase began
        self.deadline_ns: int | None = None
        self.restart: Restart | None = None  # the restart the current stoppage leads to
        self.played_s = 0.0  # playing time of the current half
        self.break_end_ns = 0
        self.packets = 0
        self._packet_period_ns = max(1, ms_to_ns(settings.packet_period_ms))
        self._check_period_ns = max(1, ms_to_ns(settings.check_period_ms))
        self._next_packet_ns = 0
        self._next_check_ns = 0
        self._next_placement_ns = 0
        self._last_ns: int | None = None
        self._contacts_seen = 0
        self._touch_ns = -1
        self._touch: tuple[TeamColor, int] | None = None
        self._kicker: tuple[TeamColor, int] | None = None  # who took the restart
        self._kick_spot: tuple[float, float] | None = None
        # a penalty kick's ball: the way it was kicked (vx, vy; None: not rolling yet)
        self._penalty_way: tuple[float, float] | None = None
        self._restart_spot: tuple[float, float] | None = None
        self._in_play = True
        self._stop_flagged: set[tuple[str, TeamColor, int]] = set()
        self._raised_ns: dict[tuple[str, TeamColor], int] = {}
        self._placement: _Placement | None = None
        self._stall: tuple[int, float, float] | None = None  # since when, where the ball lay
        self._held: tuple[TeamColor, int] | None = None  # whose defense area holds it, since
        self._timeout_requests: list[TeamColor] = []
        self._timeout_team: TeamColor | None = None
        self._started = False
        self._status = ""

    @classmethod
    def for_core(
        cls,
        core: SimulatorCore,
        settings: MatchSettings,
        *,
        opponent_keeper: int = 0,
        placers: frozenset[TeamColor] = frozenset({"blue", "yellow"}),
    ) -> MatchReferee:
        """A referee for ``core``'s world and team settings (epoch from the core)."""
        cfg = core.config
        return cls(
            settings,
            cfg.geometry,
            own_color=core.own_color,
            own_side=cfg.team.side,
            keepers={core.own_color: cfg.team.keeper_id, core.opp_color: opponent_keeper},
            epoch_ns=core.epoch_ns,
            placers=placers,
        )

    # -- state for readers ---------------------------------------------------------------

    @property
    def finished(self) -> bool:
        return self.phase == POST

    @property
    def ball_in_play(self) -> bool:
        return self.phase in PLAYING and self._in_play

    def score(self, color: TeamColor) -> int:
        return self.teams[color].score

    def drain_events(self) -> list[MatchEvent]:
        """The events since the last call (the ground-truth writer takes them)."""
        out = self.events[self._drained :]
        self._drained = len(self.events)
        return out

    def request_timeout(self, color: TeamColor) -> bool:
        """A team asks for a timeout: taken at the next stoppage (False: none left)."""
        team = self.teams[color]
        if team.timeouts <= 0 or team.timeout_left_s <= 0.0 or color in self._timeout_requests:
            return False
        self._timeout_requests.append(color)
        return True

    # -- the step ------------------------------------------------------------------------

    def step(self, t_ns: int, core: SimulatorCore) -> list[bytes]:
        """Advance to ``t_ns`` (the core's time): judge what happened, command what follows;
        returns the Referee packets due, oldest first."""
        out: list[bytes] = []
        if not self._started:
            self._started = True
            self._stop_for(Restart("kickoff", self.s.first_kickoff, (0.0, 0.0)), t_ns, core, out)
        dt_s = 0.0 if self._last_ns is None else max(0, t_ns - self._last_ns) * 1e-9
        self._last_ns = t_ns
        self._clock(dt_s, t_ns, core, out)
        self._touches(t_ns, core, out)
        self._ball_events(t_ns, core, out)
        self._crashes(t_ns, core, out)
        if t_ns >= self._next_check_ns:
            self._next_check_ns = t_ns + self._check_period_ns
            self._robot_checks(t_ns, core, out)
            self._stall_checks(t_ns, core, out)
        self._phase_step(t_ns, core, out)
        if t_ns >= self._next_packet_ns:
            out.append(self._packet(t_ns))
        return out

    # -- time ----------------------------------------------------------------------------

    def _clock(self, dt_s: float, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        if self.phase not in CLOCK_RUNS or dt_s <= 0.0:
            return
        self.played_s += dt_s
        for team in self.teams.values():
            team.card_left_s = [c - dt_s for c in team.card_left_s if c - dt_s > 0.0]
        if self.played_s >= self.s.half_s and self.stage in (
            "NORMAL_FIRST_HALF",
            "NORMAL_SECOND_HALF",
        ):
            self._end_half(t_ns, core, out)

    def _end_half(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        self._placement = None
        self.restart = None
        if self.stage == "NORMAL_FIRST_HALF":
            self.stage = "NORMAL_HALF_TIME"
            self._event(t_ns, "stage", "NORMAL_HALF_TIME", None, core)
            self._set_phase(BREAK, t_ns, t_ns + s_to_ns(self.s.half_time_s))
        else:
            self.stage = "POST_GAME"
            self._event(t_ns, "stage", "POST_GAME", None, core)
            self._set_phase(POST, t_ns, None)
        self.next_command = None
        self.designated = None
        self._command("STOP" if self.phase == BREAK else "HALT", t_ns, out)

    def _us(self, t_ns: int) -> int:
        return (self.epoch_ns + t_ns) // 1000

    # -- commands and packets ------------------------------------------------------------

    def _command(self, command: str, t_ns: int, out: list[bytes]) -> None:
        self.command = command
        self.command_counter += 1
        self.command_ts_us = max(self._us(t_ns), self.command_ts_us + 1, self.packet_ts_us + 1)
        out.append(self._packet(t_ns))

    def _packet(self, t_ns: int) -> bytes:
        self.packet_ts_us = max(self._us(t_ns), self.packet_ts_us + 1, self.command_ts_us)
        self._next_packet_ns = t_ns + self._packet_period_ns
        self.packets += 1
        if self.phase == BREAK:
            left_s = max(0.0, (self.break_end_ns - t_ns) * 1e-9)
        else:
            left_s = max(0.0, self.s.half_s - self.played_s)
        remaining = None
        if self.deadline_ns is not None and self.phase in (PLACEMENT, KICKOFF, FREE_KICK, PENALTY):
            remaining = max(0, self.deadline_ns - t_ns) // 1000
        return encode_referee(
            self.command,
            self.stage,
            command_counter=self.command_counter,
            packet_timestamp_us=self.packet_ts_us,
            command_timestamp_us=self.command_ts_us,
            designated_position=self.designated,
            blue_team_on_positive_half=self.side["blue"] == "positive",
            next_command=self.next_command,
            yellow=self.teams["yellow"].values(self.s.max_robots),
            blue=self.teams["blue"].values(self.s.max_robots),
            stage_time_left_us=round(left_s * 1e6),
            current_action_time_remaining_us=remaining,
            status_message=self._status or None,
        )

    def _set_phase(self, phase: str, t_ns: int, deadline_ns: int | None) -> None:
        self.phase = phase
        self.phase_ns = t_ns
        self.deadline_ns = deadline_ns
        if phase == BREAK and deadline_ns is not None:
            self.break_end_ns = deadline_ns

    # -- stoppages and restarts ----------------------------------------------------------

    def _stop_for(self, restart: Restart, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        """STOP now; ``restart`` follows after ``match.stop_s`` (a timeout first if asked)."""
        self._placement = None
        self._kicker = None
        self._stop_flagged.clear()
        self.restart = restart
        self.designated = None
        if restart.kind in ("kickoff", "penalty") or self._referee_places(restart):
            self._teleport_ball(core, restart.spot)
        self.next_command = self._next_of(restart, core)
        self._set_phase(STOPPED, t_ns, t_ns + s_to_ns(self.s.stop_s))
        self._command("STOP", t_ns, out)

    def _referee_places(self, r: Restart) -> bool:
        """A free kick whose ball the simulator puts on the spot at once (no team places)."""
        if r.kind != "free_kick" or r.team is None:
            return r.kind == "force_start"
        return not self._places(r.team)

    def _places(self, team: TeamColor) -> bool:
        """The team places the ball itself (not the simulator)."""
        if self.s.auto_placement or team not in self.placers:
            return False
        return self.teams[team].values(0).can_place_ball

    def _next_of(self, r: Restart, core: SimulatorCore) -> str:
        team = (r.team or "").upper()
        if r.kind == "kickoff":
            return f"PREPARE_KICKOFF_{team}"
        if r.kind == "penalty":
            return f"PREPARE_PENALTY_{team}"
        if r.kind == "force_start":
            return "FORCE_START"
        if self._referee_places(r) or self._no_placement_needed(r, core):
            return f"DIRECT_FREE_{team}"
        return f"BALL_PLACEMENT_{team}"

    def _placeable(self, core: SimulatorCore) -> bool:
        """RULES.md §7's preconditions for robot placement: the ball is seen and lies neither
        in a corner of the field (beyond both lines, or within ``CORNER_MM`` of two walls)
        nor behind a goal (beyond the goal line within ``CORNER_MM`` of the goal's width)."""
        ball = core.ball_state()
        if ball is None:
            return False
        f = self.field
        wall = f.outer_area()
        x, y = abs(ball.x), abs(ball.y)
        beyond_x, beyond_y = x > f.half_length, y > f.half_width
        near_x = x > wall.x_max - CORNER_MM
        near_y = y > wall.y_max - CORNER_MM
        corner = (beyond_x and beyond_y) or (near_x and near_y)
        behind_goal = beyond_x and y < f.goal_width / 2.0 + CORNER_MM
        return not (corner or behind_goal)

    def _no_placement_needed(self, r: Restart, core: SimulatorCore) -> bool:
        ball = core.ball_state()
        if ball is None:
            return False
        f = self.field
        inside = abs(ball.x) <= f.half_length and abs(ball.y) <= f.half_width
        at_rest = math.hypot(ball.vx, ball.vy) <= self.s.placement_rest_speed
        near = math.hypot(ball.x - r.spot[0], ball.y - r.spot[1]) <= SKIP_PLACEMENT_MM
        clear = all(
            self._distance_to_rect(ball.x, ball.y, self._defense_area(c))
            >= SKIP_PLACEMENT_DEFENSE_MM
            for c in ("blue", "yellow")
        )
        return inside and at_rest and near and clear

    def _phase_step(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        phase = self.phase
        due = self.deadline_ns is not None and t_ns >= self.deadline_ns
        if phase == STOPPED and due:
            self._after_stop(t_ns, core, out)
        elif phase == PREPARE and due:
            self._normal_start(t_ns, core, out)
        elif phase in (KICKOFF, FREE_KICK):
            self._restart_running(t_ns, core, out, due)
        elif phase == PENALTY:
            if due or (self._in_play and self._penalty_turned(core)):
                self._event(t_ns, "foul", "PENALTY_KICK_FAILED", self._kicking_team(), core)
                defender = other_color(self._kicking_team() or "blue")
                self._stop_for(
                    self._free_kick(defender, self._goal_kick_spot(defender, 1.0)), t_ns, core, out
                )
            elif not self._in_play:
                self._note_moved(core)
        elif phase == PLACEMENT:
            self._placement_step(t_ns, core, out)
        elif phase == TIMEOUT and due:
            team = self.teams[self._timeout_team or "blue"]
            team.timeout_left_s = max(0.0, team.timeout_left_s - (t_ns - self.phase_ns) * 1e-9)
            self._timeout_team = None
            self._set_phase(STOPPED, t_ns, t_ns + s_to_ns(self.s.stop_s))
            self._command("STOP", t_ns, out)
        elif phase == BREAK and due:
            self.stage = "NORMAL_SECOND_HALF_PRE"
            self.played_s = 0.0
            self._event(t_ns, "stage", self.stage, None, core)
            second = other_color(self.s.first_kickoff)
            self._stop_for(Restart("kickoff", second, (0.0, 0.0)), t_ns, core, out)

    def _after_stop(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        if self._timeout_requests:
            color = self._timeout_requests.pop(0)
            team = self.teams[color]
            team.timeouts -= 1
            self._timeout_team = color
            length = min(self.s.timeout_s, team.timeout_left_s)
            self._event(t_ns, "timeout", f"TIMEOUT_{color.upper()}", color, core)
            self._set_phase(TIMEOUT, t_ns, t_ns + s_to_ns(length))
            self._command(f"TIMEOUT_{color.upper()}", t_ns, out)
            return
        r = self.restart
        if r is None:
            return
        nxt = self.next_command or self._next_of(r, core)
        self.next_command = None
        if nxt.startswith("PREPARE_"):
            self._set_phase(PREPARE, t_ns, t_ns + s_to_ns(self.s.prepare_s))
            self._command(nxt, t_ns, out)
        elif nxt == "FORCE_START":
            self._begin_play(RUNNING, t_ns, None, core)
            self._command("FORCE_START", t_ns, out)
        elif nxt.startswith("BALL_PLACEMENT") and r.team is not None and self._placeable(core):
            self._start_placement(r.team, r, 1, t_ns, core, out)
        elif nxt.startswith("BALL_PLACEMENT") and r.team is not None:
            # in a corner or behind a goal the rules let no robot place it: the referee does
            self._teleport_ball(core, r.spot)
            self._free_kick_start(r, t_ns, core, out)
        else:
            self._free_kick_start(r, t_ns, core, out)

    def _begin_play(
        self, phase: str, t_ns: int, deadline_ns: int | None, core: SimulatorCore
    ) -> None:
        self._set_phase(phase, t_ns, deadline_ns)
        ball = core.ball_state()
        self._restart_spot = None if ball is None else (ball.x, ball.y)
        self._in_play = phase == RUNNING
        self._kicker = None
        self._kick_spot = None
        self._penalty_way = None
        if self.stage.endswith("_PRE"):
            self.stage = self.stage[: -len("_PRE")]
            self._event(t_ns, "stage", self.stage, None, core)

    def _free_kick_start(
        self, r: Restart, t_ns: int, core: SimulatorCore, out: list[bytes]
    ) -> None:
        self.designated = None
        if self._referee_places(r) and self._off_spot(core, r.spot):
            # a robot at the spot pushed the ball put there at the STOP away: again
            self._teleport_ball(core, r.spot)
        self._begin_play(FREE_KICK, t_ns, t_ns + s_to_ns(self.s.free_kick_s), core)
        self._command(f"DIRECT_FREE_{(r.team or 'blue').upper()}", t_ns, out)

    @staticmethod
    def _off_spot(core: SimulatorCore, spot: tuple[float, float]) -> bool:
        """The ball lies more than ``BALL_MOVED_MM`` from ``spot``."""
        ball = core.ball_state()
        return ball is not None and math.hypot(ball.x - spot[0], ball.y - spot[1]) > BALL_MOVED_MM

    def _normal_start(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        r = self.restart
        if r is not None and r.kind == "penalty":
            self._begin_play(PENALTY, t_ns, t_ns + s_to_ns(self.s.penalty_s), core)
        else:
            self._begin_play(KICKOFF, t_ns, t_ns + s_to_ns(self.s.force_start_s), core)
        self._command("NORMAL_START", t_ns, out)

    def _note_moved(self, core: SimulatorCore) -> None:
        ball = core.ball_state()
        spot = self._restart_spot
        if ball is None or spot is None:
            return
        if math.hypot(ball.x - spot[0], ball.y - spot[1]) >= BALL_MOVED_MM:
            self._in_play = True

    def _restart_running(self, t_ns: int, core: SimulatorCore, out: list[bytes], due: bool) -> None:
        if self._in_play:
            return
        self._note_moved(core)
        if self._in_play:
            self.phase = RUNNING
            self.deadline_ns = None
            return
        if due and self.phase == KICKOFF:  # the kicker did not kick
            self._begin_play(RUNNING, t_ns, None, core)
            self._command("FORCE_START", t_ns, out)
        elif due:  # a free kick in play after its time without a kick
            self._in_play = True
            self.phase = RUNNING
            self.deadline_ns = None

    def _penalty_turned(self, core: SimulatorCore) -> bool:
        """A penalty kick in play whose ball now rolls 90 degrees or more off the way it was
        kicked (RULES.md §6: the keeper turned it; the kicker may only move it toward the goal
        under attack): no goal. The way it was kicked is the ball's direction when it first
        rolls faster than ``PENALTY_ROLL_SPEED`` after the kick."""
        ball = core.ball_state()
        if ball is None or math.hypot(ball.vx, ball.vy) < PENALTY_ROLL_SPEED:
            return False
        if self._penalty_way is None:
            self._penalty_way = (ball.vx, ball.vy)
            return False
        return ball.vx * self._penalty_way[0] + ball.vy * self._penalty_way[1] <= 0.0

    def _kicking_team(self) -> TeamColor | None:
        r = self.restart
        return None if r is None else r.team

    # -- placement -----------------------------------------------------------------------

    def _start_placement(
        self,
        team: TeamColor,
        r: Restart,
        attempt: int,
        t_ns: int,
        core: SimulatorCore,
        out: list[bytes],
    ) -> None:
        self.teams[team].placements += 1
        deadline = t_ns + s_to_ns(self.s.placement_timeout_s)
        self._placement = _Placement(team, r, t_ns, deadline, attempt)
        self.designated = r.spot
        self.next_command = f"DIRECT_FREE_{team.upper()}"
        self._set_phase(PLACEMENT, t_ns, deadline)
        self._command(f"BALL_PLACEMENT_{team.upper()}", t_ns, out)

    def _placement_step(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        p = self._placement
        ball = core.ball_state()
        if p is None or ball is None or t_ns < self._next_placement_ns:
            return
        self._next_placement_ns = t_ns + self._check_period_ns
        target = p.restart.spot
        poses = core.poses()
        self._interference(p, poses, (ball.x, ball.y), t_ns, core)
        off = math.hypot(ball.x - target[0], ball.y - target[1])
        at_rest = math.hypot(ball.vx, ball.vy) <= self.s.placement_rest_speed
        clear = all(
            math.hypot(q.x - ball.x, q.y - ball.y) >= ROBOT_RADIUS + PLACEMENT_CLEAR_MM
            for q in poses
        )
        early = t_ns - p.start_ns < s_to_ns(self.s.placement_min_s)
        team = self.teams[p.team]
        if off <= self.s.placement_tolerance_mm and at_rest and clear and not early:
            took = (t_ns - p.start_ns) * 1e-9
            team.placements_ok += 1
            team.placement_times_s.append(took)
            team.placement_failures = max(0, team.placement_failures - 1)
            self._event(
                t_ns,
                "placement",
                "PLACEMENT_SUCCEEDED",
                p.team,
                core,
                detail=(("time_s", round(took, 3)), ("off_mm", round(off, 1))),
            )
            self._placement = None
            self.next_command = None
            self._free_kick_start(Restart("free_kick", p.team, target), t_ns, core, out)
        elif t_ns >= p.deadline_ns:
            team.placement_failures += 1
            self._event(
                t_ns,
                "placement",
                "PLACEMENT_FAILED",
                p.team,
                core,
                detail=(("off_mm", round(off, 1)),),
            )
            other = other_color(p.team)
            if p.attempt == 1 and self._places(other):
                r = Restart("free_kick", other, target)
                self._start_placement(other, r, 2, t_ns, core, out)
            else:  # the referee places; the original free kick follows
                self._placement = None
                self.next_command = None
                self._teleport_ball(core, target)
                self._free_kick_start(
                    p.restart if p.attempt == 1 else Restart("free_kick", other, target),
                    t_ns,
                    core,
                    out,
                )

    def _interference(
        self,
        p: _Placement,
        poses: list[Pose],
        ball: tuple[float, float],
        t_ns: int,
        core: SimulatorCore,
    ) -> None:
        other = other_color(p.team)
        limit = PLACEMENT_FREE_MM + ROBOT_RADIUS
        for q in poses:
            if q.color != other:
                continue
            key = (q.color, q.id)
            if _dist_point_segment(q.x, q.y, ball, p.restart.spot) >= limit:
                p.inside_ns.pop(key, None)
                continue
            since = p.inside_ns.setdefault(key, t_ns)
            if since >= 0 and t_ns - since > s_to_ns(GRACE_S):
                # once per stay: again only after the robot has left the zone and come back
                # (a robot parked in it would otherwise stretch the placement for ever)
                p.inside_ns[key] = -1
                p.deadline_ns += s_to_ns(PLACEMENT_EXTRA_S)
                self.deadline_ns = p.deadline_ns
                self._foul(
                    t_ns, "BOT_INTERFERED_PLACEMENT", other, [q], core, counted=not p.interfered
                )
                p.interfered = True

    # -- ball events ---------------------------------------------------------------------

    def _ball_events(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        for ev in core.events():
            if self.phase not in PLAYING:
                continue
            touch = ev.last_touch
            robots = self._robot_positions(core, [touch] if touch else [])
            if ev.kind == "goal" and ev.team is not None:
                self.teams[ev.team].score += 1
                self._event(t_ns, "goal", "GOAL", ev.team, core, robots=robots, at=(ev.x, ev.y))
                self._stop_for(
                    Restart("kickoff", other_color(ev.team), (0.0, 0.0)), t_ns, core, out
                )
                return
            if touch is None:
                restart = Restart("force_start", None, self._touch_line_spot(ev.x, ev.y))
                name = "BALL_LEFT_FIELD"
            elif ev.line == "touch_line":
                team = other_color(touch[0])
                restart = self._free_kick(team, self._touch_line_spot(ev.x, ev.y))
                name = "BALL_LEFT_FIELD_TOUCH_LINE"
            else:
                defender = self._defender_of(ev.side)
                sign_y = 1.0 if ev.y >= 0.0 else -1.0
                if touch[0] == defender:  # corner kick for the attackers
                    attacker = other_color(defender)
                    sx = 1.0 if ev.side == "positive" else -1.0
                    spot = (
                        sx * (self.field.half_length - LINE_MARGIN),
                        sign_y * (self.field.half_width - LINE_MARGIN),
                    )
                    restart = self._free_kick(attacker, spot)
                else:
                    restart = self._free_kick(defender, self._goal_kick_spot(defender, sign_y))
                name = "BALL_LEFT_FIELD_GOAL_LINE"
            if self.phase == PENALTY:
                defender = other_color(self._kicking_team() or "blue")
                self._event(t_ns, "foul", "PENALTY_KICK_FAILED", self._kicking_team(), core)
                restart = self._free_kick(defender, self._goal_kick_spot(defender, 1.0))
            self._event(
                t_ns,
                "out",
                name,
                restart.team,
                core,
                robots=robots,
                at=(ev.x, ev.y),
                detail=(("spot", [round(v, 1) for v in restart.spot]),),
            )
            self._stop_for(restart, t_ns, core, out)
            return

    def _free_kick(self, team: TeamColor, spot: tuple[float, float]) -> Restart:
        return Restart("free_kick", team, spot)

    def _defender_of(self, side: Side) -> TeamColor:
        return "blue" if self.side["blue"] == side else "yellow"

    def _goal_sign(self, color: TeamColor) -> float:
        return 1.0 if self.side[color] == "positive" else -1.0

    def _touch_line_spot(self, x: float, y: float) -> tuple[float, float]:
        f = self.field
        lim = f.half_length - LINE_MARGIN
        return (max(-lim, min(lim, x)), math.copysign(f.half_width - LINE_MARGIN, y))

    def _goal_kick_spot(self, defender: TeamColor, sign_y: float) -> tuple[float, float]:
        f = self.field
        sx = self._goal_sign(defender)
        return (sx * (f.half_length - DEFENSE_MARGIN), sign_y * (f.half_width - LINE_MARGIN))

    def _free_kick_spot(self, x: float, y: float) -> tuple[float, float]:
        """The nearest point at least 200 mm from the field lines and 1000 mm from both defense
        areas (RULES.md §5)."""
        f = self.field
        x = max(-f.half_length + LINE_MARGIN, min(f.half_length - LINE_MARGIN, x))
        y = max(-f.half_width + LINE_MARGIN, min(f.half_width - LINE_MARGIN, y))
        lo_x, hi_x = -f.half_length + LINE_MARGIN, f.half_length - LINE_MARGIN
        lo_y, hi_y = -f.half_width + LINE_MARGIN, f.half_width - LINE_MARGIN
        for c in ("blue", "yellow"):
            area = self._defense_area(c)
            g = Rect(
                area.x_min - DEFENSE_MARGIN,
                area.x_max + DEFENSE_MARGIN,
                area.y_min - DEFENSE_MARGIN,
                area.y_max + DEFENSE_MARGIN,
            )
            if not g.contains(x, y):
                continue
            inner_x = g.x_max if self._goal_sign(c) < 0 else g.x_min
            options = [(inner_x, y), (x, g.y_max), (x, g.y_min)]
            valid = [(px, py) for px, py in options if lo_x <= px <= hi_x and lo_y <= py <= hi_y]
            x, y = min(valid or options[:1], key=lambda q: math.hypot(q[0] - x, q[1] - y))
        return (x, y)

    def _penalty_spot(self, kicker: TeamColor) -> tuple[float, float]:
        # The mark is 2/3 of the field length from the attacked goal (8000 of 12000 mm).
        attacked = -self._goal_sign(kicker)
        return (attacked * (self.field.half_length - self.field.length * 2.0 / 3.0), 0.0)

    def _defense_area(self, color: TeamColor) -> Rect:
        f = self.field
        h = f.penalty_width / 2.0
        if self.side[color] == "negative":
            return Rect(-f.half_length, -f.half_length + f.penalty_depth, -h, h)
        return Rect(f.half_length - f.penalty_depth, f.half_length, -h, h)

    @staticmethod
    def _distance_to_rect(x: float, y: float, r: Rect) -> float:
        dx = max(r.x_min - x, 0.0, x - r.x_max)
        dy = max(r.y_min - y, 0.0, y - r.y_max)
        return math.hypot(dx, dy)

    # -- touches -------------------------------------------------------------------------

    def _touches(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        ball = core.world.ball
        if ball.last_touch_slot < 0 or ball.last_touch_ns == self._touch_ns:
            if ball.last_touch_slot < 0:
                self._touch = None
            return
        self._touch_ns = ball.last_touch_ns
        robot = robot_of(ball.last_touch_slot)
        previous = self._touch
        self._touch = robot
        if self.phase not in PLAYING:
            return
        pose = core.pose(*robot)
        if pose is None:
            return
        state = core.ball_state()
        if state is not None:
            speed = math.sqrt(state.vx**2 + state.vy**2 + state.vz**2)
            if speed > MAX_KICK_SPEED and self._may_raise(
                "BOT_KICKED_BALL_TOO_FAST", robot[0], t_ns
            ):
                self._foul(
                    t_ns,
                    "BOT_KICKED_BALL_TOO_FAST",
                    robot[0],
                    [pose],
                    core,
                    detail=(("speed", round(speed, 3)),),
                )
        color, rid = robot
        keeper = self.teams[color].goalkeeper
        own = self._defense_area(color)
        inside = (
            own.x_min + ROBOT_RADIUS <= pose.x <= own.x_max - ROBOT_RADIUS
            and own.y_min + ROBOT_RADIUS <= pose.y <= own.y_max - ROBOT_RADIUS
        )
        if rid != keeper and inside:
            self._foul(t_ns, "DEFENDER_IN_DEFENSE_AREA", color, [pose], core)
            kicker = other_color(color)
            self._stop_for(Restart("penalty", kicker, self._penalty_spot(kicker)), t_ns, core, out)
            return
        theirs = self._defense_area(other_color(color))
        name = "ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA"
        if self._distance_to_rect(pose.x, pose.y, theirs) < ROBOT_RADIUS and self._may_raise(
            name, color, t_ns
        ):
            self._foul(t_ns, name, color, [pose], core)
        self._double_touch(robot, previous, pose, t_ns, core, out)

    def _double_touch(
        self,
        robot: tuple[TeamColor, int],
        previous: tuple[TeamColor, int] | None,
        pose: Pose,
        t_ns: int,
        core: SimulatorCore,
        out: list[bytes],
    ) -> None:
        if self.phase not in (KICKOFF, FREE_KICK, PENALTY, RUNNING):
            return
        if self._kicker is None:
            taker = self._kicking_team()
            fresh = self._kick_spot is None and self.phase_ns <= self._touch_ns
            if self.phase != RUNNING and fresh and taker == robot[0]:
                self._kicker = robot
                ball = core.ball_state()
                self._kick_spot = (ball.x, ball.y) if ball is not None else None
            return
        if robot != self._kicker:
            self._kicker = None  # another robot touched it: the kicker is free again
            self._kick_spot = None
            return
        ball = core.ball_state()
        spot = self._kick_spot
        if ball is None or spot is None:
            return
        if math.hypot(ball.x - spot[0], ball.y - spot[1]) > BALL_MOVED_MM:
            self._foul(t_ns, "ATTACKER_DOUBLE_TOUCHED_BALL", robot[0], [pose], core, counted=False)
            other = other_color(robot[0])
            self._stop_for(
                self._free_kick(other, self._free_kick_spot(ball.x, ball.y)), t_ns, core, out
            )

    # -- robots --------------------------------------------------------------------------

    def _crashes(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        contacts = core.contacts
        new = contacts[self._contacts_seen :]
        self._contacts_seen = len(contacts)
        for c in new:
            if c.a[0] == c.b[0] or c.speed <= CRASH_SPEED:
                continue
            pa, pb = core.pose(*c.a), core.pose(*c.b)
            if pa is None or pb is None:
                continue
            detail = (
                ("speed", round(c.speed, 3)),
                ("speed_a", round(c.speed_a, 3)),
                ("speed_b", round(c.speed_b, 3)),
            )
            if abs(c.speed_a - c.speed_b) < CRASH_DRAWN:
                for p in (pa, pb):
                    self._foul(t_ns, "BOT_CRASH_DRAWN", p.color, [pa, pb], core, detail=detail)
                victim: TeamColor | None = None
            else:
                guilty, other = (pa, pb) if c.speed_a > c.speed_b else (pb, pa)
                self._foul(
                    t_ns, "BOT_CRASH_UNIQUE", guilty.color, [guilty, other], core, detail=detail
                )
                victim = other.color
            if self.s.crash_stops and self.phase in PLAYING:
                ball = core.ball_state()
                spot = (0.0, 0.0) if ball is None else self._free_kick_spot(ball.x, ball.y)
                if victim is None:
                    self._stop_for(Restart("force_start", None, spot), t_ns, core, out)
                else:
                    self._stop_for(self._free_kick(victim, spot), t_ns, core, out)
                return

    def _robot_checks(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        ball = core.ball_state()
        if ball is None:
            return
        phase = self.phase
        stop = self.command == "STOP" and phase == STOPPED
        kick_point = phase in (KICKOFF, FREE_KICK) and not self._in_play
        if not (stop or kick_point):
            return
        poses = core.poses()
        near = STOP_DISTANCE + ROBOT_RADIUS
        if stop:
            if t_ns - self.phase_ns <= s_to_ns(GRACE_S):
                return
            for p in poses:
                if math.hypot(p.vx, p.vy) > STOP_SPEED:
                    key = ("fast", p.color, p.id)
                    if key not in self._stop_flagged:
                        self._stop_flagged.add(key)
                        self._foul(
                            t_ns,
                            "BOT_TOO_FAST_IN_STOP",
                            p.color,
                            [p],
                            core,
                            detail=(("speed", round(math.hypot(p.vx, p.vy), 3)),),
                        )
                if math.hypot(p.x - ball.x, p.y - ball.y) < near:
                    key = ("close", p.color, p.id)
                    if key not in self._stop_flagged:
                        self._stop_flagged.add(key)
                        self._foul(t_ns, "BOT_TOO_CLOSE_IN_STOP", p.color, [p], core, counted=False)
            return
        taker = self._kicking_team()
        if taker is None:
            return
        defender = other_color(taker)
        for p in poses:
            if p.color != defender or math.hypot(p.x - ball.x, p.y - ball.y) >= near:
                continue
            if self._may_raise("DEFENDER_TOO_CLOSE_TO_KICK_POINT", defender, t_ns):
                self._foul(t_ns, "DEFENDER_TOO_CLOSE_TO_KICK_POINT", defender, [p], core)
                if self.deadline_ns is not None:  # the kicker's timer restarts
                    length = self.s.force_start_s if phase == KICKOFF else self.s.free_kick_s
                    self.deadline_ns = t_ns + s_to_ns(length)
            break

    def _stall_checks(self, t_ns: int, core: SimulatorCore, out: list[bytes]) -> None:
        """KEEPER_HELD_BALL, then NO_PROGRESS_IN_GAME: only while the game runs (the ball in
        play, neither team restarting); the timers start again with every running phase."""
        ball = core.ball_state() if self.phase == RUNNING else None
        if ball is None:
            self._stall = None
            self._held = None
            return
        if self._held is not None and self._held[1] < self.phase_ns:
            self._held = None
        if self._stall is not None and self._stall[0] < self.phase_ns:
            self._stall = None
        at = (ball.x, ball.y)
        colors: tuple[TeamColor, ...] = ("blue", "yellow")
        area = next((c for c in colors if self._defense_area(c).contains(*at)), None)
        if area is None:
            self._held = None
        elif self._held is None or self._held[0] != area:
            self._held = (area, t_ns)
        elif t_ns - self._held[1] > s_to_ns(self.s.keeper_held_s):
            held_s = round((t_ns - self._held[1]) * 1e-9, 3)
            self._held = self._stall = None
            keeper = core.pose(area, self.teams[area].goalkeeper)
            self._foul(
                t_ns,
                "KEEPER_HELD_BALL",
                area,
                [] if keeper is None else [keeper],
                core,
                at=at,
                detail=(("duration_s", held_s),),
            )
            spot = self._free_kick_spot(*at)
            self._stop_for(self._free_kick(other_color(area), spot), t_ns, core, out)
            return
        stall = self._stall
        if stall is None or math.hypot(at[0] - stall[1], at[1] - stall[2]) > STALL_RADIUS_MM:
            self._stall = (t_ns, at[0], at[1])
        elif t_ns - stall[0] > s_to_ns(self.s.no_progress_s):
            spot = self._free_kick_spot(*at)  # the ball itself where it is a legal restart point
            self._stall = self._held = None
            detail = (
                ("duration_s", round((t_ns - stall[0]) * 1e-9, 3)),
                ("spot", [round(v, 1) for v in spot]),
            )
            self._event(t_ns, "stoppage", "NO_PROGRESS_IN_GAME", None, core, at=at, detail=detail)
            self._stop_for(Restart("force_start", None, spot), t_ns, core, out)

    def _may_raise(self, name: str, color: TeamColor, t_ns: int) -> bool:
        """The same foul of one team is not raised again within 2 s."""
        last = self._raised_ns.get((name, color))
        if last is not None and t_ns - last < s_to_ns(GRACE_S):
            return False
        self._raised_ns[(name, color)] = t_ns
        return True

    # -- fouls and cards -----------------------------------------------------------------

    def _foul(
        self,
        t_ns: int,
        name: str,
        color: TeamColor,
        robots: list[Pose],
        core: SimulatorCore,
        *,
        counted: bool | None = None,
        detail: tuple[tuple[str, Any], ...] = (),
        at: tuple[float, float] | None = None,
    ) -> None:
        counts = name in COUNTED if counted is None else counted
        team = self.teams[color]
        team.by_type[name] += 1
        if at is None:
            at = (robots[0].x, robots[0].y) if robots else (0.0, 0.0)
        positions = tuple((p.color, p.id, p.x, p.y) for p in robots)
        self._event(
            t_ns, "foul", name, color, core, robots=positions, at=at, counted=counts, detail=detail
        )
        if not counts:
            return
        team.fouls += 1
        if team.fouls % 3 == 0:
            self._card(t_ns, color, core)

    def _card(self, t_ns: int, color: TeamColor, core: SimulatorCore) -> None:
        team = self.teams[color]
        if len(team.card_left_s) >= CARDS_FOR_RED:
            team.red_cards += 1
            self._event(
                t_ns, "card", "RED_CARD", color, core, detail=(("reason", "MULTIPLE_CARDS"),)
            )
            return
        team.yellow_cards += 1
        team.card_left_s.append(self.s.yellow_card_s)
        self._event(
            t_ns, "card", "YELLOW_CARD", color, core, detail=(("reason", "MULTIPLE_FOULS"),)
        )

    def _event(
        self,
        t_ns: int,
        kind: str,
        name: str,
        team: TeamColor | None,
        core: SimulatorCore,
        *,
        robots: tuple[tuple[TeamColor, int, float, float], ...] = (),
        at: tuple[float, float] | None = None,
        counted: bool = False,
        detail: tuple[tuple[str, Any], ...] = (),
    ) -> None:
        if at is None:
            ball = core.ball_state()
            at = (0.0, 0.0) if ball is None else (ball.x, ball.y)
        ev = MatchEvent(t_ns, kind, name, team, at[0], at[1], robots, counted, detail)
        self.events.append(ev)
        who = f" {team}" if team else ""
        ids = "".join(f" {c} {i}" for c, i, _, _ in robots)
        self._status = f"{name}{who}{ids}"

    @staticmethod
    def _robot_positions(
        core: SimulatorCore, robots: list[tuple[TeamColor, int]]
    ) -> tuple[tuple[TeamColor, int, float, float], ...]:
        out = []
        for color, rid in robots:
            p = core.pose(color, rid)
            if p is not None:
                out.append((color, rid, p.x, p.y))
        return tuple(out)

    # -- the ball ------------------------------------------------------------------------

    def _teleport_ball(self, core: SimulatorCore, spot: tuple[float, float]) -> None:
        ball = BallTeleport(x=spot[0], y=spot[1], vx=0.0, vy=0.0, z=0.0, vz=0.0)
        core.handle_simulator_command(encode_simulator_command(SimulatorControl(ball, (), None)))
        self._touch = None

    # -- a summary -----------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """Score, fouls by type and team, cards, placements (plain data)."""
        out: dict[str, Any] = {
            "stage": self.stage,
            "command": self.command,
            "packets": self.packets,
        }
        for color, team in self.teams.items():
            times = team.placement_times_s
            out[color] = {
                "score": team.score,
                "fouls": dict(sorted(team.by_type.items())),
                "foul_counter": team.fouls,
                "yellow_cards": team.yellow_cards,
                "red_cards": team.red_cards,
                "placements": team.placements,
                "placements_ok": team.placements_ok,
                "placement_time_s_mean": round(sum(times) / len(times), 3) if times else None,
                "timeouts_left": team.timeouts,
            }
        return out
