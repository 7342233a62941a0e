"""The benchmark's figure: control samples per second against the batch size, one line per method."""

from __future__ import annotations

from pathlib import Path

from neurosmc.plots.style import plt, save


def figure_throughput(rows: list[dict], path: Path) -> Path:
    """rows: the benchmark's throughput rows (``method``, ``batch``, ``samples_per_s``); neurosmc's
    methods solid, the peers dashed, both axes logarithmic."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for method in dict.fromkeys(r["method"] for r in rows):
        points = [(r["batch"], r["samples_per_s"]) for r in rows if r["method"] == method and r["samples_per_s"]]
        if points:
            xs, ys = zip(*points, strict=True)
            ax.plot(xs, ys, "-" if method.startswith("neurosmc") else "--", marker="o", label=method)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("batch size B (seeds)")
    ax.set_ylabel("control samples / s")
    ax.set_title("Closed-loop throughput (RK4 × 2 per 1 ms sample)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the axes, off the lines
    return save(fig, path)
