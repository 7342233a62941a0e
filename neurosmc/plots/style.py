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

__all__ = ["DESIRED_DASHES", "JOINT_COLORS", "legend_below", "log_scale", "plain_log_ticks", "plain_number", "plt",
           "save"]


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


def plain_number(value: float, _position=None) -> str:
    """A tick label: ``0.002``, ``50``; a power of ten from 10⁴ up or below 10⁻³ as ``1e4``, ``1e-5``
    (so that a long axis's labels stay short)."""
    import math

    if value > 0 and (value >= 1e4 or value < 1e-3):
        exponent = math.floor(math.log10(value) + 1e-9)
        mantissa = value / 10 ** exponent
        return f"{mantissa:g}e{exponent}" if abs(mantissa - 1) > 1e-9 else f"1e{exponent}"
    return f"{value:g}"


def plain_log_ticks(axis, low: float, high: float) -> None:
    """Ticks on a log axis from ``low`` to ``high`` written as plain numbers (``0.002``, not 2×10⁻³),
    none on the minor ticks (the default labels every minor tick of a short log axis, and they
    overlap): evenly spaced ones on an axis shorter than 0.6 decades, at 1, 2, 3, 5 and 7 of each
    decade up to 1.5 decades, 1, 2 and 5 up to 3, at (at most seven) powers of ten beyond."""
    import math

    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

    decades = math.log10(high / low)
    if decades < 0.6:
        axis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
    else:
        subs = (1.0, 2.0, 3.0, 5.0, 7.0) if decades < 1.5 else (1.0, 2.0, 5.0) if decades <= 3 else (1.0,)
        axis.set_major_locator(LogLocator(base=10, subs=subs, numticks=7))
    axis.set_major_formatter(FuncFormatter(plain_number))
    axis.set_minor_formatter(NullFormatter())


def log_scale(ax, axis: str) -> None:
    """``ax``'s ``axis`` ("x" or "y") logarithmic over the limits it has, ticked in plain numbers
    (:func:`plain_log_ticks`)."""
    getattr(ax, f"set_{axis}scale")("log")
    low, high = getattr(ax, f"get_{axis}lim")()
    plain_log_ticks(getattr(ax, f"{axis}axis"), low, high)
