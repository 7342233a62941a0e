"""What every figure shares: matplotlib without a display (the only place it is imported), the
colours, the desired-path dashes, the legend's place and the whole-or-nothing PNG writer."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from neurosmc.files import replacing  # noqa: E402

JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")
DESIRED_DASHES = (0, (4, 3))  # a desired path: black dashes drawn over the actual one, which would cover it

__all__ = ["DESIRED_DASHES", "JOINT_COLORS", "legend_below", "plt", "save"]


def save(fig, path: Path) -> Path:
    """``fig`` as a PNG at ``path`` (never half-written), then closed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with replacing(path) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


LEGEND_COLUMNS = 4  # the most entries side by side under one panel (a 7-joint arm's 8 take two rows)


def legend_below(ax, columns: int) -> None:
    """The legend under the axes, where it covers no curve (an explicit place: "best" searches every
    point of every line), in rows of at most :data:`LEGEND_COLUMNS` entries so that it stays within
    its panel's width."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=min(columns, LEGEND_COLUMNS), frameon=False)
