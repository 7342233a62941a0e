"""The tuning study's figure: each study's held-out error at its default and tuned settings."""

from __future__ import annotations

from pathlib import Path

from neurosmc.plots.style import plt, save


def figure_tuning(studies: list[dict], path: Path, metric: str = "rms_cartesian_error") -> Path:
    """Bars of the held-out Cartesian RMS error (mean with its 95% CI) per study (an architecture,
    a controller), default beside tuned (``studies`` as :mod:`neurosmc.metrics.tuning` takes them),
    in mm, on a log axis where the errors span more than a factor of 20; a run whose every seed
    diverged has no bar and says so."""
    fig, ax = plt.subplots(figsize=(min(1.6 + 1.4 * len(studies), 13.0), 3.8))
    width = 0.38
    means = []
    for i, study in enumerate(studies):
        for offset, which, colour in ((-width / 2, "default", "0.6"), (width / 2, "tuned", "tab:blue")):
            stat = study[which]["metrics"].get(metric) or {}
            mean, ci = stat.get("mean"), stat.get("ci95")
            label = which if i == 0 else None
            if mean is None:
                ax.text(i + offset, 0, "all\ndiverged", ha="center", va="bottom", fontsize=7)
                ax.bar(i + offset, 0, width, color=colour, label=label)
                continue
            means.append(1e3 * mean)
            ax.bar(i + offset, 1e3 * mean, width, yerr=None if ci is None else 1e3 * ci, capsize=3, color=colour,
                   label=label)
    many = len(studies) > 4
    ax.set_xticks(range(len(studies)), [s["study"] for s in studies], rotation=30 if many else 0,
                  ha="right" if many else "center")
    if means and min(means) > 0 and max(means) / min(means) > 20:
        ax.set_yscale("log")
    ax.set_ylabel("held-out Cartesian RMS error (mm)")
    ax.set_title("tuned against default")
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    return save(fig, path)
