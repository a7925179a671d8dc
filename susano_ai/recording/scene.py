"""A Foxglove ``foxglove.SceneUpdate`` picture of one tick (pure: a tick record in, a message out).

Foxglove is metric, so the scene is in metres (the project's mm / 1000), frame ``field``, z up.
Own robots are blue cylinders, opponents yellow, each with a white heading arrow; the ball is an
orange sphere; the field lines are white line primitives; each own robot's decision adds a green
line robot -> TTP -> target (or robot -> target when it heads straight) and a target marker.
"""

from __future__ import annotations

import math

from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from ..field import FieldGeometry
from ..tick.record import TickRecord
from ..world import RobotState

FRAME_ID = "field"
ROBOT_HEIGHT_M = 0.15
_MM = 0.001

OWN_COLOR = (0.15, 0.35, 1.0, 1.0)
OPPONENT_COLOR = (1.0, 0.85, 0.1, 1.0)
BALL_COLOR = (1.0, 0.45, 0.0, 1.0)
LINE_COLOR = (1.0, 1.0, 1.0, 0.9)
PATH_COLOR = (0.1, 0.9, 0.3, 1.0)
TARGET_COLOR = (0.9, 0.1, 0.9, 0.8)
INTENT_COLOR = (0.9, 0.3, 0.9, 0.8)  # the game layer's line to a skill's target


def _set_color(out: Color, rgba: tuple[float, ...]) -> None:
    out.r, out.g, out.b, out.a = rgba[0], rgba[1], rgba[2], rgba[3]


def _set_pose(out: Pose, x_mm: float, y_mm: float, z_m: float = 0.0, yaw: float = 0.0) -> None:
    p = out.position
    p.x = x_mm * _MM
    p.y = y_mm * _MM
    p.z = z_m
    q = out.orientation
    q.z = math.sin(yaw / 2.0)
    q.w = math.cos(yaw / 2.0)


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _robot_entity(
    out: SceneEntity, r: RobotState, own: bool, radius_mm: float, stamp_ns: int
) -> None:
    out.frame_id = FRAME_ID
    out.id = f"{'own' if own else 'opp'}-{r.id}"
    out.timestamp.FromNanoseconds(stamp_ns)
    if not _finite(r.x, r.y, r.theta):
        return  # an empty entity clears a robot whose state is not finite
    cyl = out.cylinders.add()
    _set_pose(cyl.pose, r.x, r.y, ROBOT_HEIGHT_M / 2.0)
    cyl.size.x = cyl.size.y = 2.0 * radius_mm * _MM
    cyl.size.z = ROBOT_HEIGHT_M
    cyl.bottom_scale = cyl.top_scale = 1.0
    _set_color(cyl.color, OWN_COLOR if own else OPPONENT_COLOR)
    arrow = out.arrows.add()
    _set_pose(arrow.pose, r.x, r.y, ROBOT_HEIGHT_M + 0.01, r.theta)
    arrow.shaft_length = radius_mm * _MM
    arrow.shaft_diameter = 0.02
    arrow.head_length = 0.05
    arrow.head_diameter = 0.05
    _set_color(arrow.color, LINE_COLOR)
    text = out.texts.add()
    _set_pose(text.pose, r.x, r.y, ROBOT_HEIGHT_M + 0.08)
    text.billboard = True
    text.font_size = 14.0
    text.scale_invariant = True
    text.text = str(r.id)
    _set_color(text.color, LINE_COLOR if own else (0.0, 0.0, 0.0, 1.0))


def _line(
    out: LinePrimitive, points: list[tuple[float, float]], kind: int, rgba: tuple[float, ...]
) -> None:
    out.type = kind  # type: ignore[assignment]
    out.thickness = 0.02
    out.pose.orientation.w = 1.0
    for x, y in points:
        pt = out.points.add()
        pt.x = x * _MM
        pt.y = y * _MM
        pt.z = 0.002
    _set_color(out.color, rgba)


def _rect(x0: float, x1: float, y0: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def field_entity(f: FieldGeometry, stamp_ns: int, out: SceneEntity | None = None) -> SceneEntity:
    """The field's markings (touch and goal lines, halfway line, centre circle, defense areas,
    goals) as line primitives, in metres."""
    ent = out if out is not None else SceneEntity()
    ent.frame_id = FRAME_ID
    ent.id = "field"
    ent.timestamp.FromNanoseconds(stamp_ns)
    hl, hw = f.half_length, f.half_width
    loop, strip = LinePrimitive.Type.LINE_LOOP, LinePrimitive.Type.LINE_STRIP
    _line(ent.lines.add(), _rect(-hl, hl, -hw, hw), loop, LINE_COLOR)
    _line(ent.lines.add(), [(0.0, -hw), (0.0, hw)], strip, LINE_COLOR)
    circle = [
        (
            f.center_circle_radius * math.cos(2 * math.pi * i / 48),
            f.center_circle_radius * math.sin(2 * math.pi * i / 48),
        )
        for i in range(48)
    ]
    _line(ent.lines.add(), circle, loop, LINE_COLOR)
    for area in (f.own_penalty_area(), f.opponent_penalty_area()):
        _line(
            ent.lines.add(), _rect(area.x_min, area.x_max, area.y_min, area.y_max), loop, LINE_COLOR
        )
    gw = f.goal_width / 2.0
    for sign in (-1.0, 1.0):
        x_line, x_back = sign * hl, sign * (hl + f.goal_depth)
        goal = [(x_line, -gw), (x_back, -gw), (x_back, gw), (x_line, gw)]
        _line(ent.lines.add(), goal, strip, (0.6, 0.6, 0.6, 1.0))
    return ent


# How long an entity stays unless a newer message replaces it (Foxglove's ``lifetime``).
DEFAULT_LIFETIME_NS = 500_000_000


def build_scene(
    rec: TickRecord,
    include_field: bool = True,
    *,
    stamp_offset_ns: int = 0,
    lifetime_ns: int = DEFAULT_LIFETIME_NS,
) -> SceneUpdate:
    """The scene of one tick: robots, ball, field lines, and each decision's TTP/DPL path.

    Entity timestamps are the tick's time plus ``stamp_offset_ns`` (the recording's offset to
    Unix time, so they match the messages' ``log_time``); every entity but the field carries
    ``lifetime_ns``, so a robot no longer seen disappears instead of lingering."""
    update = _build_scene(rec, include_field, rec.t_ns + stamp_offset_ns)
    for ent in update.entities:
        if ent.id != "field" and lifetime_ns > 0:
            ent.lifetime.FromNanoseconds(lifetime_ns)
    return update


def _build_scene(rec: TickRecord, include_field: bool, stamp: int) -> SceneUpdate:
    update = SceneUpdate()
    world = rec.world
    if world is None:
        return update
    radius = world.field.robot_radius
    if include_field:
        field_entity(world.field, stamp, update.entities.add())
    for r in world.own:
        _robot_entity(update.entities.add(), r, True, radius, stamp)
    for r in world.opponents:
        _robot_entity(update.entities.add(), r, False, radius, stamp)
    ball = update.entities.add()
    ball.frame_id = FRAME_ID
    ball.id = "ball"
    ball.timestamp.FromNanoseconds(stamp)
    b = world.ball
    if b is not None and _finite(b.x, b.y):
        sphere = ball.spheres.add()
        r_ball = world.field.ball_radius
        _set_pose(sphere.pose, b.x, b.y, r_ball * _MM)
        sphere.size.x = sphere.size.y = sphere.size.z = 2.0 * r_ball * _MM
        _set_color(sphere.color, BALL_COLOR)
    paths = update.entities.add()
    paths.frame_id = FRAME_ID
    paths.id = "paths"
    paths.timestamp.FromNanoseconds(stamp)
    strip = LinePrimitive.Type.LINE_STRIP
    for d in rec.decisions:
        robot = world.own_robot(d.robot_id)
        if robot is None or not _finite(robot.x, robot.y, d.target_x, d.target_y):
            continue
        pts = [(robot.x, robot.y)]
        if _finite(d.ttp_x, d.ttp_y):
            pts.append((d.ttp_x, d.ttp_y))
            marker = paths.spheres.add()
            _set_pose(marker.pose, d.ttp_x, d.ttp_y, 0.02)
            marker.size.x = marker.size.y = marker.size.z = 0.04
            _set_color(marker.color, PATH_COLOR)
        pts.append((d.target_x, d.target_y))
        _line(paths.lines.add(), pts, strip, PATH_COLOR)
        tgt = paths.cylinders.add()
        _set_pose(tgt.pose, d.target_x, d.target_y, 0.002)
        tgt.size.x = tgt.size.y = 0.06
        tgt.size.z = 0.004
        tgt.bottom_scale = tgt.top_scale = 1.0
        _set_color(tgt.color, TARGET_COLOR)
    for i in rec.intents:  # the game layer: role/skill/phase and a line to the skill's target
        robot = world.own_robot(i.robot_id)
        if robot is None or not _finite(robot.x, robot.y, i.target_x, i.target_y):
            continue
        tag = paths.texts.add()
        _set_pose(tag.pose, robot.x, robot.y - 2.0 * radius, ROBOT_HEIGHT_M)
        tag.billboard = True
        tag.font_size = 12.0
        tag.scale_invariant = True
        tag.text = f"{i.role} {i.skill}:{i.phase}"
        _set_color(tag.color, LINE_COLOR)
        pts = [(robot.x, robot.y), (i.target_x, i.target_y)]
        _line(paths.lines.add(), pts, LinePrimitive.Type.LINE_LIST, INTENT_COLOR)
    status = update.entities.add()
    status.frame_id = FRAME_ID
    status.id = "status"
    status.timestamp.FromNanoseconds(stamp)
    label = status.texts.add()
    label.billboard = True
    label.font_size = 16.0
    label.scale_invariant = True
    _set_pose(label.pose, -world.field.half_length, world.field.half_width + 300.0, 0.1)
    game = f"  {rec.game_state}" if rec.game_state else ""
    label.text = f"tick {rec.tick}  {rec.safety}  {rec.referee_command}{game}"
    _set_color(label.color, LINE_COLOR)
    return update
