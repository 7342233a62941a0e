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


def figure_paired_sweep(header: list[str], table: list[list], path: Path,
                        metrics: tuple[tuple[str, str], ...] = (("cartesian", "Cartesian RMS error"),
                                                                ("joint_1", "joint 1 RMS error"))) -> Path | None:
    """A panel per metric: each job's paired ratio neuro-SMC / SMC with its 95% CI, a row per job
    (labelled with its swept values), on a log axis with the line of equal errors at 1; a job
    without a ratio (a half lost every seed) says so in its row. ``header`` and ``table`` as
    :func:`neurosmc.metrics.paired.paired_sweep_rows` gives them. None (no file) without a job."""
    if not table:
        return None
    at = {name: i for i, name in enumerate(header)}
    keys = header[1:at[f"{metrics[0][0]}_ratio"]]
    labels = [", ".join(str(line[at[k]]).rsplit("/", 1)[-1] for k in keys) or str(line[0]) for line in table]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 0.8 + 0.28 * len(table)), sharey=True,
                             squeeze=False)
    rows = list(range(len(table)))[::-1]  # the first job at the top
    for ax, (name, title) in zip(axes[0], metrics, strict=True):
        for y, line in zip(rows, table, strict=True):
            ratio, low, high = (line[at[f"{name}_ratio{suffix}"]] for suffix in ("", "_low", "_high"))
            if ratio is None:
                ax.text(1.0, y, "no ratio: a half lost every seed", fontsize=6, va="center", ha="center",
                        color="tab:red")
                continue
            err = None if low is None else [[ratio - low], [high - ratio]]
            ax.errorbar([ratio], [y], xerr=err, fmt="o", ms=4, capsize=2,
                        color="tab:blue" if ratio < 1 else "tab:orange")
        ax.axvline(1.0, color="0.4", ls="--", lw=1)
        ax.set_xscale("log")
        ax.set_xlabel(f"{title}: neuro-SMC / SMC")
        ax.grid(True, axis="x", which="major", alpha=0.3)
    axes[0][0].set_yticks(rows, labels, fontsize=7)
    fig.suptitle("paired ratio per job (below 1: neuro-SMC better), 95% CI", fontsize=9)
    return save(fig, path)
