"""The field drawn on a matplotlib axes, shared by ``susano-ai bench planner --plot`` (the light
style of the paper's Figs. 12 and 13) and ``susano-ai plot`` (a green pitch with white lines).

Only the field: outer area, touch and goal lines, halfway line, centre circle, penalty areas and
goals, in that order. Axis limits and aspect are the caller's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from matplotlib.patches import Circle, Rectangle

from .field import FieldGeometry, Rect


@dataclass(frozen=True, slots=True)
class Stroke:
    """One kind of line: colour, width (points) and zorder (None: matplotlib's default, 1 for
    a patch, 2 for a plotted line)."""

    color: str
    width: float
    zorder: float | None = None


@dataclass(frozen=True, slots=True)
class FieldStyle:
    """How ``draw_field`` draws the field."""

    ground: str  # the colour under the field
    ground_patch: bool  # paint the outer area with it (zorder 0); else the whole axes
    outer: Stroke | None  # outline of the outer area (None: none)
    lines: Stroke  # touch and goal lines
    centre: Stroke  # halfway line and centre circle
    areas: Stroke  # penalty areas' outline
    area_fill: str | None  # penalty areas' fill (None: not filled)
    own_area_label: str | None  # legend entry of the own penalty area (None: none)
    goals: Stroke


PAPER_STYLE = FieldStyle(
    ground="#e8f3e8",
    ground_patch=False,
    outer=Stroke("#bbbbbb", 0.8),
    lines=Stroke("black", 1.2),
    centre=Stroke("black", 0.8),
    areas=Stroke("purple", 1.0),
    area_fill="#d9c9f0",
    own_area_label="own area",
    goals=Stroke("dimgrey", 1.5),
)

PITCH_STYLE = FieldStyle(
    ground="#2e7d32",
    ground_patch=True,
    outer=None,
    lines=Stroke("white", 1.2, 1),
    centre=Stroke("white", 1.2, 1),
    areas=Stroke("white", 1.2, 1),
    area_fill=None,
    own_area_label=None,
    goals=Stroke("#dddddd", 2.0, 1),
)


def draw_field(ax: Any, f: FieldGeometry, style: FieldStyle) -> None:
    """Draw the field ``f`` on ``ax`` (mm, the project's frame: own goal at negative x)."""
    outer = f.outer_area()
    play = f.playing_area()
    if style.ground_patch:
        ax.add_patch(_box(outer, facecolor=style.ground, edgecolor=style.ground, zorder=0))
    else:
        ax.set_facecolor(style.ground)
    if style.outer is not None:
        ax.add_patch(_box(outer, fill=False, **_edge(style.outer)))
    ax.add_patch(_box(play, fill=False, **_edge(style.lines)))
    ax.plot([0.0, 0.0], [play.y_min, play.y_max], **_line(style.centre))
    ax.add_patch(Circle((0.0, 0.0), f.center_circle_radius, fill=False, **_edge(style.centre)))
    area = _edge(style.areas)
    if style.area_fill is not None:
        area["facecolor"] = style.area_fill
    else:
        area["fill"] = False
    label = {} if style.own_area_label is None else {"label": style.own_area_label}
    ax.add_patch(_box(f.own_penalty_area(), **area, **label))
    ax.add_patch(_box(f.opponent_penalty_area(), **area))
    gh = f.goal_width / 2.0
    for x, sgn in ((play.x_min, -1.0), (play.x_max, 1.0)):
        back = x + sgn * f.goal_depth
        ax.plot([x, back, back, x], [-gh, -gh, gh, gh], **_line(style.goals))


def _box(r: Rect, **kwargs: Any) -> Rectangle:
    return Rectangle((r.x_min, r.y_min), r.x_max - r.x_min, r.y_max - r.y_min, **kwargs)


def _edge(s: Stroke) -> dict[str, Any]:
    """A patch's edge in stroke ``s``."""
    kw: dict[str, Any] = {"edgecolor": s.color, "linewidth": s.width}
    if s.zorder is not None:
        kw["zorder"] = s.zorder
    return kw


def _line(s: Stroke) -> dict[str, Any]:
    """A plotted line in stroke ``s``."""
    kw: dict[str, Any] = {"color": s.color, "linewidth": s.width}
    if s.zorder is not None:
        kw["zorder"] = s.zorder
    return kw


def draw_clearance(
    ax: Any,
    x: float,
    y: float,
    r_cr: float,
    e_cr: float,
    *,
    body_radius: float | None = None,
    color: str = "goldenrod",
    label: str | None = None,
) -> list[Circle]:
    """An obstacle's R_CR circle (solid) and E_CR circle (dashed) at (x, y) mm, the paper's
    collision and escape radii, and its body (filled) when ``body_radius`` is given; returns the
    patches added (R_CR first)."""
    patches = [
        Circle((x, y), r_cr, fill=False, color=color, lw=1.2, zorder=4, label=label),
        Circle((x, y), e_cr, fill=False, color=color, lw=0.8, ls="--", zorder=4),
    ]
    if body_radius is not None:
        patches.append(Circle((x, y), body_radius, color=color, alpha=0.6, zorder=4))
    for p in patches:
        ax.add_patch(p)
    return patches
