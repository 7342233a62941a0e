"""The summary of a sweep: one row per job of a Hydra multirun directory.

Reads what each job left in its directory (``.hydra/overrides.yaml``, ``metrics.json`` or
``error.txt``); writes ``summary.csv`` and ``summary.md`` (and ``pivot.md`` for a sweep of two keys).
No Hydra import: plain files in, files out.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from neurosmc.files import write_csv, write_text
from neurosmc.metrics.track import track_status

HEADLINES = ("rms_cartesian_error", "max_cartesian_error")
# the stability monitors' run-level numbers a summary shows: min k_m − ‖Δ‖∞ (negative where eq. 16, 19
# or 39 failed) and the fraction of samples with sᵀṡ < 0
STABILITY_COLUMNS = ("stability_margin", "sliding_condition_fraction")
# the learned weights' norm ‖w‖ (does it drift?): where the last lap starts, at the end, its max
WEIGHT_COLUMNS = ("steady_start_weight_norm", "final_weight_norm", "max_weight_norm")


def _overrides(job_dir: Path) -> dict[str, str]:
    path = job_dir / ".hydra" / "overrides.yaml"
    out = {}
    for line in path.read_text().splitlines():  # a YAML list of "- key=value"
        item = line.strip()
        if item.startswith("- "):
            key, _, value = item[2:].strip().strip("'\"").partition("=")
            out[key.lstrip("+~")] = value
    return out


def _seeds(job_dir: Path) -> list[int] | None:
    """The seed values the job ran (``seed`` .. ``seed + sim.num_seeds - 1``, from its resolved
    ``.hydra/config.yaml``), None where they cannot be read."""
    from omegaconf import OmegaConf

    try:
        cfg = OmegaConf.load(job_dir / ".hydra" / "config.yaml")
        return list(range(int(OmegaConf.select(cfg, "seed")), int(OmegaConf.select(cfg, "seed"))
                          + int(OmegaConf.select(cfg, "sim.num_seeds"))))
    except Exception:  # no config, or one whose seeds are not plain numbers
        return None


def _job_dirs(sweep_dir: str | Path) -> list[Path]:
    """The job directories of a sweep (those with Hydra's overrides.yaml), by job number."""
    dirs = [p for p in Path(sweep_dir).iterdir() if p.is_dir() and (p / ".hydra" / "overrides.yaml").is_file()]
    return sorted(dirs, key=lambda p: (not p.name.isdigit(), int(p.name) if p.name.isdigit() else p.name))


def collect_reproductions(sweep_dir: str | Path) -> list[dict]:
    """The jobs of a sweep that were reproductions (their metrics.json has a paired comparison),
    as ``{"job", "overrides", "document"}``, by job number; failed jobs are left out (the summary
    names them)."""
    out = []
    for job_dir in _job_dirs(sweep_dir):
        metrics = job_dir / "metrics.json"
        if metrics.is_file():
            document = json.loads(metrics.read_text())
            if "paired" in document:
                out.append({"job": job_dir.name, "overrides": _overrides(job_dir), "document": document})
    return out


SHARD_KEYS = ("grid_shard", "grid_shards")  # a grid's shards: jobs of one grid, merged by their cells


def _shard_groups(job_dirs: list[Path]) -> dict[str, str]:
    """The first job of the shards of each grid: by job, the job whose number labels its grid's
    cells (the jobs that differ only by ``grid_shard`` are one grid)."""
    first: dict[tuple, str] = {}
    out = {}
    for job_dir in job_dirs:
        overrides = _overrides(job_dir)
        if "grid_shard" in overrides:
            key = tuple(sorted((k, v) for k, v in overrides.items() if k != "grid_shard"))
            out[job_dir.name] = first.setdefault(key, job_dir.name)
    return out


def collect_jobs(sweep_dir: str | Path) -> list[dict]:
    """One dict per job directory (sorted by job number): job, status, overrides, metrics; a job
    that ran a grid gives one per cell (job ``<job>.<cell>``, the cell's values among its overrides),
    a reproduction one per half (``<job>.smc``, ``<job>.nsmc``: override ``half``); each with the
    seed values it ran (``seeds``, None where unknown). The shards of one grid (``grid_shard``) are
    merged: their cells are rows ``<first shard's job>.<cell>`` in the order of the whole grid, as
    one job that ran it all would give them."""
    rows, order = [], {}
    job_dirs = _job_dirs(sweep_dir)
    groups = _shard_groups(job_dirs)
    for job_dir in job_dirs:
        metrics, error = job_dir / "metrics.json", job_dir / "error.txt"
        first = len(rows)
        if error.is_file():  # failed, even where it wrote metrics first (a crash after them, a cancelled job's)
            rows.append({"job": job_dir.name, "overrides": _overrides(job_dir),
                         "status": f"failed: {error.read_text().strip()}", "metrics": None})
        elif metrics.is_file():
            document = json.loads(metrics.read_text())
            overrides = _overrides(job_dir)
            if "cells" in document:  # a job that ran a grid: a row per cell, its values as overrides
                overrides.pop("grid", None)
                label = groups.get(job_dir.name, job_dir.name)
                for key in SHARD_KEYS if job_dir.name in groups else ():
                    overrides.pop(key, None)
                rows.extend(job_row(f"{label}.{cell['cell']}",
                                    {**overrides, **{k: str(v) for k, v in cell["values"].items()}}, cell)
                            for cell in document["cells"])
            elif "smc" in document and "nsmc" in document:  # a reproduction: a row per half
                rows.extend(job_row(f"{job_dir.name}.{half}", {**overrides, "half": half}, document[half])
                            for half in ("smc", "nsmc"))
            else:
                rows.append(job_row(job_dir.name, overrides, document))
        else:
            rows.append({"job": job_dir.name, "overrides": _overrides(job_dir),
                         "status": "failed: no metrics.json (crashed or still running)", "metrics": None})
        seeds = _seeds(job_dir)
        merged = job_dir.name in groups and rows[first:] and rows[first]["metrics"] is not None
        for i, row in enumerate(rows[first:]):
            row["seeds"] = seeds
            order[id(row)] = (groups[job_dir.name], _cell(row)) if merged else (job_dir.name, i)
    place: dict[str, int] = {}  # the merged shards' rows together at their first job's place, by cell
    for i, row in enumerate(rows):
        place.setdefault(order[id(row)][0], i)
    return sorted(rows, key=lambda r: (place[order[id(r)][0]], order[id(r)][1]))


def _cell(row: dict) -> int:
    return int(row["job"].rpartition(".")[2])


def job_row(job: str, overrides: dict[str, str], metrics: dict) -> dict:
    """A summary row of a job (or a grid's cell) that wrote ``metrics``: its status from its track
    (``all seeds diverged`` where none is left)."""
    status = track_status(metrics.get("track"))
    if metrics.get("diverged") == metrics.get("num_seeds"):
        status = "all seeds diverged"
    if metrics.get("interrupted"):  # a signal stopped it: the numbers are of the samples done only
        status = (f"failed: interrupted after {metrics.get('samples_done')} samples; resume=true runs it again")
    return {"job": job, "overrides": overrides, "status": status, "metrics": metrics}


def swept_keys(rows: list[dict]) -> list[str]:
    """Override keys whose value differs between jobs, in first-seen order."""
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row["overrides"] if k not in keys)
    return [k for k in keys if len({r["overrides"].get(k) for r in rows}) > 1]


def _headline_columns(rows: list[dict]) -> list[tuple[str, str, int | None]]:
    """(column name, metric key, joint index or None) for the metrics present."""
    cols = [(key, key, None) for key in (*HEADLINES, "steady_rms_cartesian_error")  # the last lap's beside the run's
            if any(r["metrics"] and key in r["metrics"] for r in rows)]
    joints = max((len(r["metrics"]["rms_joint_error"]["mean"] or []) for r in rows if r["metrics"]), default=0)
    cols += [(f"rms_joint_error_{j + 1}", "rms_joint_error", j) for j in range(joints)]
    if any(r["metrics"] and "chattering" in r["metrics"] for r in rows):  # the mean |τ_k − τ_{k−1}|, per joint
        cols += [(f"chattering_{j + 1}", "chattering", j) for j in range(joints)]
    if any(r["metrics"] and "applied_chattering" in r["metrics"] for r in rows):  # the motors' |τ_a,k − τ_a,k−1|
        cols += [(f"applied_chattering_{j + 1}", "applied_chattering", j) for j in range(joints)]
    if any(r["metrics"] and "max_abs_torque" in r["metrics"] for r in rows):  # the peak |τ|, per joint
        cols += [(f"max_abs_torque_{j + 1}", "max_abs_torque", j) for j in range(joints)]
    if any(r["metrics"] and "final_abs_compensation" in r["metrics"] for r in rows):  # |q_n| at the end, per joint
        cols += [(f"final_abs_compensation_{j + 1}", "final_abs_compensation", j) for j in range(joints)]
    cols += [(key, key, None) for key in WEIGHT_COLUMNS if any(r["metrics"] and key in r["metrics"] for r in rows)]
    cols += [(key, key, None) for key in STABILITY_COLUMNS if any(r["metrics"] and key in r["metrics"] for r in rows)]
    if any(r["metrics"] and "switching_band" in r["metrics"] for r in rows):  # Ks·dt/min M_ii (rad/s), per joint
        cols += [(f"switching_band_{j + 1}", "switching_band", j) for j in range(joints)]
    if any(r["metrics"] and "band_number" in r["metrics"] for r in rows):  # Ks·dt/(φ·M_ii) against 2, per joint
        cols += [(f"band_number_{j + 1}", "band_number", j) for j in range(joints)]
    return cols


def _learned_parameters(metrics: dict | None) -> int | None:
    return ((metrics or {}).get("network") or {}).get("learned_parameters")


def _value(metrics: dict | None, key: str, index: int | None, field: str):
    if not metrics or key not in metrics:
        return None
    value = metrics[key][field]
    if index is not None and value is not None:
        value = value[index]
    return value


def _fraction(metrics: dict | None, key: str) -> float | None:
    track = (metrics or {}).get("track") or {}
    return track.get(key)


def on_track_interval(metrics: dict | None) -> tuple[float | None, float | None]:
    """The 95% Clopper–Pearson interval of the fraction of seeds on track (``scipy.stats.binomtest``),
    (None, None) where the run did not judge the track."""
    from scipy import stats

    fraction = _fraction(metrics, "on_track_fraction")
    if fraction is None or not metrics.get("num_seeds"):
        return None, None
    seeds = int(metrics["num_seeds"])
    interval = stats.binomtest(round(fraction * seeds), seeds).proportion_ci(confidence_level=0.95)
    return float(interval.low), float(interval.high)


def summary_table(rows: list[dict]) -> tuple[list[str], list[list]]:
    """Header and rows: job, the swept overrides, the fractions of seeds diverged and on track
    (of all seeds; the errors are over those that did not diverge) with the on-track fraction's
    binomial 95% interval (:func:`on_track_interval`), each headline metric's mean
    and ci95, diverged, status; the parameters one seed's network learns where a row has a network."""
    keys = swept_keys(rows)
    cols = _headline_columns(rows)
    networks = any(_learned_parameters(r["metrics"]) for r in rows)
    header = ["job", *keys, *(["learned_parameters"] if networks else []), "diverged_fraction", "on_track_fraction",
              "on_track_low", "on_track_high"]
    for name, _, _ in cols:
        header += [f"{name}_mean", f"{name}_ci95"]
    header += ["diverged", "num_seeds", "status"]
    table = []
    for row in rows:
        m = row["metrics"]
        line = [row["job"], *(row["overrides"].get(k) for k in keys),
                *([_learned_parameters(m)] if networks else []), _fraction(m, "diverged_fraction"),
                _fraction(m, "on_track_fraction"), *on_track_interval(m)]
        for _, key, index in cols:
            line += [_value(m, key, index, "mean"), _value(m, key, index, "ci95")]
        line += [m["diverged"] if m else None, m["num_seeds"] if m else None, row["status"]]
        table.append(line)
    return header, table


def write_summary(sweep_dir: str | Path, rows: list[dict], rows_are: str = "jobs") -> tuple[Path, Path]:
    """summary.csv and summary.md in the sweep directory (``rows_are``: what a row is, ``jobs`` of a
    multirun or ``cells`` of a grid); returns their paths."""
    sweep_dir = Path(sweep_dir)
    header, table = summary_table(rows)
    write_csv(sweep_dir / "summary.csv", header, table)

    def cell(v):
        if v is None:
            return "—"
        return f"{v:.3e}" if isinstance(v, float) else str(v)

    failed = sum(1 for r in rows if r["status"].startswith("failed"))
    lines = [f"# Sweep summary: {len(rows)} {rows_are}, {failed} failed", "",
             "Metrics: mean over the seeds that did not diverge and the 95% CI half-width; errors in m "
             "(Cartesian) and rad (joints). diverged_fraction and on_track_fraction are of all seeds (on track: "
             "the joint error stayed under metrics.on_track_threshold from metrics.settle_time on); on_track_low "
             "and on_track_high: the fraction's 95% Clopper-Pearson interval.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in line) + " |" for line in table]
    write_text(sweep_dir / "summary.md", "\n".join(lines) + "\n")
    return sweep_dir / "summary.csv", sweep_dir / "summary.md"


def short_summary(rows: list[dict], width: int = 28) -> str:
    """The sweep's summary as a short plain-text table for the terminal: a row per job or cell with
    the overrides that vary (each value cut to ``width`` characters), seeds on track, the Cartesian
    RMS error (mm, ± its 95% CI half-width), the max error (mm), the chattering (N·m a sample,
    mean over the joints) and a status only where the row is not fully on track; summary.csv has
    every column."""
    keys = swept_keys(rows)

    def cut(value) -> str:
        text = "—" if value is None else str(value)
        if len(text) > 7:  # a number a sampler drew (11.701414134690253): four significant digits
            try:
                text = f"{float(text):.4g}"
            except ValueError:
                pass
        return text if len(text) <= width else text[: width - 1] + "…"

    def mm(m, key, field="mean"):
        value = _value(m, key, None, field)
        return None if value is None else 1e3 * value

    header = ["job", *keys, "on track", "RMS (mm)", "max (mm)", "chattering"]
    table = []
    for row in rows:
        m = row["metrics"]
        if m is None:
            table.append([row["job"], *(cut(row["overrides"].get(k)) for k in keys), "—", "—", "—", "—", row["status"]])
            continue
        on_track = _fraction(m, "on_track_fraction")
        seeds = m["num_seeds"]
        rms, ci, peak = mm(m, "rms_cartesian_error"), mm(m, "rms_cartesian_error", "ci95"), mm(m, "max_cartesian_error")
        chatter = (m.get("chattering") or {}).get("mean")
        chatter = None if not chatter or None in chatter else sum(chatter) / len(chatter)
        status = "" if row["status"] == "ok" else row["status"]
        table.append([row["job"], *(cut(row["overrides"].get(k)) for k in keys),
                      "—" if on_track is None else f"{round(on_track * seeds)}/{seeds}",
                      "—" if rms is None else f"{rms:.3g}" + ("" if not ci else f" ± {ci:.2g}"),
                      "—" if peak is None else f"{peak:.3g}", "—" if chatter is None else f"{chatter:.3g}", status])
    if any(line[-1] for line in table):
        header.append("status")
    else:
        table = [line[:-1] for line in table]
    widths = [max(len(str(x)) for x in column) for column in zip(header, *table, strict=False)]
    lines = ["  ".join(str(x).ljust(w) for x, w in zip(line, widths, strict=False)).rstrip()
             for line in [header, *table]]
    return f"Sweep summary ({len(rows)} rows; every column in summary.csv):\n" + "\n".join(lines)


def pivot_note(metrics: dict) -> str:
    """What a pivot cell adds to its number: the seeds lost (diverged) where any were, else the
    seeds on track where not all were (``""`` where every seed tracked)."""
    lost, seeds = metrics.get("diverged") or 0, metrics["num_seeds"]
    if lost:
        return f"{lost} of {seeds} lost"
    fraction = ((metrics.get("track") or {}).get("on_track_fraction"))
    if fraction is not None and fraction < 1:
        return f"{round(fraction * seeds)} of {seeds} on track"
    return ""


def _pivot_cell(metrics: dict | None, key: str, scale: float) -> str:
    """A pivot cell: ``key``'s mean (over the joints for a joint metric) times ``scale``, 3 digits,
    and :func:`pivot_note`; ``failed`` or ``all lost`` where there is no number."""
    if metrics is None:
        return "failed"
    value = mean_over_joints(metrics, key)
    if value is None:
        return "all lost" if metrics.get("diverged") == metrics.get("num_seeds") else "—"
    note = pivot_note(metrics)
    return f"{scale * value:.3g}" + (f" ({note})" if note else "")


PIVOTS = (("rms_cartesian_error", 1e3, "Cartesian RMS error (mm)"),
          ("chattering", 1.0, "chattering: the mean |τ(k) − τ(k−1)| (N·m), averaged over the joints"))


def write_pivot(sweep_dir: str | Path, rows: list[dict]) -> Path | None:
    """pivot.md in the sweep directory for a sweep of exactly two keys, every job one value of each:
    the first key's values down, the second's across, a table per headline (:data:`PIVOTS`: the
    Cartesian RMS error and the chattering, each the mean over the seeds kept, the seeds lost
    said); None (nothing written) for any other sweep."""
    keys = swept_keys(rows)
    if len(keys) != 2 or any(k not in r["overrides"] for r in rows for k in keys):
        return None
    down, across = ([r["overrides"][k] for r in rows] for k in keys)
    down, across = list(dict.fromkeys(down)), list(dict.fromkeys(across))
    cells = {(r["overrides"][keys[0]], r["overrides"][keys[1]]): r["metrics"] for r in rows}
    lines = [f"# {keys[0]} against {keys[1]}", ""]
    for key, scale, title in PIVOTS:
        if not any(r["metrics"] and key in r["metrics"] for r in rows):
            continue
        lines += [f"{title}, the mean over the seeds that did not diverge (a seed is on track when its joint error "
                  "stays under metrics.on_track_threshold from metrics.settle_time on):", "",
                  "| " + " | ".join([keys[0], *across]) + " |", "|" + "---|" * (len(across) + 1)]
        lines += ["| " + " | ".join([value, *(_pivot_cell(cells[(value, other)], key, scale)
                                            if (value, other) in cells else "—" for other in across)]) + " |"
                  for value in down]
        lines.append("")
    path = Path(sweep_dir) / "pivot.md"
    write_text(path, "\n".join(lines))
    return path


def objective(document: dict | None, metric: str = "rms_cartesian_error") -> float:
    """What a run returns to a sweeper that minimises: ``metric``'s mean over the seeds (a per-joint
    metric's over the joints too); ``inf`` where the run failed (``document`` None) or lost a seed,
    so a setting that keeps most seeds cannot win on the ones it kept. A ``ValueError`` names the
    metrics there are when ``metric`` is none of them."""
    if document is None:
        return math.inf
    if metric not in document or not isinstance(document[metric], dict) or "mean" not in document[metric]:
        known = sorted(k for k, v in document.items() if isinstance(v, dict) and "mean" in v)
        raise ValueError(f"objective={metric!r} is not a metric of this run; one of: {', '.join(known)}")
    if document.get("diverged"):
        return math.inf
    mean = mean_over_joints(document, metric)
    return math.inf if mean is None or not math.isfinite(mean) else float(mean)


def mean_over_joints(metrics: dict | None, metric: str) -> float | None:
    """``metric``'s mean over seeds in a run's metrics, averaged over the joints where it is per
    joint; None where absent (or any joint's is)."""
    stat = (metrics or {}).get(metric)
    mean = stat.get("mean") if isinstance(stat, dict) else None
    if isinstance(mean, list):
        return None if not mean or any(v is None for v in mean) else sum(mean) / len(mean)
    return mean
