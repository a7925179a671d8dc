"""A Foxglove ``foxglove.SceneUpdate`` picture of one tick (pure: a tick record in, a message out).

Foxglove is metric, so the scene is in metres (the project's mm / 1000), frame ``field``, z up.
Own robots are blue cylinders, opponents yellow, each with a white heading arrow; the ball is an
orange sphere; the field lines are white line primitives; each own robot's decision adds a green
line robot -> TTP -> target (or robot -> target when it heads straight) and a target marker.
"""

from __future__ import annotations

import math

from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive

from ..field import FieldGeometry
from ..world import RobotState
from .records import TickRecord

FRAME_ID = "field"
ROBOT_HEIGHT_M = 0.15
_MM = 0.001

OWN_COLOR = (0.15, 0.35, 1.0, 1.0)
OPPONENT_COLOR = (1.0, 0.85, 0.1, 1.0)
BALL_COLOR = (1.0, 0.45, 0.0, 1.0)
LINE_COLOR = (1.0, 1.0, 1.0, 0.9)
PATH_COLOR = (0.1, 0.9, 0.3, 1.0)
TARGET_COLOR = (0.9, 0.1, 0.9, 0.8)


def _color(rgba: tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _pose(x_mm: float, y_mm: float, z_m: float = 0.0, yaw: float = 0.0) -> Pose:
    pose = Pose()
    pose.position.x = x_mm * _MM
    pose.position.y = y_mm * _MM
    pose.position.z = z_m
    pose.orientation.z = math.sin(yaw / 2.0)
    pose.orientation.w = math.cos(yaw / 2.0)
    return pose


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _robot_entity(r: RobotState, own: bool, radius_mm: float, stamp_ns: int) -> SceneEntity:
    ent = SceneEntity(frame_id=FRAME_ID, id=f"{'own' if own else 'opp'}-{r.id}")
    ent.timestamp.FromNanoseconds(stamp_ns)
    if not _finite(r.x, r.y, r.theta):
        return ent  # an empty entity clears a robot whose state is not finite
    cyl = ent.cylinders.add()
    cyl.pose.CopyFrom(_pose(r.x, r.y, ROBOT_HEIGHT_M / 2.0))
    cyl.size.x = cyl.size.y = 2.0 * radius_mm * _MM
    cyl.size.z = ROBOT_HEIGHT_M
    cyl.bottom_scale = cyl.top_scale = 1.0
    cyl.color.CopyFrom(_color(OWN_COLOR if own else OPPONENT_COLOR))
    arrow = ent.arrows.add()
    arrow.pose.CopyFrom(_pose(r.x, r.y, ROBOT_HEIGHT_M + 0.01, r.theta))
    arrow.shaft_length = radius_mm * _MM
    arrow.shaft_diameter = 0.02
    arrow.head_length = 0.05
    arrow.head_diameter = 0.05
    arrow.color.CopyFrom(_color(LINE_COLOR))
    text = ent.texts.add()
    text.pose.CopyFrom(_pose(r.x, r.y, ROBOT_HEIGHT_M + 0.08))
    text.billboard = True
    text.font_size = 14.0
    text.scale_invariant = True
    text.text = str(r.id)
    text.color.CopyFrom(_color((0.0, 0.0, 0.0, 1.0) if not own else LINE_COLOR))
    return ent


def _line(points: list[tuple[float, float]], kind: int, rgba: tuple[float, ...]) -> LinePrimitive:
    line = LinePrimitive(type=kind, thickness=0.02)  # type: ignore[arg-type]
    line.pose.orientation.w = 1.0
    for x, y in points:
        line.points.append(Point3(x=x * _MM, y=y * _MM, z=0.002))
    line.color.CopyFrom(_color((rgba[0], rgba[1], rgba[2], rgba[3])))
    return line


def _rect(x0: float, x1: float, y0: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def field_entity(f: FieldGeometry, stamp_ns: int) -> SceneEntity:
    """The field's markings (touch and goal lines, halfway line, centre circle, defense areas,
    goals) as line primitives, in metres."""
    ent = SceneEntity(frame_id=FRAME_ID, id="field")
    ent.timestamp.FromNanoseconds(stamp_ns)
    hl, hw = f.half_length, f.half_width
    loop, strip = LinePrimitive.Type.LINE_LOOP, LinePrimitive.Type.LINE_STRIP
    ent.lines.append(_line(_rect(-hl, hl, -hw, hw), loop, LINE_COLOR))
    ent.lines.append(_line([(0.0, -hw), (0.0, hw)], strip, LINE_COLOR))
    circle = [
        (
            f.center_circle_radius * math.cos(2 * math.pi * i / 48),
            f.center_circle_radius * math.sin(2 * math.pi * i / 48),
        )
        for i in range(48)
    ]
    ent.lines.append(_line(circle, loop, LINE_COLOR))
    for area in (f.own_penalty_area(), f.opponent_penalty_area()):
        ent.lines.append(
            _line(_rect(area.x_min, area.x_max, area.y_min, area.y_max), loop, LINE_COLOR)
        )
    gw = f.goal_width / 2.0
    for sign in (-1.0, 1.0):
        x_line, x_back = sign * hl, sign * (hl + f.goal_depth)
        goal = [(x_line, -gw), (x_back, -gw), (x_back, gw), (x_line, gw)]
        ent.lines.append(_line(goal, strip, (0.6, 0.6, 0.6, 1.0)))
    return ent


def build_scene(rec: TickRecord, include_field: bool = True) -> SceneUpdate:
    """The scene of one tick: robots, ball, field lines, and each decision's TTP/DPL path."""
    update = SceneUpdate()
    world = rec.world
    stamp = rec.t_ns
    if world is None:
        return update
    radius = world.field.robot_radius
    if include_field:
        update.entities.append(field_entity(world.field, stamp))
    for r in world.own:
        update.entities.append(_robot_entity(r, True, radius, stamp))
    for r in world.opponents:
        update.entities.append(_robot_entity(r, False, radius, stamp))
    ball = SceneEntity(frame_id=FRAME_ID, id="ball")
    ball.timestamp.FromNanoseconds(stamp)
    b = world.ball
    if b is not None and _finite(b.x, b.y):
        sphere = SpherePrimitive()
        r_ball = world.field.ball_radius
        sphere.pose.CopyFrom(_pose(b.x, b.y, r_ball * _MM))
        sphere.size.x = sphere.size.y = sphere.size.z = 2.0 * r_ball * _MM
        sphere.color.CopyFrom(_color(BALL_COLOR))
        ball.spheres.append(sphere)
    update.entities.append(ball)
    paths = SceneEntity(frame_id=FRAME_ID, id="paths")
    paths.timestamp.FromNanoseconds(stamp)
    strip = LinePrimitive.Type.LINE_STRIP
    for d in rec.decisions:
        robot = world.own_robot(d.robot_id)
        if robot is None or not _finite(robot.x, robot.y, d.target_x, d.target_y):
            continue
        pts = [(robot.x, robot.y)]
        if _finite(d.ttp_x, d.ttp_y):
            pts.append((d.ttp_x, d.ttp_y))
            marker = SpherePrimitive()
            marker.pose.CopyFrom(_pose(d.ttp_x, d.ttp_y, 0.02))
            marker.size.x = marker.size.y = marker.size.z = 0.04
            marker.color.CopyFrom(_color(PATH_COLOR))
            paths.spheres.append(marker)
        pts.append((d.target_x, d.target_y))
        paths.lines.append(_line(pts, strip, PATH_COLOR))
        tgt = CylinderPrimitive()
        tgt.pose.CopyFrom(_pose(d.target_x, d.target_y, 0.002))
        tgt.size.x = tgt.size.y = 0.06
        tgt.size.z = 0.004
        tgt.bottom_scale = tgt.top_scale = 1.0
        tgt.color.CopyFrom(_color(TARGET_COLOR))
        paths.cylinders.append(tgt)
    update.entities.append(paths)
    status = SceneEntity(frame_id=FRAME_ID, id="status")
    status.timestamp.FromNanoseconds(stamp)
    label = TextPrimitive(billboard=True, font_size=16.0, scale_invariant=True)
    label.pose.CopyFrom(_pose(-world.field.half_length, world.field.half_width + 300.0, 0.1))
    label.text = f"tick {rec.tick}  {rec.safety}  {rec.referee_command}"
    label.color.CopyFrom(_color(LINE_COLOR))
    status.texts.append(label)
    update.entities.append(status)
    return update
