"""What a run gives back: :class:`Report`, its slices' metrics and recordings, which saves itself
(``metrics.json``, ``run_info.json``, the tables and figures) into a directory."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from pathlib import Path

from neurosmc.files import write_json, write_text
from neurosmc.metrics.track import on_track_seeds, track_warning
from neurosmc.paper import paper_values
from neurosmc.run.provenance import run_info
from neurosmc.run.spec import RunSpec
from neurosmc.simulation import SimulationResult
from neurosmc.trajectories import JointReference


@dataclasses.dataclass(frozen=True)
class SliceReport:
    """One slice's run: ``label`` (``smc``, ``nsmc``, ``cell3``, the controller's name),
    ``values`` (a grid cell's swept values, else empty), ``metrics`` (its metrics document, as
    ``metrics.json`` holds a run's), ``recording`` (its recorded seed's trajectories, None where
    none was recorded)."""

    label: str
    values: Mapping[str, object]
    metrics: dict
    recording: dict | None


@dataclasses.dataclass(frozen=True)
class Report:
    """A finished (or interrupted) run: its spec (with the reference it ran), a report per slice
    in batch order, and the joint simulation's result."""

    spec: RunSpec
    slices: tuple[SliceReport, ...]
    result: SimulationResult

    def __getitem__(self, label: str) -> SliceReport:
        for part in self.slices:
            if part.label == label:
                return part
        raise KeyError(f"no slice {label!r}; this run's: {', '.join(s.label for s in self.slices)}")

    @property
    def reference(self) -> JointReference:
        return self.spec.reference

    @property
    def interrupted(self) -> bool:
        """Whether a stop request ended the run early (its metrics are of the samples done)."""
        return bool(self.result.interrupted)

    @property
    def execution(self) -> dict:
        """How the batch executed (the path, threads, build seconds): the same for every slice."""
        return self.slices[0].metrics["execution"]

    def document(self) -> dict:
        """The metrics document ``metrics.json`` holds: a run's metrics with its controller's name;
        a comparison's ``smc``, ``nsmc``, ``paired`` (per-seed ratios and tests) and ``paper``; a
        grid's cells."""
        spec = self.spec
        if spec.layout == "comparison":
            smc, nsmc = self["smc"].metrics, self["nsmc"].metrics
            return {"smc": smc, "nsmc": nsmc, "paired": self.paired, "paper": paper_values()}
        if spec.layout == "grid":
            grid = spec.grid
            cells = [{"cell": grid.first + c, "values": dict(part.values), **part.metrics}
                     for c, part in enumerate(self.slices)]  # numbered as in the whole grid (a shard's too)
            shard = {"shard": {"index": grid.shard_of[0], "count": grid.shard_of[1], "first_cell": grid.first}}
            return {"controller": spec.label,
                    "grid": {k: [cell[i] for cell in grid.cells] for i, k in enumerate(grid.keys)},
                    **(shard if grid.shard_of[1] > 1 else {}),
                    "num_cells": len(grid), "seeds_per_cell": len(spec.seeds),
                    "cell_of_seed": grid.cell_of_seeds(len(spec.seeds)), "wall_time_s": self.result.wall_time_s,
                    "execution": self.execution, "cells": cells}
        return {"controller": spec.label, **self.slices[0].metrics}

    def runs(self) -> list[dict]:
        """Every slice's metrics document (what a check over all of them reads)."""
        return [part.metrics for part in self.slices]

    @functools.cached_property
    def paired(self) -> list[dict]:
        """A comparison's paired rows (:func:`~neurosmc.metrics.paired.paired_tables`: per-seed
        ratios with bootstrap CIs, signed-rank tests)."""
        from neurosmc.metrics.paired import paired_tables

        return paired_tables(self["smc"].metrics, self["nsmc"].metrics)

    def tables(self) -> str:
        """A comparison's Tables 1 and 2 beside the paper's, then its paired comparison."""
        from neurosmc.metrics.paired import paired_markdown
        from neurosmc.metrics.tables import comparison_tables

        return comparison_tables(self["smc"].metrics, self["nsmc"].metrics) + "\n" + paired_markdown(self.paired)

    def summary_line(self) -> str:
        """One line of what a single run or a grid measured."""
        if self.spec.layout == "grid":
            diverged = sum(part.metrics["diverged"] for part in self.slices)
            return (f"grid of {len(self.slices)} cells: diverged {diverged}/{len(self.slices) * len(self.spec.seeds)} "
                    f"seeds, {self.result.wall_time_s:.1f} s wall")
        doc = self.slices[0].metrics
        rms = doc["rms_joint_error"]["mean"]
        shown = [f"{x:.3g}" if x is not None else "n/a" for x in rms] if isinstance(rms, list) else "n/a"
        kept = on_track_seeds(doc["track"])
        on_track = "" if kept is None else f", on track {kept}/{doc['num_seeds']}"
        return (f"RMS joint error {shown} rad, diverged {doc['diverged']}/{doc['num_seeds']}{on_track}, "
                f"{doc['wall_time_s']:.1f} s wall")

    def warnings(self) -> list[str]:
        """A ``warning:`` line for each slice that lost seeds (diverged or off track)."""
        names = {"smc": "SMC", "nsmc": "neuro-SMC"}
        out = []
        for part in self.slices:
            label = ""
            if self.spec.layout == "comparison":
                label = names[part.label]
            elif self.spec.layout == "grid":
                values = ", ".join(f"{k}={v}" for k, v in part.values.items())
                label = f"{part.label.replace('cell', 'cell ')} ({values})"
            message = track_warning(part.metrics["track"], label) if "track" in part.metrics else None
            if message:
                out.append(message)
        return out

    def save(self, out_dir: str | Path, loggers: Mapping[str, object] | None = None,
             hparams: Mapping[str, str] | None = None, argv: Sequence[str] | None = None) -> dict[str, Path]:
        """Write the run into ``out_dir``: ``metrics.json`` first (a run stopped while drawing keeps
        its numbers), the tables, the figures (``spec.figures``; not for an interrupted run), the
        loggers' figures and HParams (``loggers``: the ones that observed the run, by slice label,
        closed here; a grid's cells each get a session of their own from ``spec.logger``, made
        here, so a grid saved without a run's ``out_dir`` logs them too), and
        ``run_info.json`` last (a directory without it holds an unfinished run). ``hparams``: more
        values for TensorBoard's HParams (a sweep's overrides); ``argv``: the command line recorded.
        Returns {name: path} of the figures."""
        from neurosmc.run import saving

        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        loggers = dict(loggers or {})
        try:
            document = self.document()
            write_json(out_dir / "metrics.json", document)
            figures = saving.SAVERS[self.spec.layout](self, out_dir, loggers, dict(hparams or {}))
        finally:
            for logger in loggers.values():
                if logger is not None:
                    logger.close()
        write_json(out_dir / "run_info.json", run_info(self.spec.config, list(self.spec.seeds), self.execution,
                                                      None if argv is None else list(argv)))
        return figures

    def write_tables(self, out_dir: Path) -> None:
        """A comparison's tables.md (Tables 1 and 2), paired.md and paired.csv."""
        from neurosmc.metrics.paired import write_paired
        from neurosmc.metrics.tables import comparison_tables

        write_text(out_dir / "tables.md", comparison_tables(self["smc"].metrics, self["nsmc"].metrics))
        write_paired(out_dir, self.paired)


def headline_metrics(document: dict) -> dict[str, float | None]:
    """The final numbers a sweep compares, flat (mean over seeds): TensorBoard's HParams metrics."""
    out = {"final/diverged": float(document["diverged"])}
    for key in ("diverged_fraction", "on_track_fraction"):
        if (document.get("track") or {}).get(key) is not None:
            out[f"final/{key}"] = document["track"][key]
    for key in ("rms_cartesian_error", "max_cartesian_error"):
        if key in document:
            out[f"final/{key}"] = document[key]["mean"]
    for j, value in enumerate(document["rms_joint_error"]["mean"] or []):
        out[f"final/rms_joint_error/joint{j + 1}"] = value
    return out
