"""The tuning study's table: each study (an architecture, a controller) at its default and at its
tuned setting, on held-out seeds, and the two compared seed by seed
(:func:`~neurosmc.metrics.paired.paired_comparison`).

Plain data in, files out: a row per study of ``{"study", "default", "tuned", "search"}``, where
``default`` and ``tuned`` are ``{"setting": {searched config key: value}, "metrics": the held-out
run's metrics.json}`` and ``search`` is ``{"trials", "best_value"}`` (the tuning seeds'
objective of the tuned setting).
"""

from __future__ import annotations

from pathlib import Path

from neurosmc.files import write_csv, write_text
from neurosmc.metrics.paired import paired_comparison

METRIC = "rms_cartesian_error"


def _mean(metrics: dict) -> tuple[float | None, float | None]:
    stat = metrics.get(METRIC) or {}
    return stat.get("mean"), stat.get("ci95")


def searched_keys(studies: list[dict]) -> list[str]:
    """The config keys the studies searched, in the order they first appear."""
    keys: list[str] = []
    for study in studies:
        keys += [k for k in study["default"]["setting"] if k not in keys]
    return keys


def shown_setting(setting: dict) -> str:
    """``lam=11.7, Ks=80.3``: each searched key by its last part, its value to 3 digits."""
    def value(v):
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    return ", ".join(f"{key.rsplit('.', 1)[-1] if not key.split('.')[-1].isdigit() else key.split('.')[-2]}="
                     f"{value(v)}" for key, v in setting.items())


def tuning_rows(studies: list[dict]) -> tuple[list[str], list[list]]:
    """Header and rows: a row per (study, default or tuned): the values of its searched keys (one
    column per key searched by any study, and all of them in one text column), its learned
    parameters, the held-out Cartesian RMS error (mean, CI half-width), diverged seeds, and for the
    tuned row the tuning seeds' best objective and the paired tuned / default ratio (geometric mean
    with a bootstrap CI) and the fraction of held-out seeds where tuned is better."""
    keys = searched_keys(studies)
    header = ["study", "setting", "values", *keys, "learned_parameters", "held_out_rms_cartesian_mean",
              "held_out_rms_cartesian_ci95", "diverged", "num_seeds", "tuning_objective", "trials", "ratio",
              "ratio_low", "ratio_high", "better_fraction"]
    table = []
    for study in studies:
        default, tuned = study["default"]["metrics"], study["tuned"]["metrics"]
        paired = paired_comparison(default[METRIC]["per_seed"], tuned[METRIC]["per_seed"])
        for which, run in (("default", study["default"]), ("tuned", study["tuned"])):
            setting, metrics = run["setting"], run["metrics"]
            mean, ci = _mean(metrics)
            line = [study["study"], which, shown_setting(setting), *[setting.get(k) for k in keys],
                    (metrics.get("network") or {}).get("learned_parameters"), mean, ci, metrics["diverged"],
                    metrics["num_seeds"]]
            if which == "tuned":
                low, high = paired["ratio_ci95"] or (None, None)
                line += [study["search"]["best_value"], study["search"]["trials"], paired["ratio"], low, high,
                         paired["better_fraction"]]
            else:
                line += [None] * 6
            table.append(line)
    return header, table


def write_tuning(directory: str | Path, studies: list[dict]) -> str:
    """tuning.csv and tuning.md in ``directory``; returns the markdown."""
    directory = Path(directory)
    header, table = tuning_rows(studies)
    write_csv(directory / "tuning.csv", header, table)

    def number(value):
        return "—" if value is None else (f"{value:.3g}" if isinstance(value, float) else str(value))

    at = {name: i for i, name in enumerate(header)}
    lines = ["# Tuned against default, on held-out seeds", "",
             "Cartesian RMS error (m) over the held-out seeds that did not diverge (mean ± 95% CI); tuning "
             "objective: the same error over the tuning seeds (Optuna's best trial); ratio: tuned / default, the "
             "geometric mean over the held-out seeds both kept, with a BCa bootstrap 95% CI; better: the "
             "fraction of those seeds where tuned is lower.", "",
             "| study | setting | values | learned | held-out RMS (m) | diverged | tuning objective "
             "(trials) | tuned / default | better |", "|---|---|---|---|---|---|---|---|---|"]
    for line in table:
        mean, ci = line[at["held_out_rms_cartesian_mean"]], line[at["held_out_rms_cartesian_ci95"]]
        held = "—" if mean is None else f"{mean:.3e}" + ("" if ci is None else f" ± {ci:.1e}")
        ratio = line[at["ratio"]]
        shown_ratio = "" if ratio is None else number(ratio) + (
            "" if line[at["ratio_low"]] is None else f" [{line[at['ratio_low']]:.3g}, {line[at['ratio_high']]:.3g}]")
        better = line[at["better_fraction"]]
        objective = line[at["tuning_objective"]]
        lines.append("| " + " | ".join([
            line[0], line[1], line[at["values"]], number(line[at["learned_parameters"]]), held,
            f"{line[at['diverged']]} of {line[at['num_seeds']]}",
            "" if objective is None else f"{objective:.3e} ({line[at['trials']]})", shown_ratio,
            "" if better is None else f"{100 * better:.0f}%"]) + " |")
    text = "\n".join(lines) + "\n"
    write_text(directory / "tuning.md", text)
    return text
