"""Point labels that do not overlap: each label tries offsets around its point, nearest first, and
takes the first whose rendered text clears every label already placed and stays inside the axes;
where none does (a cluster denser than the labels), the one that overlaps least. A label set away
from its point has a thin leader line back to it."""

from __future__ import annotations

import itertools

# offsets in points, rings of growing radius: right-above first (where a single label reads best)
_DIRECTIONS = ((1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1))
_RINGS = (4, 10, 18, 28, 40, 56, 75)


def _overlap(a, b) -> float:
    width = min(a.x1, b.x1) - max(a.x0, b.x0)
    height = min(a.y1, b.y1) - max(a.y0, b.y0)
    return width * height if width > 0 and height > 0 else 0.0


def place_labels(ax, points: list[tuple[float, float]], labels: list[str], fontsize: float = 6) -> list:
    """Annotate each (x, y) of ``points`` (data coordinates) with its label; returns the texts.
    Call after the axes' scales and limits are set (the placement is in rendered pixels)."""
    renderer = ax.figure.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    placed, texts = [], []
    for (x, y), label in zip(points, labels, strict=True):
        best = None  # (overlap, ring, offset, alignment)
        for radius, (dx, dy) in itertools.product(_RINGS, _DIRECTIONS):
            where = {"xytext": (dx * radius, dy * radius - (3 if dy == 0 else 0)), "textcoords": "offset points",
                     "ha": "left" if dx > 0 else "right" if dx < 0 else "center",
                     "va": "bottom" if dy > 0 else "top" if dy < 0 else "baseline"}
            trial = ax.annotate(label, (x, y), fontsize=fontsize, **where)
            box = trial.get_window_extent(renderer)
            trial.remove()
            outside = box.width * box.height - _overlap(box, frame)  # over the ticks or the axis label
            cost = sum(_overlap(box, other) for other in placed) + 2 * outside
            if best is None or cost < best[0]:
                best = (cost, radius, where, box)
            if cost == 0:
                break
        _, radius, where, box = best
        leader = {"arrowprops": {"arrowstyle": "-", "color": "0.6", "lw": 0.5, "shrinkA": 0, "shrinkB": 2}} \
            if radius > _RINGS[0] else {}  # away from its point: a leader line says whose it is
        texts.append(ax.annotate(label, (x, y), fontsize=fontsize, **where, **leader))
        placed.append(box)
    return texts
