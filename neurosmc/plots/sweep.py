"""Figures of a sweep: a headline metric against each swept numeric parameter."""

from __future__ import annotations

from pathlib import Path

from neurosmc.metrics.sweep import mean_over_joints, pivot_note, swept_keys
from neurosmc.metrics.units import display, option_label
from neurosmc.plots.labels import place_labels
from neurosmc.plots.style import JOINT_COLORS, LEGEND_COLUMNS, log_scale, plt, save


def _number(value: str | None) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def numeric_swept_keys(rows: list[dict]) -> list[str]:
    """Swept override keys whose every value is a number, in the rows that have the key (a
    multirun of two rules' grids: each rule's numbers in its own rows), two values at least."""
    out = []
    for k in swept_keys(rows):
        present = [r["overrides"][k] for r in rows if r["overrides"].get(k) is not None]
        if len(set(present)) > 1 and all(_number(v) is not None for v in present):
            out.append(k)
    return out


LOG_SPAN = 10.0  # largest over smallest value from which an axis is logarithmic
KEYED_LABEL = 32  # a trade-off's 8 points or more numbered, with a key below, once a label is longer


def _spans_decades(values: list[float]) -> bool:
    """Whether an axis of ``values`` is logarithmic: all positive, spanning :data:`LOG_SPAN`."""
    return bool(values) and min(values) > 0 and max(values) / min(values) >= LOG_SPAN


def _statistic(metrics: dict | None, metric: str) -> tuple[float, float] | None:
    """(mean, 95% CI half-width) of ``metric`` in a run's metrics: a statistic over seeds, or a
    fraction of its track (``on_track_fraction``, ``diverged_fraction``: no band); None if absent."""
    if not metrics:
        return None
    stat = metrics.get(metric)
    if isinstance(stat, dict) and stat.get("mean") is not None and not isinstance(stat["mean"], list):
        return stat["mean"], stat.get("ci95") or 0.0
    fraction = (metrics.get("track") or {}).get(metric)
    return None if fraction is None else (fraction, 0.0)


def figure_sweep(rows: list[dict], param: str, path: Path, metric: str = "rms_cartesian_error") -> Path | None:
    """``metric`` (mean over seeds, 95% CI band; or a fraction of the seeds, ``on_track_fraction``)
    against ``param``, one line per combination of the other swept parameters (those the row
    has); failed jobs and rows without ``param`` are left out. An axis whose values span at least
    :data:`LOG_SPAN` (all positive) is logarithmic. None (no file) when no row has the metric."""
    others = [k for k in swept_keys(rows) if k != param]
    lines: dict[str, list[tuple[float, float, float]]] = {}
    for row in rows:
        value = _statistic(row["metrics"], metric)
        if value is None or row["overrides"].get(param) is None:
            continue
        label = ", ".join(f"{k}={row['overrides'][k]}" for k in others if row["overrides"].get(k) is not None) \
            or metric
        lines.setdefault(label, []).append((float(row["overrides"][param]), *value))
    if not lines:
        return None
    label_y, factor = display(metric)
    lines = {label: [(x, factor * m, factor * ci) for x, m, ci in points] for label, points in lines.items()}
    fig, ax = plt.subplots(figsize=(6.5, 4))
    means = [p[1] for points in lines.values() for p in points]
    log_y = _spans_decades(means)
    xs = [p[0] for points in lines.values() for p in points]
    log_x = _spans_decades(xs)
    for i, (label, points) in enumerate(sorted(lines.items())):
        points.sort()
        x = [p[0] for p in points]
        y = [p[1] for p in points]
        lo = [max(p[1] - p[2], p[1] / 10) if log_y else p[1] - p[2] for p in points]  # a band below 0 on a log axis
        hi = [p[1] + p[2] for p in points]
        color = JOINT_COLORS[i % len(JOINT_COLORS)]
        style = ("-", "--", ":", "-.")[(i // len(JOINT_COLORS)) % 4]  # more lines than colours
        ax.plot(x, y, style, marker="o", color=color, label=label)
        ax.fill_between(x, lo, hi, color=color, alpha=0.2)
    if log_y:  # errors spanning decades: a linear axis flattens the smaller ones at zero
        log_scale(ax, "y")
    if log_x:  # gains swept by factors: ticked at the values swept
        from matplotlib.ticker import NullFormatter

        ax.set_xscale("log")
        ax.set_xticks(sorted(set(xs)), [f"{v:g}" for v in sorted(set(xs))])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="major", alpha=0.3)
    ax.set_xlabel(option_label(param))
    ax.set_ylabel(label_y if metric.endswith("_fraction") else f"{label_y}, mean and 95% CI")
    ax.set_title(f"{metric} against {param}")
    ax.legend(fontsize=8, loc="best", framealpha=0.8)
    return save(fig, path)


def figure_tradeoff(rows: list[dict], path: Path, x_metric: str = "chattering",
                    y_metric: str = "rms_cartesian_error") -> Path | None:
    """One point per row (job or cell): ``y_metric``'s mean against ``x_metric``'s (averaged over
    joints where it is per joint), each labelled with its swept values; a point for each choice of
    the swept parameters, so the trade-off between the two reads off the figure. Logarithmic axes
    where the values span :data:`LOG_SPAN`. None (no file) when fewer than two rows have both."""
    keys = swept_keys(rows)
    (label_x, factor_x), (label_y, factor_y) = display(x_metric), display(y_metric)
    points = []
    for row in rows:
        x, y = mean_over_joints(row["metrics"], x_metric), mean_over_joints(row["metrics"], y_metric)
        if x is not None and y is not None:
            label = ", ".join(f"{k.split('.')[-1]}={row['overrides'].get(k)}" for k in keys)
            points.append((factor_x * x, factor_y * y, label))
    if len(points) < 2:
        return None
    if len(points) > 16 and len(keys) >= 2:  # many points: a panel per value of one key (and a colour per another's)
        return _faceted_tradeoff(rows, path, x_metric, y_metric)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    longest = max(len(label) for _, _, label in points)  # many long labels: numbers, and a key below
    keyed = longest > KEYED_LABEL and len(points) >= 8 or longest > 2 * KEYED_LABEL
    handles = []
    for i, (x, y, label) in enumerate(points):
        handles.append(ax.scatter([x], [y], s=24, **_point_style(i),
                                  label=f"{i + 1}: {label}"))
    for axis, values in (("x", [p[0] for p in points]), ("y", [p[1] for p in points])):
        if _spans_decades(values):
            log_scale(ax, axis)
    place_labels(ax, [(x, y) for x, y, _ in points],
                 [str(i + 1) if keyed else label for i, (_, _, label) in enumerate(points)], fontsize=7 if keyed else 6)
    if keyed:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=1, frameon=False, fontsize=7)
    ax.set_xlabel(f"{label_x}, mean over seeds and joints")
    ax.set_ylabel(f"{label_y}, mean over seeds")
    ax.set_title(f"{y_metric} against {x_metric}, a point per run")
    ax.grid(True, which="major", alpha=0.3)
    return save(fig, path)


def _point_style(i: int) -> dict:
    """The i-th point's colour and marker: a colour each, then the colours again with the next marker."""
    return {"color": JOINT_COLORS[i % len(JOINT_COLORS)], "marker": "os^Dv<>"[(i // len(JOINT_COLORS)) % 7]}


def _faceted_tradeoff(rows: list[dict], path: Path, x_metric: str, y_metric: str) -> Path:
    """The trade-off of many runs over two keys or more: a panel per value of the key with fewest
    values; with three keys or more a colour (and a legend entry) per value of the next fewest;
    each point labelled with the remaining keys' values (a shared prefix up to ``/`` left off)."""
    keys = sorted(swept_keys(rows), key=lambda k: len({r["overrides"].get(k) for r in rows}))
    across, colour = keys[0], (keys[1] if len(keys) > 2 else None)
    rest = [k for k in keys[1:] if k != colour]
    panels = list(dict.fromkeys(r["overrides"].get(across) for r in rows))
    colours = list(dict.fromkeys(r["overrides"].get(colour) for r in rows)) if colour else []
    short = {k: _short([str(v) for v in dict.fromkeys(r["overrides"].get(k) for r in rows)]) for k in rest}
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.6), sharex=True, sharey=True,
                             squeeze=False)
    (label_x, factor_x), (label_y, factor_y) = display(x_metric), display(y_metric)
    xs, ys, labelled = [], [], []
    for ax, panel in zip(axes[0], panels, strict=True):
        here = []
        for i, row in enumerate(r for r in rows if r["overrides"].get(across) == panel):
            x, y = mean_over_joints(row["metrics"], x_metric), mean_over_joints(row["metrics"], y_metric)
            if x is None or y is None:
                continue
            x, y = factor_x * x, factor_y * y
            xs.append(x)
            ys.append(y)
            index = colours.index(row["overrides"].get(colour)) if colour else i
            ax.scatter([x], [y], s=16, **_point_style(index))
            label = ", ".join(short[k][str(row["overrides"].get(k))] if len(rest) == 1
                              else f"{k.split('.')[-1]}={short[k][str(row['overrides'].get(k))]}" for k in rest)
            here.append((x, y, label))
        labelled.append((ax, here))
        ax.set_title(f"{across.split('.')[-1]}={panel}", fontsize=9)
        ax.set_xlabel(f"{label_x}, mean over seeds and joints", fontsize=8)
        ax.grid(True, which="major", alpha=0.3)
    for axis, values in (("x", xs), ("y", ys)):
        if _spans_decades(values):
            log_scale(axes[0][0], axis)
    for ax, here in labelled:  # once the shared scales are set: placed in rendered pixels
        place_labels(ax, [(x, y) for x, y, _ in here], [label for _, _, label in here], fontsize=5)
    if colour:
        handles = [plt.Line2D([], [], linestyle="", **_point_style(i), label=str(value))
                   for i, value in enumerate(colours)]
        fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), LEGEND_COLUMNS), frameon=False,
                   fontsize=8, title=colour, title_fontsize=8, bbox_to_anchor=(0.5, -0.08 * (1 + len(handles) // 5)))
    axes[0][0].set_ylabel(f"{label_y}, mean over seeds", fontsize=8)
    title = f"{y_metric} against {x_metric}, a point per run"
    fig.suptitle(title + (f"; labels: {', '.join(k.split('.')[-1] for k in rest)}" if len(rest) == 1 else ""),
                 fontsize=9)
    return save(fig, path)


def _two_keys(rows: list[dict]) -> tuple[str, str] | None:
    """(down, across) for a sweep of exactly two keys that every row sets, the one with fewer values
    across (a panel per value); else None."""
    keys = swept_keys(rows)
    if len(keys) != 2 or any(k not in r["overrides"] for r in rows for k in keys):
        return None
    counts = [len({r["overrides"][k] for r in rows}) for k in keys]
    return (keys[0], keys[1]) if counts[1] <= counts[0] else (keys[1], keys[0])


def _short(values: list[str]) -> dict[str, str]:
    """Each value without the prefix they all share up to a ``/`` (``baselines/pd`` -> ``pd``)."""
    heads = {v.rsplit("/", 1)[0] for v in values if "/" in v}
    strip = len(heads) == 1 and all("/" in v for v in values)
    return {v: v.rsplit("/", 1)[1] if strip else v for v in values}


def figure_pivot(rows: list[dict], path: Path, metric: str = "rms_cartesian_error") -> Path | None:
    """A sweep of two keys as horizontal bars: a panel per value of the key with fewer values, a bar
    per value of the other, ``metric``'s mean (in the unit :func:`~neurosmc.metrics.units.display`
    shows it in) on a shared axis (log
    where the values span decades); a bar whose run lost seeds or left the track is hatched and
    says so, a failed or all-lost run is named where its bar would be. None (no file) for any
    other sweep."""
    keys = _two_keys(rows)
    if keys is None:
        return None
    down, across = keys
    labels = list(dict.fromkeys(r["overrides"][down] for r in rows))
    panels = list(dict.fromkeys(r["overrides"][across] for r in rows))
    short = _short(labels)
    cells = {(r["overrides"][down], r["overrides"][across]): r["metrics"] for r in rows}
    label_x, scale = display(metric)
    values = [scale * v for m in cells.values() if (v := mean_over_joints(m, metric)) is not None]
    if not values:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels) + 1.2, 0.26 * len(labels) + 1.4),
                             sharey=True, sharex=True, squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        for i, label in enumerate(labels):
            metrics = cells.get((label, panel))
            value = mean_over_joints(metrics, metric)
            if value is None:
                ax.text(min(values), i, " failed" if metrics is None else " all lost", va="center", fontsize=6,
                        color="tab:red")
                continue
            note = pivot_note(metrics)
            ax.barh(i, scale * value, color="tab:blue" if not note else "0.75", hatch="//" if note else None,
                    edgecolor="0.3", linewidth=0.3)
            if note:
                ax.text(scale * value, i, f" {note}", va="center", fontsize=5, color="tab:red")
        ax.set_title(f"{across.split('.')[-1]}={panel}", fontsize=9)
        ax.grid(True, axis="x", which="major", alpha=0.3)
        if _spans_decades(values):
            ax.set_xscale("log")
        ax.set_xlabel(label_x, fontsize=8)
    axes[0][0].set_yticks(range(len(labels)), [short[label] for label in labels], fontsize=7)
    axes[0][0].invert_yaxis()
    fig.suptitle(f"{metric}: the mean over the seeds kept; hatched: seeds lost or off the track", fontsize=9)
    return save(fig, path)


def figure_network_size(rows: list[dict], path: Path, metric: str = "rms_cartesian_error") -> Path | None:
    """``metric``'s mean (with its 95% CI) against the parameters one seed's network learns, a
    line per architecture (the network's class: its colour) and choice of the other swept
    overrides that do not set the network (the controller, the plant: its line style), so accuracy
    per learned weight reads off the figure. None (no file) unless an architecture comes in two
    sizes or more."""
    keys = [k for k in swept_keys(rows) if k not in ("variant", "network") and not k.startswith("network.")]
    lines: dict[tuple[str, str], list[tuple[int, float, float]]] = {}
    for row in rows:
        network = (row["metrics"] or {}).get("network") or {}
        stat = _statistic(row["metrics"], metric)
        if not network.get("learned_parameters") or stat is None:
            continue
        rest = ", ".join(f"{k.split('.')[-1]}={row['overrides'].get(k)}" for k in keys)
        lines.setdefault((str(network.get("architecture")), rest), []).append((network["learned_parameters"], *stat))
    if not any(len({p[0] for p in points}) > 1 for points in lines.values()):
        return None
    label_y, factor = display(metric)
    colours = {a: JOINT_COLORS[i % len(JOINT_COLORS)] for i, a in enumerate(sorted({a for a, _ in lines}))}
    styles = {r: ("-", "--", ":", "-.")[i % 4] for i, r in enumerate(sorted({r for _, r in lines}))}
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for (architecture, rest), points in sorted(lines.items()):
        points.sort()
        x, y, ci = zip(*points, strict=True)
        ax.errorbar(x, [factor * v for v in y], yerr=[factor * v for v in ci], marker="o", ms=4, capsize=2, lw=1.2,
                    color=colours[architecture],
                    ls=styles[rest], label=", ".join(filter(None, [architecture, rest])))
    ax.set_xscale("log")
    ax.set_xlabel("learned parameters per seed (count)")
    ax.set_ylabel(f"{label_y}, mean over seeds and 95% CI")
    ax.set_title(f"{metric} against the network's size")
    ax.legend(fontsize=6, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(True, which="both", alpha=0.3)
    return save(fig, path)


def sweep_figures(rows: list[dict], directory: Path, metric: str = "rms_cartesian_error") -> list[Path]:
    """The figures of a sweep's rows (a multirun's jobs or a grid's cells) in ``directory``:
    sweep_<key>.png and sweep_<key>_on_track.png per swept number, tradeoff_chattering.png,
    network_size.png where networks come in sizes, and pivot.png for a sweep of two keys; the paths
    of those drawn."""
    drawn = []
    for key in numeric_swept_keys(rows):
        name = key.replace("/", "_")
        drawn += [figure_sweep(rows, key, directory / f"sweep_{name}.png", metric),
                  figure_sweep(rows, key, directory / f"sweep_{name}_on_track.png", "on_track_fraction")]
    drawn += [figure_tradeoff(rows, directory / "tradeoff_chattering.png"),
              figure_network_size(rows, directory / "network_size.png", metric),
              figure_pivot(rows, directory / "pivot.png", metric)]
    return [p for p in drawn if p is not None]
