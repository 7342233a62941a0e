"""The tuning study's figure: each architecture's held-out error at its default and tuned settings."""

from __future__ import annotations

from pathlib import Path

from neurosmc.plots.style import plt, save


def figure_tuning(studies: list[dict], path: Path, metric: str = "rms_cartesian_error") -> Path:
    """Bars of the held-out Cartesian RMS error (mean with its 95% CI) per architecture, default
    beside tuned (``studies`` as :mod:`neurosmc.metrics.tuning` takes them); a run whose every seed
    diverged has no bar and says so."""
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(studies), 3.8))
    width = 0.38
    for i, study in enumerate(studies):
        for offset, which, colour in ((-width / 2, "default", "0.6"), (width / 2, "tuned", "tab:blue")):
            stat = study[which]["metrics"].get(metric) or {}
            mean, ci = stat.get("mean"), stat.get("ci95")
            label = which if i == 0 else None
            if mean is None:
                ax.text(i + offset, 0, "all\ndiverged", ha="center", va="bottom", fontsize=7)
                ax.bar(i + offset, 0, width, color=colour, label=label)
                continue
            ax.bar(i + offset, mean, width, yerr=ci, capsize=3, color=colour, label=label)
    ax.set_xticks(range(len(studies)), [s["architecture"] for s in studies])
    ax.set_ylabel("held-out Cartesian RMS error (m)")
    ax.set_title("tuned against default")
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    return save(fig, path)
