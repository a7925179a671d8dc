"""A lower bound on the time a scenario needs: rest-to-rest bang-bang along the shortest path.

The path keeps ``clearance`` (250 mm) from every static obstacle centre and stays out of the
penalty areas the robot may not enter. It is found on a visibility graph: each clearance circle
is replaced by the regular polygon with ``sides`` vertices drawn round it (so every polygon edge
keeps the full clearance; the path is at most 1/cos(pi/sides) - 1 = 0.9 % longer round a circle
with 24 sides), the areas contribute their corners; nodes are start, target and every vertex
that is free; an edge is a free straight segment; Dijkstra gives the length. A circle that holds
the start or the target shrinks to pass 1 mm inside it. The field lines are ignored (a bound may
only be looser, never tighter).

Time for length L with acceleration a and speed limit v: L/v + v/a when L >= v^2/a, else
2 sqrt(L/a) (a triangle profile). The bound ignores turning, so it is loose at sharp corners.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np

from ..field import Rect

Point = tuple[float, float]


def bang_bang_time(length_mm: float, accel: float, max_speed: float) -> float:
    """Rest-to-rest minimum time (s) over ``length_mm`` with ``accel`` (m/s^2), ``max_speed``."""
    length = max(length_mm, 0.0) / 1000.0
    if length == 0.0:
        return 0.0
    if length >= max_speed * max_speed / accel:
        return length / max_speed + max_speed / accel
    return 2.0 * math.sqrt(length / accel)


def shortest_path(
    start: Point,
    target: Point,
    circles: Sequence[Point],
    rects: Sequence[Rect],
    clearance: float = 250.0,
    sides: int = 24,
) -> tuple[float, list[Point]]:
    """The shortest free path from ``start`` to ``target`` (length mm, points); inf if none."""
    radii: list[float] = []
    for c in circles:
        r = clearance
        for p in (start, target):
            d = math.dist(c, p)
            if d < r:
                r = max(d - 1.0, 0.0)
        radii.append(r)
    free_rects = [r for r in rects if not _inside_rect(start, r) and not _inside_rect(target, r)]
    nodes: list[Point] = [start, target]
    grow = 1.0 / math.cos(math.pi / sides) + 1e-6
    for (cx, cy), r in zip(circles, radii, strict=True):
        if r <= 0.0:
            continue
        for k in range(sides):
            a = 2.0 * math.pi * (k + 0.5) / sides
            nodes.append((cx + r * grow * math.cos(a), cy + r * grow * math.sin(a)))
    for rect in free_rects:
        for x in (rect.x_min - 1.0, rect.x_max + 1.0):
            for y in (rect.y_min - 1.0, rect.y_max + 1.0):
                nodes.append((x, y))
    pts = np.array(nodes, dtype=float)
    cen = np.array(circles, dtype=float).reshape(-1, 2)
    rad = np.array(radii, dtype=float)
    keep = np.ones(len(pts), dtype=bool)
    if len(cen):
        d2 = ((pts[:, None, :] - cen[None, :, :]) ** 2).sum(axis=2)
        keep &= ~(d2 < (rad[None, :] - 1e-6) ** 2).any(axis=1)
    for rect in free_rects:
        keep &= ~(
            (pts[:, 0] > rect.x_min)
            & (pts[:, 0] < rect.x_max)
            & (pts[:, 1] > rect.y_min)
            & (pts[:, 1] < rect.y_max)
        )
    keep[0] = keep[1] = True
    index = np.nonzero(keep)[0]
    pts = pts[index]
    n = len(pts)
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i in range(n - 1):
        q = pts[i + 1 :]
        free = _free(pts[i], q, cen, rad, free_rects)
        lengths = np.hypot(q[:, 0] - pts[i, 0], q[:, 1] - pts[i, 1])
        for j in np.nonzero(free)[0]:
            w = float(lengths[j])
            adj[i].append((i + 1 + int(j), w))
            adj[i + 1 + int(j)].append((i, w))
    dist = [math.inf] * n
    prev = [-1] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        if u == 1:
            break
        for v, w in adj[u]:
            nd = d + w
            if nd < dist[v]:
                dist[v] = nd
                prev[v] = u
                heapq.heappush(heap, (nd, v))
    if not math.isfinite(dist[1]):
        return math.inf, []
    path: list[Point] = []
    u = 1
    while u != -1:
        path.append((float(pts[u, 0]), float(pts[u, 1])))
        u = prev[u]
    path.reverse()
    return dist[1], path


def _inside_rect(p: Point, r: Rect) -> bool:
    return r.x_min < p[0] < r.x_max and r.y_min < p[1] < r.y_max


def _free(
    p: np.ndarray, q: np.ndarray, cen: np.ndarray, rad: np.ndarray, rects: Sequence[Rect]
) -> np.ndarray:
    """For segments p -> q[k]: True where the segment misses every circle and rectangle."""
    d = q - p  # (M, 2)
    free = np.ones(len(q), dtype=bool)
    if len(cen):
        f = cen - p  # (K, 2)
        dd = (d * d).sum(axis=1)[:, None]  # (M, 1)
        t = np.clip((d @ f.T) / np.maximum(dd, 1e-12), 0.0, 1.0)  # (M, K)
        cx = p[0] + t * d[:, 0:1] - cen[None, :, 0]
        cy = p[1] + t * d[:, 1:2] - cen[None, :, 1]
        free &= ~((cx * cx + cy * cy) < (rad[None, :] - 1e-6) ** 2).any(axis=1)
    for r in rects:
        t0 = np.zeros(len(q))
        t1 = np.ones(len(q))
        hit = np.ones(len(q), dtype=bool)
        for pp, qq in (
            (-d[:, 0], p[0] - r.x_min),
            (d[:, 0], r.x_max - p[0]),
            (-d[:, 1], p[1] - r.y_min),
            (d[:, 1], r.y_max - p[1]),
        ):
            zero = np.abs(pp) < 1e-12
            hit &= ~(zero & (qq <= 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                tt = np.where(zero, 0.0, qq / np.where(zero, 1.0, pp))
            neg = (pp < 0.0) & ~zero
            pos = (pp > 0.0) & ~zero
            t0 = np.where(neg, np.maximum(t0, tt), t0)
            t1 = np.where(pos, np.minimum(t1, tt), t1)
        hit &= t1 - t0 > 1e-9
        free &= ~hit
    return free
