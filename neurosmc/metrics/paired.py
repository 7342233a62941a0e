"""Paired comparisons of two controllers on the same seeds (seed b of each saw the same plant):
per-seed ratios with a bootstrap confidence interval, the Wilcoxon signed-rank test and the
fraction of seeds where the second is better, from ``scipy.stats``.

A seed enters a comparison when both runs kept it (neither diverged: its metric is a number in
both); lower is better (errors).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from neurosmc.files import write_csv, write_text

BOOTSTRAP_RESAMPLES = 9999


def paired_metrics(n_joints: int) -> tuple[tuple[str, int | None, str], ...]:
    """(metric, joint index or None, label) of the paired table: the paper's Tables 1 and 2, the
    Cartesian errors and every joint's RMS error (``n_joints`` of them)."""
    return (("rms_cartesian_error", None, "Cartesian RMS error (m)"),
            ("max_cartesian_error", None, "Cartesian max error (m)"),
            *(("rms_joint_error", j, f"joint {j + 1} RMS error (rad)") for j in range(n_joints)))


PAIRED_METRICS = paired_metrics(3)  # the paper's three-link arm


def joint_count(metrics: dict) -> int:
    """The joints a run's metrics.json has (its ``rms_joint_error`` per joint); 3 without one."""
    mean = (metrics.get("rms_joint_error") or {}).get("mean")
    return len(mean) if isinstance(mean, list) else 3


def paired_comparison(baseline: Sequence[float | None], other: Sequence[float | None], seed: int = 0) -> dict:
    """``other`` against ``baseline``, seed by seed (None: the seed diverged in that run).

    Returns ``seeds`` (both kept), ``ratio`` (the geometric mean of other / baseline), ``ratio_ci95``
    ([low, high], a BCa bootstrap of the mean log ratio, seeded), ``better_fraction`` (the seeds where
    other < baseline), ``signed_rank_p`` (two-sided Wilcoxon signed-rank test of the differences;
    None where every difference is 0). Fewer than two kept seeds: ratio and p-value only where
    they are defined, the interval None."""
    from scipy import stats

    pairs = [(float(a), float(b)) for a, b in zip(baseline, other, strict=True)
             if a is not None and b is not None and math.isfinite(a) and math.isfinite(b)]
    out = {"seeds": len(pairs), "ratio": None, "ratio_ci95": None, "better_fraction": None, "signed_rank_p": None}
    if not pairs:
        return out
    a, b = np.array(pairs).T
    out["better_fraction"] = float(np.mean(b < a))
    positive = (a > 0) & (b > 0)
    if positive.all():
        logs = np.log(b / a)
        out["ratio"] = float(np.exp(logs.mean()))
        if len(logs) >= 2 and np.ptp(logs) > 0:
            ci = stats.bootstrap((logs,), np.mean, n_resamples=BOOTSTRAP_RESAMPLES, method="BCa",
                                 random_state=np.random.default_rng(seed)).confidence_interval
            out["ratio_ci95"] = [float(np.exp(ci.low)), float(np.exp(ci.high))]
        elif len(logs) >= 2:
            out["ratio_ci95"] = [out["ratio"], out["ratio"]]
    if len(pairs) >= 2 and np.any(a != b):
        out["signed_rank_p"] = float(stats.wilcoxon(b, a).pvalue)
    return out


def holm(p_values: Sequence[float | None]) -> list[float | None]:
    """Holm-adjusted p-values of the family of those given (None stays None), by statsmodels."""
    from statsmodels.stats.multitest import multipletests

    present = [i for i, p in enumerate(p_values) if p is not None]
    out: list[float | None] = [None] * len(p_values)
    if present:
        adjusted = multipletests([p_values[i] for i in present], method="holm")[1]
        for i, value in zip(present, adjusted, strict=True):
            out[i] = float(value)
    return out


def _per_seed(metrics: dict, key: str, joint: int | None) -> list[float | None]:
    rows = metrics[key]["per_seed"]
    return [None if r is None else (r if joint is None else r[joint]) for r in rows]


def paired_tables(baseline: dict, other: dict, names: tuple[str, str] = ("SMC", "neuro-SMC"),
                  metrics: Sequence[tuple[str, int | None, str]] | None = None) -> list[dict]:
    """A row per metric of ``metrics`` ((key, joint index or None, label); by default the paper's
    tables over every joint the runs have, :func:`paired_metrics`): each run's mean and 95% CI over
    its kept seeds, :func:`paired_comparison` of the two on the seeds both kept, and ``holm_p``:
    the signed-rank p adjusted by :func:`holm` over the table's rows (one family: a table tests
    each of its metrics)."""
    if metrics is None:
        metrics = paired_metrics(joint_count(baseline))
    rows = []
    for key, joint, label in metrics:
        if key not in baseline or key not in other:
            continue
        row = {"metric": label}
        for name, document in zip(names, (baseline, other), strict=True):
            mean, ci = document[key]["mean"], document[key]["ci95"]
            if joint is not None:
                mean, ci = (None if mean is None else mean[joint]), (None if ci is None else ci[joint])
            row[f"{name} mean"], row[f"{name} ci95"] = mean, ci
        row.update(paired_comparison(_per_seed(baseline, key, joint), _per_seed(other, key, joint)))
        rows.append(row)
    for row, adjusted in zip(rows, holm([r["signed_rank_p"] for r in rows]), strict=True):
        row["holm_p"] = adjusted
    return rows


def _shown(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, list):
        return f"[{value[0]:.3g}, {value[1]:.3g}]"
    return f"{value:.3g}" if isinstance(value, float) else str(value)


PAIRED_HEADER = ("metric", "{0} mean", "{0} ci95", "{1} mean", "{1} ci95", "seeds", "ratio", "ratio_ci95",
                 "better_fraction", "signed_rank_p", "holm_p")


def write_paired(directory, rows: list[dict], names: tuple[str, str] = ("SMC", "neuro-SMC")) -> str:
    """paired.csv and paired.md (:func:`paired_markdown`) in ``directory``; returns the markdown."""
    header = [h.format(*names) for h in PAIRED_HEADER]
    write_csv(directory / "paired.csv", header, [[row[h] for h in header] for row in rows])
    text = paired_markdown(rows, names)
    write_text(directory / "paired.md", text)
    return text


def paired_markdown(rows: list[dict], names: tuple[str, str] = ("SMC", "neuro-SMC")) -> str:
    """The paired rows (:func:`paired_tables`) as a markdown table with its legend."""
    first, second = names
    lines = [f"Paired: {second} against {first} on the same seeds (seed b of each saw the same plant). Ratio: "
             f"the geometric mean over the seeds both kept of {second} / {first} (below 1: {second} is better), "
             "with a BCa bootstrap 95% CI; better on: the fraction of those seeds where its value is lower; "
             "p: the two-sided Wilcoxon signed-rank test; Holm p: p adjusted by Holm's method over the table's "
             "rows (the one to read: the table tests each of its metrics).", "",
             f"| metric | {first} (mean ± 95% CI) | {second} (mean ± 95% CI) | seeds | ratio | ratio 95% CI | "
             f"{second} better on | p | Holm p |",
             "|---|---|---|---|---|---|---|---|---|"]

    def pm(row, name):
        mean, ci = row[f"{name} mean"], row[f"{name} ci95"]
        return "—" if mean is None else f"{mean:.3e}" + ("" if ci is None else f" ± {ci:.1e}")

    for row in rows:
        better = "—" if row["better_fraction"] is None else f"{100 * row['better_fraction']:.0f}%"
        lines.append(f"| {row['metric']} | {pm(row, first)} | {pm(row, second)} | {row['seeds']} | "
                     f"{_shown(row['ratio'])} | "
                     f"{_shown(row['ratio_ci95'])} | {better} | {_shown(row['signed_rank_p'])} | "
                     f"{_shown(row.get('holm_p'))} |")
    return "\n".join(lines) + "\n"


def sweep_ratios(jobs: list[dict]) -> tuple[tuple[str, str], ...]:
    """(paired-table metric label, short column name) of the sweep-level table: the Cartesian RMS
    error and every joint's, as many joints as the jobs' arms have."""
    n = max((joint_count(job["document"]["smc"]) for job in jobs), default=3)
    return (("Cartesian RMS error (m)", "cartesian"),
            *((f"joint {j} RMS error (rad)", f"joint_{j}") for j in range(1, n + 1)))


def paired_sweep_rows(jobs: list[dict]) -> tuple[list[str], list[list]]:
    """The paired comparisons of a sweep of reproductions, a row per job: ``jobs`` as
    ``{"job", "overrides", "document"}`` (the job's metrics.json: ``smc``, ``nsmc``, ``paired``),
    the overrides the swept keys. Returns a header and rows: job, swept keys, per metric of
    :func:`sweep_ratios` the ratio, its CI bounds, the fraction of seeds where neuro-SMC is
    better, the signed-rank p and that p adjusted by :func:`holm` over the whole table (every job's
    every metric: one family), then each half's diverged and on-track fraction."""
    from neurosmc.metrics.sweep import swept_keys

    keys = swept_keys(jobs)
    ratios = sweep_ratios(jobs)
    header = ["job", *keys]
    for _, name in ratios:
        header += [f"{name}_ratio", f"{name}_ratio_low", f"{name}_ratio_high", f"{name}_better_fraction",
                   f"{name}_p", f"{name}_holm_p"]
    header += ["smc_diverged", "nsmc_diverged", "smc_on_track_fraction", "nsmc_on_track_fraction", "num_seeds"]
    table = []
    for job in jobs:
        doc = job["document"]
        by_label = {row["metric"]: row for row in doc["paired"]}
        line = [job["job"], *(job["overrides"].get(k) for k in keys)]
        for label, _ in ratios:
            row = by_label.get(label, {})
            ci = row.get("ratio_ci95") or [None, None]
            line += [row.get("ratio"), ci[0], ci[1], row.get("better_fraction"), row.get("signed_rank_p"), None]
        line += [doc["smc"]["diverged"], doc["nsmc"]["diverged"],
                 (doc["smc"].get("track") or {}).get("on_track_fraction"),
                 (doc["nsmc"].get("track") or {}).get("on_track_fraction"), doc["nsmc"]["num_seeds"]]
        table.append(line)
    at = [header.index(f"{name}_p") for _, name in ratios]
    adjusted = iter(holm([line[i] for line in table for i in at]))
    for line in table:
        for i in at:
            line[i + 1] = next(adjusted)
    return header, table


def write_paired_sweep(directory, jobs: list[dict]) -> str:
    """paired_summary.csv and paired_summary.md in ``directory`` (a sweep of reproductions, see
    :func:`paired_sweep_rows`); returns the markdown."""
    header, table = paired_sweep_rows(jobs)
    write_csv(directory / "paired_summary.csv", header, table)
    ratios = sweep_ratios(jobs)
    keys = header[1:header.index(f"{ratios[0][1]}_ratio")]
    family = " / ".join(label.split(" RMS")[0] for label, _ in ratios)
    lines = ["# Paired neuro-SMC / SMC per job", "",
             "Ratio: the geometric mean over the seeds both kept of neuro-SMC / SMC (below 1: neuro-SMC is "
             "better) with its BCa bootstrap 95% CI; better: the fraction of those seeds where neuro-SMC's "
             "error is lower; Holm p: the two-sided Wilcoxon signed-rank p of each ratio adjusted by Holm's method "
             f"over every ratio of the table ({family}); diverged: seeds lost by "
             "each half, of num_seeds.", "",
             "| " + " | ".join(["job", *keys, *(f"{label.split(' (')[0]} ratio" for label, _ in ratios),
                                 "Holm p", "Cartesian better", "diverged SMC / neuro-SMC",
                                 "on track SMC / neuro-SMC"]) + " |",
             "|" + "---|" * (1 + len(keys) + len(ratios) + 4)]

    def ratio(line, name):
        i = header.index(f"{name}_ratio")
        value, low, high = line[i : i + 3]
        if value is None:
            return "—"
        return f"{value:.3g}" + ("" if low is None else f" [{low:.3g}, {high:.3g}]")

    def fraction(value):
        return "—" if value is None else f"{100 * value:.0f}%"

    at = {name: header.index(name) for name in header}
    for line in table:
        lines.append("| " + " | ".join([str(line[0]), *(str(line[at[k]]) for k in keys),
                                        *(ratio(line, name) for _, name in ratios),
                                        " / ".join(_shown(line[at[f"{name}_holm_p"]]) for _, name in ratios),
                                        fraction(line[at["cartesian_better_fraction"]]),
                                        f"{line[at['smc_diverged']]} / {line[at['nsmc_diverged']]} of "
                                        f"{line[at['num_seeds']]}",
                                        f"{fraction(line[at['smc_on_track_fraction']])} / "
                                        f"{fraction(line[at['nsmc_on_track_fraction']])}"]) + " |")
    text = "\n".join(lines) + "\n"
    write_text(directory / "paired_summary.md", text)
    return text
