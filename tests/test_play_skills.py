"""The game layer's skills in the pure simulator core with the real tick core, in stepped time
(docs/play.md): a rolling ball is received, a ball behind the robot is fetched from behind
without touching it first, the keeper blocks a straight shot."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from susano_ai.config import Config, load_config
from susano_ai.datagram import Datagram
from susano_ai.referee import encode_referee
from susano_ai.sim.core import SimulatorCore
from susano_ai.sim.setup import OpponentStart, RobotStart, SimSetup
from susano_ai.tick.core import TickCore, TickInputs, TickOutput
from susano_ai.units import ms_to_ns, s_to_ns


def config(*overrides: str) -> Config:
    return load_config(["sim"], ["goals.source=play", *overrides])


class Loop:
    """The simulator and the tick core back to back on one stepped clock."""

    def __init__(self, setup: SimSetup, *overrides: str) -> None:
        self.cfg = config(*overrides)
        self.sim = SimulatorCore(self.cfg, setup)
        self.tick = TickCore(self.cfg)
        self.period = ms_to_ns(self.cfg.tick.period_ms)
        self.t = 0
        self.k = 0
        self.outputs: list[TickOutput] = []

    def run(
        self,
        seconds: float,
        each: Callable[[Loop], bool] | None = None,
        referee: Callable[[Loop], bytes] | None = None,
    ) -> bool:
        """Tick for ``seconds`` (``referee``: a referee packet every tick); stop early (True)
        when ``each`` says so."""
        end = self.t + s_to_ns(seconds)
        while self.t < end:
            self.sim.run_until(self.t)
            packets = self.sim.due_packets(self.t)
            ref = [Datagram(self.t, referee(self), "")] if referee is not None else []
            inputs = TickInputs(vision=[Datagram(self.t, p, "") for p in packets], referee=ref)
            out = self.tick.step(self.k, self.t, inputs)
            self.outputs.append(out)
            for frame in out.frames:
                self.sim.receive_radio(frame)
            self.t += self.period
            self.k += 1
            if each is not None and each(self):
                return True
        return False

    def robot(self, rid: int) -> tuple[float, float, float]:
        pose = self.sim.pose("blue", rid)
        assert pose is not None
        return pose.x, pose.y, pose.theta


def test_a_ball_rolling_across_is_received() -> None:
    loop = Loop(SimSetup(own=(RobotStart(1, 0.0, 0.0, -math.pi / 2),), ball=None))
    loop.run(4.0)  # no ball: the robot takes its formation spot
    rx, ry, _ = loop.robot(1)
    # a ball rolling across, 2.5 m/s, passing 250 mm beside the robot
    loop.sim.world.place_ball(rx + 400.0, ry - 2500.0, -0.15, 2.5, roll=True)

    def held(lp: Loop) -> bool:
        b = lp.sim.ball_state()
        return b is not None and b.holder == ("blue", 1)

    assert loop.run(3.0, held), "the robot never got the rolling ball on its dribbler"
    intent = loop.outputs[-1].intents[0]
    assert intent.robot_id == 1 and intent.role == "attacker"


def test_a_ball_behind_the_robot_is_fetched_from_behind_without_touching_it_first() -> None:
    # the robot faces the opponent goal with the ball 400 mm behind it
    loop = Loop(SimSetup(own=(RobotStart(1, -1000.0, 0.0, 0.0),), ball=(-1400.0, 0.0)))
    first_touch: list[tuple[float, float, float]] = []

    def touched(lp: Loop) -> bool:
        if lp.sim.last_touch() == ("blue", 1):
            first_touch.append(lp.robot(1))
            return True
        return False

    assert loop.run(8.0, touched), "the robot never touched the ball"
    x, _, theta = first_touch[0]
    b = loop.sim.ball_state()
    assert b is not None
    # it touched the ball from behind (the side away from the goal it kicks at), facing it
    assert x < b.x - 50.0 and abs(math.remainder(theta, math.tau)) < 0.4
    phases = {i.phase for o in loop.outputs for i in o.intents}
    assert "around" in phases and "push" in phases


def test_the_keeper_blocks_a_straight_shot_at_5_m_s_from_4_m() -> None:
    cfg = config()
    gx = -cfg.geometry.half_length
    loop = Loop(SimSetup(own=(RobotStart(0, gx + 300.0, 0.0, 0.0),), ball=(gx + 4000.0, 0.0)))
    loop.run(1.5)  # the keeper takes its place on the arc
    # a shot from 4 m at a point 500 mm off the goal centre
    bx, by = gx + 4000.0, -300.0
    dx, dy = gx - bx, 500.0 - by
    d = math.hypot(dx, dy)
    loop.sim.world.place_ball(bx, by, 5.0 * dx / d, 5.0 * dy / d)
    loop.sim.events()
    loop.run(2.0)
    assert not [e for e in loop.sim.events() if e.kind == "goal"]
    assert loop.sim.last_touch() == ("blue", 0)
    phases = {i.phase for o in loop.outputs for i in o.intents if i.robot_id == 0}
    assert "block" in phases


def test_the_keeper_clears_the_ball_by_a_way_no_robot_stands_on() -> None:
    # traced (bench match): the ball at rest in our defense area, cleared at 4 m/s straight
    # away from the goal centre into our own robot, which an opponent had pushed into the
    # area: a penalty. A robot stands 900 mm out on that straight way here: the clearance
    # goes by another way and touches no one.
    cfg = config()
    gx = -cfg.geometry.half_length
    ball = (gx + 700.0, 893.0)
    ux, uy = (
        (ball[0] - gx) / math.hypot(ball[0] - gx, ball[1]),
        ball[1] / math.hypot(ball[0] - gx, ball[1]),
    )
    stand = (ball[0] + ux * 900.0, ball[1] + uy * 900.0)
    loop = Loop(
        SimSetup(
            own=(RobotStart(0, gx + 300.0, 300.0, 0.0),),
            opponents=(OpponentStart(0, *stand, math.pi),),
            ball=ball,
        )
    )

    def cleared(lp: Loop) -> bool:
        b = lp.sim.ball_state()
        assert b is not None
        return lp.sim.last_touch() == ("blue", 0) and math.hypot(b.vx, b.vy) > 2.0

    assert loop.run(5.0, cleared), "the keeper did not clear the ball within 5 s"
    loop.run(1.0)
    assert loop.sim.last_touch() == ("blue", 0)  # the ball touched no one after the keeper
    b = loop.sim.ball_state()
    assert b is not None and not cfg.geometry.own_penalty_area().contains(b.x, b.y)
    phases = {i.phase for o in loop.outputs for i in o.intents if i.robot_id == 0}
    assert any(p.startswith("clear_") for p in phases)


def test_the_game_layer_is_deterministic_and_records_every_robot() -> None:
    wall = tuple(OpponentStart(i, 4200.0, -800.0 + 400.0 * i, math.pi) for i in range(3))
    own = tuple(RobotStart(i, -3000.0 + 400.0 * i, 1000.0 - 300.0 * i, 0.0) for i in range(5))

    def run() -> list[tuple[object, ...]]:
        loop = Loop(SimSetup(own=own, opponents=wall, ball=(-300.0, 200.0)))
        loop.run(2.0)
        return [(o.commands, o.intents) for o in loop.outputs]

    first = run()
    assert first == run()
    intents = first[-1][1]
    assert isinstance(intents, tuple)
    roles = sorted(i.role for i in intents)
    assert roles == ["attacker", "defender", "defender", "keeper", "supporter"]


def test_kick_and_chip_speeds_follow_the_ball_model() -> None:
    from susano_ai.tick.play.geometry import chip_height_mm, chip_speed, kick_speed_for

    # a pass over 3 m arriving at 1.5 m/s needs more than 1.5 m/s, and farther needs more
    near = kick_speed_for(3000.0, 1.5, 0.35, 6.0)
    far = kick_speed_for(5000.0, 1.5, 0.35, 6.0)
    assert 1.5 < near < far <= 6.0
    # a chip over a robot 1 m ahead clears it over its whole width
    angle = math.radians(45.0)
    v = chip_speed(1000.0, 4000.0, angle, 180.0, 6.0, 90.0)
    assert v is not None
    assert chip_height_mm(910.0, v, angle) > 180.0 and chip_height_mm(1090.0, v, angle) > 180.0


def placement_referee(target: tuple[float, float]) -> Callable[[Loop], bytes]:
    """BALL_PLACEMENT_BLUE to ``target``, a packet every tick."""

    def referee(lp: Loop) -> bytes:
        return encode_referee(
            "BALL_PLACEMENT_BLUE",
            command_counter=1,
            packet_timestamp_us=lp.t // 1000,
            command_timestamp_us=0,
            designated_position=target,
        )

    return referee


@pytest.mark.parametrize(
    ("start", "ball", "target", "opponents"),
    [
        ((-1500.0, 0.0), (0.0, 500.0), (1500.0, -1000.0), ()),
        # inside the opponent's defense area: the rules let the placer in (it stopped at the
        # area's edge, 430 mm from the ball, until the placement failed)
        ((2000.0, 1000.0), (4400.0, 700.0), (3200.0, 700.0), ()),
        # a long carry (3.2 m, from a bench match): carried at full speed the ball left the
        # dribbler as the robot slowed, rolled on and the placement failed
        ((-2100.0, -3560.0), (-1620.0, -4190.0), (1530.0, -3540.0), ()),
        # before their goal, 224 mm from the line, their keeper on the line beside it (bench
        # matches, twice): the point behind the ball lay in the goal, and the placer went
        # round and back for 30 s; it now fetches it from the field's side and pulls it back
        ((5850.0, 195.0), (5776.0, 3.0), (3200.0, 0.0), ((5960.0, 253.0),)),
    ],
)
def test_our_ball_placement_brings_the_ball_within_150_mm_and_leaves_it(
    start: tuple[float, float],
    ball: tuple[float, float],
    target: tuple[float, float],
    opponents: tuple[tuple[float, float], ...],
) -> None:
    loop = Loop(
        SimSetup(
            own=(RobotStart(1, *start, 0.0),),
            opponents=tuple(OpponentStart(i, *xy) for i, xy in enumerate(opponents)),
            ball=ball,
        ),
        "referee.enabled=true",
    )
    # target: the designated position (vision frame = ours here)
    referee = placement_referee(target)

    done: list[float] = []

    def placed(lp: Loop) -> bool:
        b = lp.sim.ball_state()
        x, y, _ = lp.robot(1)
        assert b is not None
        ok = math.hypot(b.x - target[0], b.y - target[1]) < 150.0 and math.hypot(b.vx, b.vy) < 0.05
        if ok and math.hypot(x - b.x, y - b.y) > 500.0 + 90.0:
            done.append(lp.t * 1e-9)
            return True
        return False

    carried: list[float] = []

    def placed_slowly(lp: Loop) -> bool:
        b = lp.sim.ball_state()
        assert b is not None
        if lp.outputs and any(i.phase == "carry" for i in lp.outputs[-1].intents):
            carried.append(math.hypot(b.vx, b.vy))
        return placed(lp)

    assert loop.run(15.0, placed_slowly, referee=referee), "the ball was not placed within 15 s"
    phases = [i.phase for o in loop.outputs for i in o.intents if i.robot_id == 1]
    assert "carry" in phases and "release" in phases and phases[-1] == "leave"
    # carried under 1.5 m/s (at up to 3 m/s a swerve or a brake lost the ball in matches)
    assert carried and max(carried) < 1.5, max(carried)


@pytest.mark.parametrize("target", [(2500.0, -3500.0), (2216.0, -3500.0)])
def test_a_ball_against_the_wall_outside_the_field_is_pulled_back_and_placed(
    target: tuple[float, float],
) -> None:
    # the ball lies against the boundary wall beyond the touch line: nobody can get behind it.
    # The second target is 31 degrees off the wall's normal: fetched along the way to it, the
    # robot's mouth could not reach the ball inside its box (a bench match's placement failed
    # so); it is fetched straight from the field's side
    cfg = config()
    wall_y = cfg.geometry.half_width + cfg.geometry.boundary_width
    ball_y = -(wall_y - 22.0)
    loop = Loop(
        SimSetup(own=(RobotStart(1, 2000.0, -2500.0, 0.0),), ball=(3000.0, ball_y)),
        "referee.enabled=true",
    )
    referee = placement_referee(target)

    def placed(lp: Loop) -> bool:
        b = lp.sim.ball_state()
        x, y, _ = lp.robot(1)
        assert b is not None
        near = math.hypot(b.x - target[0], b.y - target[1]) < 150.0
        return near and math.hypot(b.vx, b.vy) < 0.05 and math.hypot(x - b.x, y - b.y) > 590.0

    assert loop.run(15.0, placed, referee=referee), "the ball by the wall was not placed in 15 s"
    names = [n for o in loop.outputs for n in o.constraints.get(1, ())]
    assert "placer" in names


def test_with_the_goal_closed_the_attacker_passes_and_a_mate_receives() -> None:
    # opponents shoulder to shoulder across the goal mouth: no open shot, no chip over them
    wall = tuple(OpponentStart(i, 5600.0, -720.0 + 180.0 * i, math.pi) for i in range(9))
    own = (RobotStart(1, 500.0, 0.0, 0.0), RobotStart(2, 2500.0, -2500.0, 0.0))
    loop = Loop(SimSetup(own=own, opponents=wall, ball=(900.0, 0.0)))
    passed: list[int] = []

    def received(lp: Loop) -> bool:
        intents = lp.outputs[-1].intents
        passed.extend(i.robot_id for i in intents if i.skill == "pass" and i.kick > 0.0)
        b = lp.sim.ball_state()
        return bool(passed) and b is not None and b.holder == ("blue", 2)

    assert loop.run(15.0, received), f"no pass received (passes armed by {set(passed)})"
    assert set(passed) == {1}


def _stop_referee(lp: Loop) -> bytes:
    return encode_referee(
        "STOP", command_counter=1, packet_timestamp_us=lp.t // 1000, command_timestamp_us=0
    )


def test_in_stop_a_robot_by_the_ball_steps_out_and_keeps_the_rules_distance() -> None:
    # the robot stands 300 mm from the ball on the far side from its waiting spot (900 mm
    # from the ball toward our goal), and in a corner between the ball and the lines: after
    # the referee's 2 s of grace it is never within 500 mm of the ball (590 between centres)
    cfg = config()
    hl, hw = cfg.geometry.half_length, cfg.geometry.half_width
    cases = [
        ((0.0, 0.0), (300.0, 0.0)),
        ((hl - 500.0, hw - 400.0), (hl - 260.0, hw - 200.0)),
    ]
    for ball, start in cases:
        loop = Loop(
            SimSetup(own=(RobotStart(1, *start, math.pi),), ball=ball),
            "referee.enabled=true",
        )
        loop.run(2.0, referee=_stop_referee)
        closest = _closest_in_stop(loop, 3.0)
        assert closest > 590.0, (ball, start, closest)


@pytest.mark.parametrize("speed", [1.2, 1.6])
def test_in_stop_a_robot_a_rolling_ball_comes_at_gets_out_of_its_way(speed: float) -> None:
    # STOP; the robot waits 900 mm from the ball on its way to our goal, and the ball rolls at
    # it. A robot the ball comes within the rules' distance of leaves the keep-out disc at
    # speed (its goal is set 300 mm past the edge: one on the edge had the planner crawl out
    # at a few cm/s, and the ball caught it): after the referee's 2 s of grace it is never
    # within 500 mm of the ball (590 between centres).
    loop = Loop(
        SimSetup(own=(RobotStart(1, 1100.0, 300.0, 0.0),), ball=(2000.0, 300.0)),
        "referee.enabled=true",
    )
    loop.run(1.5, referee=_stop_referee)  # the robot takes its waiting spot
    loop.sim.world.place_ball(2000.0, 300.0, -speed, 0.0, roll=True)
    loop.run(2.0, referee=_stop_referee)  # the referee's grace
    closest = _closest_in_stop(loop, 2.0)
    assert closest > 590.0, closest


@pytest.mark.parametrize("crowd", ["pinned", "ring"])
def test_in_stop_a_robot_in_among_opponents_at_the_ball_still_gets_out(crowd: str) -> None:
    # STOP with robot 1 at the ball and opponents standing round it: three close behind it on
    # its straight way out ("pinned"), or a ring of 15 at 780 mm from the ball, the gaps
    # between them narrower than a robot's way round by the planner's circles ("ring"). The
    # planner found both sides closed there and waited inside the disc; the robot now drives
    # the straight way out that passes clear (tick/escape.py): after the 2 s of grace it is
    # never within 500 mm of the ball (590 between centres).
    def ring(r: float, step_deg: int) -> list[tuple[float, float]]:
        return [
            (r * math.cos(math.radians(d)), r * math.sin(math.radians(d)))
            for d in range(0, 360, step_deg)
        ]

    if crowd == "pinned":
        start = (0.0, 300.0)
        stand = [(0.0, 500.0), (200.0, 420.0), (-200.0, 420.0), *ring(800.0, 30)]
    else:
        start = (100.0, 250.0)
        stand = ring(780.0, 24)
    loop = Loop(
        SimSetup(
            own=(RobotStart(1, *start, math.pi / 2),),
            opponents=tuple(OpponentStart(i, x, y) for i, (x, y) in enumerate(stand)),
            ball=(0.0, 0.0),
        ),
        "referee.enabled=true",
    )
    loop.run(2.0, referee=_stop_referee)
    closest = _closest_in_stop(loop, 3.0)
    assert closest > 590.0, closest
    notes = {d.note.split(":")[0] for out in loop.outputs for d in out.decisions}
    assert "escape ball_500" in notes


def _closest_in_stop(loop: Loop, seconds: float) -> float:
    """Robot 1's closest approach to the ball (centre to centre, mm) over ``seconds`` of
    STOP."""
    closest = math.inf

    def watch(lp: Loop) -> bool:
        nonlocal closest
        x, y, _ = lp.robot(1)
        b = lp.sim.ball_state()
        assert b is not None
        closest = min(closest, math.hypot(x - b.x, y - b.y))
        return False

    loop.run(seconds, watch, referee=_stop_referee)
    return closest


@pytest.mark.parametrize(
    "case",
    [
        # a ball shot across the field as STOP came, at 2.4 m/s (and 1.5) toward the robot that
        # was to take the restart: the robot went for its waiting spot by the ball, the ball
        # came on at it, and they met 3 s into STOP. The rules layer now keeps the ball's way
        # ahead clear (``ball_path_500``).
        ((3600.0, 900.0), (-2400.0, 3300.0), (2.24, -0.86)),
        ((3600.0, 900.0), (-2400.0, 3300.0), (1.4, -0.54)),
        # a ball rolling out of our corner at 1.1 m/s past the robot at our defense area: its
        # waiting spot, by the ball where it stopped, lay in the gap between the ball's disc
        # and the area, and the planner, within the rules' margin of the disc, drove straight
        # across the disc to it (the ball's disc was dropped there). The disc now shrinks
        # to just inside the robot's distance instead (tick/core.py, _outside_only).
        ((-5097.0, -2049.0), (-5081.0, -3337.0), (0.776, 0.78)),
    ],
    ids=["shot-2.4", "shot-1.5", "from-the-corner"],
)
def test_in_stop_a_robot_keeps_off_the_way_of_a_rolling_ball_and_out_of_its_disc(
    case: tuple[tuple[float, float], tuple[float, float], tuple[float, float]],
) -> None:
    # traced in bench matches (STOP fouls). After the 2 s of grace the robot is never within
    # 500 mm of the ball (590 between centres).
    start, ball, velocity = case
    loop = Loop(SimSetup(own=(RobotStart(1, *start, 0.0),), ball=ball), "referee.enabled=true")
    loop.run(0.2, referee=_stop_referee)
    loop.sim.world.place_ball(*ball, *velocity, roll=True)
    loop.run(1.8, referee=_stop_referee)  # the referee's grace
    closest = _closest_in_stop(loop, 4.0)
    assert closest > 590.0, closest
