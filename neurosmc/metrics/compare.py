"""Two jobs or cells of a sweep compared seed by seed on the seeds both ran: the paired table of
:mod:`neurosmc.metrics.paired` (ratios with bootstrap intervals, signed-rank tests) for the errors
and the chattering, its p-values adjusted for the table's many rows by Holm's method
(``statsmodels.stats.multitest``).

A row of a sweep (:func:`~neurosmc.metrics.sweep.collect_jobs`) is picked by a *selector*: its job
label (``3``, a grid's cell ``3.2``, a reproduction's half ``0.nsmc``) or ``key=value`` pairs
separated by commas that its overrides (a grid cell's values among them) must all hold, numbers
compared as numbers (``controller.Ks=20`` picks the cell of Ks 20.0). A selector that picks no row
or several is an error naming what it could have meant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from neurosmc.files import write_csv, write_text
from neurosmc.metrics.paired import PAIRED_HEADER, paired_markdown, paired_tables


class SelectionError(ValueError):
    """A selector that picks no row, or more than one."""


def _same(given: str, value: str | None) -> bool:
    if value is None:
        return False
    if given == value:
        return True
    try:
        return math.isclose(float(given), float(value), rel_tol=1e-12, abs_tol=0.0)
    except ValueError:
        return False


def _described(row: dict, keys=None) -> str:
    shown = ", ".join(f"{k}={v}" for k, v in row["overrides"].items() if keys is None or k in keys)
    return f"{row['job']} ({shown})" if shown else str(row["job"])


def select(rows: list[dict], selector: str) -> dict:
    """The one row ``selector`` picks (see the module docstring); :class:`SelectionError` otherwise."""
    selector = selector.strip()
    by_label = [r for r in rows if str(r["job"]) == selector]
    if by_label:
        return by_label[0]
    pairs = [p.strip() for p in selector.split(",") if p.strip()]
    if not pairs or not all("=" in p for p in pairs):
        raise SelectionError(f"{selector!r} is neither a job of the sweep ({', '.join(str(r['job']) for r in rows)}) "
                             "nor key=value pairs")
    wanted = [p.partition("=")[::2] for p in pairs]
    picked = [r for r in rows if all(_same(v.strip(), r["overrides"].get(k.strip().lstrip("+~"))) for k, v in wanted)]
    if len(picked) == 1:
        return picked[0]
    if not picked:
        keys = sorted({k for r in rows for k in r["overrides"] if k != "comparisons"})
        raise SelectionError(f"{selector!r} picks no job of the sweep; its keys: {', '.join(keys)}")
    from neurosmc.metrics.sweep import swept_keys

    keys = swept_keys(rows)
    raise SelectionError(f"{selector!r} picks {len(picked)} jobs: " + "; ".join(_described(r, keys) for r in picked[:6])
                         + ("; ..." if len(picked) > 6 else "") + " (add a key=value to tell them apart)")


def comparison_metrics(metrics: dict) -> tuple[tuple[str, int | None, str], ...]:
    """(metric, joint index or None, label) of a comparison for a run of ``metrics``'s joints: the
    Cartesian RMS and max errors, the last lap's Cartesian RMS error (where the run had one), each
    joint's RMS error and chattering, and the applied torque's chattering where the run had
    actuators."""
    joints = len(metrics["rms_joint_error"]["per_seed"][0] or []) if metrics["rms_joint_error"]["per_seed"] else 0
    joints = joints or len(metrics["rms_joint_error"]["mean"] or [])
    out = [("rms_cartesian_error", None, "Cartesian RMS error (m)"),
           ("max_cartesian_error", None, "Cartesian max error (m)")]
    if "steady_rms_cartesian_error" in metrics:
        out.append(("steady_rms_cartesian_error", None, "last lap's Cartesian RMS error (m)"))
    out += [("rms_joint_error", j, f"joint {j + 1} RMS error (rad)") for j in range(joints)]
    out += [("chattering", j, f"joint {j + 1} chattering (N·m a sample)") for j in range(joints)]
    if "applied_chattering" in metrics:
        out += [("applied_chattering", j, f"joint {j + 1} applied chattering (N·m a sample)") for j in range(joints)]
    return tuple(out)


def _on_seeds(metrics: dict, seeds: list[int] | None, common: list[int]) -> dict:
    """``metrics`` with every per-seed list cut to the seeds of ``common``, in that order."""
    if seeds is None:
        return metrics
    index = {s: i for i, s in enumerate(seeds)}
    out = dict(metrics)
    for key, stat in metrics.items():
        if isinstance(stat, dict) and isinstance(stat.get("per_seed"), list) and len(stat["per_seed"]) == len(seeds):
            out[key] = {**stat, "per_seed": [stat["per_seed"][index[s]] for s in common]}
    return out


def common_seeds(a: dict, b: dict) -> list[int] | None:
    """The seed values both rows ran, in a's order (None where a row's seeds are unknown: then
    both must have run as many seeds, compared in their order)."""
    if a.get("seeds") is None or b.get("seeds") is None:
        if len(a["metrics"]["rms_cartesian_error"]["per_seed"]) != len(b["metrics"]["rms_cartesian_error"]["per_seed"]):
            raise SelectionError(f"jobs {a['job']} and {b['job']}: their seeds are unknown and their numbers differ")
        return None
    shared = set(b["seeds"])
    return [s for s in a["seeds"] if s in shared]


def compare(a: dict, b: dict, names: tuple[str, str]) -> tuple[list[dict], int]:
    """The paired rows of ``b`` against ``a`` (two rows of a sweep, each with ``metrics`` and
    ``seeds``) on their common seeds, each with ``holm_p`` beside ``signed_rank_p``; and the
    number of common seeds. :class:`SelectionError` where a row failed or they share no seed."""
    for row in (a, b):
        if row.get("metrics") is None:
            raise SelectionError(f"job {row['job']} has no metrics ({row['status']})")
    common = common_seeds(a, b)
    if common is not None and not common:
        raise SelectionError(f"jobs {a['job']} and {b['job']} ran no seed in common ({a['seeds'][:1]}... and "
                             f"{b['seeds'][:1]}...)")
    ma = _on_seeds(a["metrics"], a.get("seeds"), common or [])
    mb = _on_seeds(b["metrics"], b.get("seeds"), common or [])
    rows = paired_tables(ma, mb, names, metrics=comparison_metrics(ma))  # with holm_p over its rows
    return rows, len(common) if common is not None else len(ma["rms_cartesian_error"]["per_seed"])


def write_comparison(directory: str | Path, name: str, a: dict, b: dict, names: tuple[str, str],
                     keys: Sequence[str] | None = None) -> str:
    """compare_<name>.csv and compare_<name>.md in ``directory``: :func:`compare` of the two rows,
    what each is (its job and its values of ``keys``, the sweep's varying overrides; all where None)
    and how many seeds they share; returns the markdown."""
    rows, seeds = compare(a, b, names)
    header = [h.format(*names) for h in PAIRED_HEADER]
    write_csv(Path(directory) / f"compare_{name}.csv", header, [[row[h] for h in header] for row in rows])
    text = (f"# {names[1]} against {names[0]}\n\n{names[0]}: job {_described(a, keys)}. {names[1]}: job "
            f"{_described(b, keys)}. "
            f"{seeds} seeds in common.\n\n" + paired_markdown(rows, names))
    write_text(Path(directory) / f"compare_{name}.md", text)
    return text


def write_comparisons(directory: str | Path, rows: list[dict], specs) -> list[str]:
    """A study's ``comparisons`` (each ``{name, a, b, names}``, a mapping) of the sweep's ``rows``,
    written by :func:`write_comparison` into ``directory``; returns one line per comparison that
    could not be made (its selectors pick no row or several, a row failed), naming it."""
    from neurosmc.metrics.sweep import swept_keys

    keys, problems = swept_keys(rows), []
    for spec in specs or []:
        names = tuple(spec["names"]) if spec.get("names") else (spec["a"], spec["b"])
        try:
            write_comparison(directory, spec["name"], select(rows, spec["a"]), select(rows, spec["b"]), names, keys)
        except SelectionError as exc:
            problems.append(f"comparisons {spec['name']}: {exc}")
    return problems
