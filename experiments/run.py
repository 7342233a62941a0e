"""One configuration over B seeds (or a grid's cells): metrics.json and figures in the Hydra run
directory.

    python experiments/run.py controller=smc sim.num_seeds=8 sim.duration=2
"""

from __future__ import annotations  # noqa: I001 (startup first, below)

import startup  # noqa: F401 - first: Ctrl-C while torch and Hydra load is one line
import math

import hydra
from omegaconf import DictConfig

from lifecycle import (Interrupts, dry_run, execute, exit_if_all_diverged, exit_if_interrupted, guarded,
                                   preflight, resumed, run_and_exit, runs_of)
from neurosmc.metrics.sweep import objective


@hydra.main(version_base="1.3", config_path="../configs", config_name="run")
def main(cfg: DictConfig) -> float | None:
    """The run (or its grid); returns ``objective``'s value for a sweeper (None for a grid, a
    comparison or a dry run)."""
    with Interrupts() as interrupts:  # SIGINT / SIGTERM: stop at a sample boundary, keep what was done
        if dry_run(cfg):  # debug=dry: the resolved config, nothing run
            return None
        document = guarded(lambda: resumed(cfg) or execute(cfg, interrupts))  # resume=true: a complete job is skipped
    if document is None:  # a failed job of a multirun: the worst value for a sweeper that minimises
        return math.inf
    exit_if_interrupted(interrupts, runs_of(document))
    exit_if_all_diverged(runs_of(document))
    if len(runs_of(document)) > 1 or "cells" in document:  # a value per cell or half (the summary), no single one
        return None
    value = guarded(lambda: objective(document, cfg.objective))  # what a sweeper (Optuna's) minimises
    return math.inf if value is None else value


if __name__ == "__main__":
    preflight("run")
    run_and_exit(main)
