"""Hydra callback: at the end of a multirun, the sweep's summary table and figures."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from neurosmc.metrics.sweep import collect_jobs, write_summary
from neurosmc.plots.sweep import figure_sweep, numeric_swept_keys

log = logging.getLogger("neurosmc")


class SweepSummary(Callback):
    """Writes summary.csv, summary.md and sweep_<param>.png (one per swept numeric parameter) to
    the sweep directory; a failed job is a row that says so. Exits non-zero when a job failed."""

    def __init__(self, metric: str = "rms_cartesian_error"):
        self.metric = metric

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        rows = collect_jobs(sweep_dir)
        if not rows:
            return
        _, md = write_summary(sweep_dir, rows)
        for param in numeric_swept_keys(rows):
            figure_sweep(rows, param, sweep_dir / f"sweep_{param.replace('/', '_')}.png", self.metric)
        failed = [r["job"] for r in rows if r["status"].startswith("failed")]
        log.info("sweep summary: %s", md)
        if failed:
            print(f"error: {len(failed)} of {len(rows)} jobs failed (jobs {', '.join(failed)}); see {md}",
                  file=sys.stderr)
            sys.exit(1)
