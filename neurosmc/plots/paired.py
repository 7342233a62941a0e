"""The paired comparison's figure: each seed's error under one controller against the other's."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from neurosmc.plots.style import plt, save


def figure_paired(baseline: Sequence[float | None], other: Sequence[float | None], path: Path,
                  names: tuple[str, str] = ("SMC", "neuro-SMC"), metric: str = "Cartesian RMS error (m)") -> Path:
    """One point per seed both runs kept, ``names[1]``'s error against ``names[0]``'s on log axes,
    with the diagonal: a point below it is a seed where the second is better."""
    points = [(a, b) for a, b in zip(baseline, other, strict=True) if a is not None and b is not None and a > 0 < b]
    fig, ax = plt.subplots(figsize=(4.8, 4.5))
    if points:
        x, y = zip(*points, strict=True)
        ax.scatter(x, y, s=14, alpha=0.7, color="tab:blue")
        low, high = min(min(x), min(y)) / 1.5, max(max(x), max(y)) * 1.5
        ax.plot([low, high], [low, high], "--", color="0.4", lw=1, label="equal")
        ax.set_xlim(low, high)
        ax.set_ylim(low, high)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=8, loc="upper left")
    ax.set_xlabel(f"{names[0]}: {metric}")
    ax.set_ylabel(f"{names[1]}: {metric}")
    ax.set_title(f"{len(points)} seeds, paired")
    ax.grid(True, which="major", alpha=0.3)
    return save(fig, path)
