"""Hydra callbacks of a multirun: where a resumed sweep continues (at its start), and the sweep's
summary table and figures (at its end)."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf, read_write

from neurosmc.files import copy_results
from neurosmc.metrics.compare import write_comparisons
from neurosmc.metrics.paired import paired_sweep_rows, write_paired_sweep
from neurosmc.metrics.sweep import (
    collect_jobs,
    collect_reproductions,
    short_summary,
    write_pivot,
    write_summary,
)
from neurosmc.plots.paired import figure_paired_sweep
from neurosmc.plots.sweep import sweep_figures
from neurosmc.resume import latest_sweep
from neurosmc.run.config import override_value

log = logging.getLogger("neurosmc")


def _jobs_carry_the_scripts_modules() -> None:
    """The entry scripts' modules are files beside them, not an installed package: a launcher that
    pickles a job for another process (submitit's, locally or on a cluster's node) pickles what the
    job calls in them by value (cloudpickle's registry), as it pickles the script's own ``main``.
    (joblib's processes start with this process's ``sys.path`` and import them.)"""
    try:
        import cloudpickle
    except ImportError:  # no launcher that needs it
        return
    for name in ("startup", "lifecycle", __name__):
        if name in sys.modules:
            cloudpickle.register_pickle_by_value(sys.modules[name])


_jobs_carry_the_scripts_modules()  # Hydra imports this module when a run or sweep starts, before any job


class ResumeSweep(Callback):
    """With ``resume=true`` and no ``hydra.sweep.dir`` given: the sweep continues in the directory
    under the default one's parent (``outputs/multirun``) that the same command (config name and
    task overrides, unresolved) started or resumed last, if there is one. It is given to the
    sweeper and, as a Hydra override, to every job's config; the jobs then skip themselves where
    they are complete (``lifecycle.resumed``)."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        if not config.get("resume"):
            return
        given = OmegaConf.to_container(config.hydra.overrides.hydra, resolve=False)
        if any(str(o).startswith("hydra.sweep.dir=") for o in given):
            return  # the user's own directory: the jobs check themselves there
        root = Path(str(config.hydra.sweep.dir)).parent
        task = OmegaConf.to_container(config.hydra.overrides.task, resolve=False)
        earlier = latest_sweep(root, config.hydra.job.config_name, task)
        if earlier is None:
            log.info("resume: no earlier sweep of these overrides under %s, starting one", root)
            return
        log.info("resume: continuing the sweep in %s", earlier)
        with read_write(config.hydra):
            config.hydra.sweep.dir = str(earlier)
            config.hydra.overrides.hydra.append(f"hydra.sweep.dir={override_value(str(earlier))}")


class SweepSummary(Callback):
    """Writes summary.csv, summary.md (and pivot.md for a sweep of two keys), sweep_<param>.png and
    sweep_<param>_on_track.png (the metric and the fraction of seeds on track, one of each per
    swept numeric parameter; the second where the runs are long enough to judge the track) and
    tradeoff_chattering.png (the Cartesian RMS error against chattering, a point per job or cell),
    network_size.png (the error against the learned parameters, where networks come in sizes) to
    the sweep directory, and for a sweep of reproductions paired_summary.csv / .md / .png
    (neuro-SMC / SMC per job); with ``findings`` set, those tables and figures are copied there too
    when no job failed (a docs page's, regenerated); a failed job is a row that says so. Exits
    non-zero when a job failed."""

    def __init__(self, metric: str = "rms_cartesian_error"):
        self.metric = metric

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        rows = collect_jobs(sweep_dir)
        if not rows:
            return
        _, md = write_summary(sweep_dir, rows)
        write_pivot(sweep_dir, rows)
        sweep_figures(rows, sweep_dir, self.metric)
        reproductions = collect_reproductions(sweep_dir)
        if reproductions:  # a sweep of reproduce.py: the paired neuro-SMC / SMC ratios, a row per job
            write_paired_sweep(sweep_dir, reproductions)
            figure_paired_sweep(*paired_sweep_rows(reproductions), sweep_dir / "paired_summary.png")
        failed = [r["job"] for r in rows if r["status"].startswith("failed")]
        for problem in write_comparisons(sweep_dir, rows, config.get("comparisons")):  # the study's paired tables
            print(f"error: {problem}", file=sys.stderr)
            failed.append(problem.split(":", 1)[0])
        print(short_summary(rows), flush=True)  # the columns that vary and the headlines; summary.csv has all
        log.info("sweep summary: %s", md)
        if config.get("findings") and not failed:  # a Findings page's tables and figures, regenerated
            try:
                copies = copy_results(sweep_dir, config.findings)
            except OSError as exc:
                print(f"error: findings={config.findings}: the tables and figures were not copied there "
                      f"({exc.strerror or exc}); they are in {sweep_dir}", file=sys.stderr)
                sys.exit(1)
            log.info("tables and figures copied to %s (%d files)", config.findings, len(copies))
        elif config.get("findings"):
            log.info("findings=%s: not copied, %d jobs failed", config.findings, len(failed))
        if failed:
            print(f"error: {len(failed)} of {len(rows)} jobs failed or could not be compared "
                  f"({', '.join(failed)}); see {md}", file=sys.stderr)
            sys.exit(1)
