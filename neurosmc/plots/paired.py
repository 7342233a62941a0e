"""The paired comparison's figure: each seed's error under one controller against the other's."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from neurosmc.metrics.units import display
from neurosmc.plots.style import plain_log_ticks, plt, save


def figure_paired(baseline: Sequence[float | None], other: Sequence[float | None], path: Path,
                  names: tuple[str, str] = ("SMC", "neuro-SMC"), metric: str = "rms_cartesian_error") -> Path:
    """One point per seed both runs kept, ``names[1]``'s ``metric`` against ``names[0]``'s on log
    axes (in the unit :func:`~neurosmc.metrics.units.display` shows it in), with the diagonal: a
    point below it is a seed where the second is better. A seed one run lost (None) is a red cross
    on the edge of the axis of the run that lost it, and the title counts them."""
    label, factor = display(metric)
    pairs = [(None if a is None else factor * a, None if b is None else factor * b)
             for a, b in zip(baseline, other, strict=True)]
    points = [(a, b) for a, b in pairs if a is not None and b is not None and a > 0 < b]
    lost_a = [b for a, b in pairs if a is None and b is not None]  # lost by the first only: its value is off the axis
    lost_b = [a for a, b in pairs if b is None and a is not None]
    lost_both = sum(a is None and b is None for a, b in pairs)
    fig, ax = plt.subplots(figsize=(4.8, 4.5))
    shown = [v for pair in points for v in pair] + [v for v in lost_a + lost_b if v > 0]
    if shown:
        low, high = min(shown) / 1.5, max(shown) * 1.5
        if points:
            x, y = zip(*points, strict=True)
            ax.scatter(x, y, s=14, alpha=0.7, color="tab:blue")
        ax.plot([low, high], [low, high], "--", color="0.4", lw=1, label="equal")
        edge = dict(color="tab:red", s=30, clip_on=False, zorder=3)
        if lost_a:  # on the right edge, where the first run's value would be off the axis
            ax.scatter([high] * len(lost_a), lost_a, marker=">", label=f"lost by {names[0]}", **edge)
        if lost_b:  # on the top edge
            ax.scatter(lost_b, [high] * len(lost_b), marker="^", label=f"lost by {names[1]}", **edge)
        ax.set_xlim(low, high)
        ax.set_ylim(low, high)
        ax.set_xscale("log")
        ax.set_yscale("log")
        plain_log_ticks(ax.xaxis, low, high)
        plain_log_ticks(ax.yaxis, low, high)
        ax.legend(fontsize=8, loc="upper left")
    ax.set_xlabel(f"{names[0]}: {label}")
    ax.set_ylabel(f"{names[1]}: {label}")
    lost = [f"{len(lost_a)} lost by {names[0]}" if lost_a else "",
            f"{len(lost_b)} lost by {names[1]}" if lost_b else "",
            f"{lost_both} by both" if lost_both else ""]
    ax.set_title(", ".join([f"{len(points)} seeds, paired", *filter(None, lost)]), fontsize=10)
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
        low, high = ax.get_xlim()
        if 0 < low < high:
            plain_log_ticks(ax.xaxis, low, high)
        ax.set_xlabel(f"{title}: neuro-SMC / SMC (ratio)")
        ax.grid(True, axis="x", which="major", alpha=0.3)
    axes[0][0].set_yticks(rows, labels, fontsize=7)
    fig.suptitle("paired ratio per job (below 1: neuro-SMC better), 95% CI", fontsize=9)
    return save(fig, path)
