"""One configuration over B seeds: metrics.json and figures in the Hydra run directory.

    python experiments/run.py controller=smc sim.num_seeds=8 sim.duration=2
"""

from __future__ import annotations  # noqa: I001 (experiments.startup first, below)

import experiments.startup  # noqa: F401 - first: Ctrl-C while torch and Hydra load is one line
import math

import hydra
from omegaconf import DictConfig

from experiments.wiring import (
    Interrupts,
    build_controller,
    build_logger,
    dry_run,
    exit_if_all_diverged,
    exit_if_interrupted,
    grid_of,
    guarded,
    headline_metrics,
    job_overrides,
    learning_rule,
    log,
    preflight,
    prepare,
    record_every,
    resumed,
    run_dir,
    run_and_exit,
    run_info,
    warn_if_seeds_lost,
    write_json,
)
from neurosmc.experiment import run_configuration
from neurosmc.grid import run_grid
from neurosmc.metrics.sweep import job_row, objective, write_summary
from neurosmc.metrics.track import on_track_seeds
from neurosmc.plots import animate_arm, figure_compensation, figure_tracking
from neurosmc.plots.sweep import sweep_figures
from neurosmc.progress import Progress


def run(cfg: DictConfig, stop=None) -> dict:
    """Run the configuration; returns the metrics document (also written to metrics.json).
    ``stop``: asked at the loop's sample boundaries (a signal's request, :class:`Interrupts`)."""
    grid = grid_of(cfg)
    if grid is not None:
        return run_cells(cfg, grid, stop)
    out_dir = run_dir()
    parts, controller = prepare(cfg)  # built and checked before the logger writes a file
    settings, seeds = parts["settings"], parts["seeds"]
    log.info("%s on %d seeds, %.3g s at dt=%g, output %s", controller, len(seeds), settings.duration,
             settings.dt, out_dir)
    logger = build_logger(cfg, out_dir)
    try:
        output = run_configuration(
            parts["plant_for"](seeds), parts["reference"], controller, settings, parts["q0"], seeds,
            network_factory=parts["network_factory"], learning=parts["learning"],
            record_every=record_every(cfg, settings.num_samples), observers=[logger] if logger else [],
            progress=Progress(type(controller).__name__, settings.duration), metrics=parts["metrics"](),
            stop=stop,
        )
        document = {"controller": cfg.controller._target_.rsplit(".", 1)[-1], **output.metrics}
        write_json(out_dir / "metrics.json", document)  # before the figures: a finished run keeps its numbers
        figures = {}
        if cfg.figures and not output.result.interrupted:  # a stopped run exits at once, its metrics written
            figures["tracking"] = figure_tracking(output.recording, f"{document['controller']} (seed {seeds[0]})",
                                                  out_dir / "tracking.png")
            if "q_n" in output.recording:
                figures["compensation"] = figure_compensation(output.recording, out_dir / "compensation.png")
            if cfg.animation:
                animate_arm(parts["robot"], [(f"{document['controller']} (seed {seeds[0]})", output.recording)],
                            out_dir / "arm.gif")
        if logger is not None:
            logger.log_figures(figures)
            logger.log_hparams({"controller": document["controller"], "num_seeds": len(seeds), **job_overrides()},
                               headline_metrics(document))
    finally:
        if logger is not None:
            logger.close()
    write_json(out_dir / "run_info.json", run_info(cfg, seeds, document["execution"]))  # last: the run is complete
    if output.result.interrupted:  # no result line that reads like a finished run: the caller says it stopped
        return document
    rms = document["rms_joint_error"]["mean"]
    shown = [f"{x:.3g}" if x is not None else "n/a" for x in rms] if isinstance(rms, list) else "n/a"
    kept = on_track_seeds(document["track"])
    on_track = "" if kept is None else f", on track {kept}/{document['num_seeds']}"
    log.info("RMS joint error %s rad, diverged %d/%d%s, %.1f s wall", shown, document["diverged"],
             document["num_seeds"], on_track, document["wall_time_s"])
    warn_if_seeds_lost(document)
    return document


def run_cells(cfg: DictConfig, grid, stop=None) -> dict:
    """Every cell of ``grid`` on the configured seeds, as one batch: metrics.json (every cell's
    metrics, the grid, the cell of each seed), summary.csv / summary.md (a row per cell, as a
    multirun writes), sweep_<key>.png for each key and each cell as a session of TensorBoard's
    HParams dashboard (tensorboard/cell<c>)."""
    out_dir = run_dir()
    parts, _ = prepare(cfg)  # the configuration itself built and checked (one seed, the config's numbers)
    settings, seeds = parts["settings"], parts["seeds"]
    n = parts["robot"].n_joints
    controller = build_controller(cfg, parts, **grid.arguments("controller", len(seeds), n))
    learning = learning_rule(cfg, **grid.arguments("learning", len(seeds), n)) if grid.parameters("learning") \
        else parts["learning"]
    if grid.parameters("learning") and learning is None:
        raise ValueError("the grid sweeps learning.* but learning=fixed: this run has no rule")
    log.info("%s: a grid of %d cells x %d seeds in one batch (%s), %.3g s at dt=%g, output %s", controller,
             len(grid), len(seeds), ", ".join(grid.keys), settings.duration, settings.dt, out_dir)
    amounts = grid.arguments("perturbation", len(seeds), n)  # the plant's swept amounts, (B,) each

    def plant_for(seed_values):
        return parts["plant_for"](seed_values, **amounts)

    output = run_grid(plant_for, parts["reference"], controller, settings, parts["q0"], seeds, grid,
                      network_factory=parts["network_factory"], learning=learning,
                      record_every=record_every(cfg, settings.num_samples), metrics=parts["metrics"](),
                      progress=Progress(f"grid of {len(grid)}", settings.duration), stop=stop)
    name = cfg.controller._target_.rsplit(".", 1)[-1]
    cells = [{"cell": c, "values": grid.label(c), **doc} for c, doc in enumerate(output.cells)]
    document = {"controller": name, "grid": {k: [cell[i] for cell in grid.cells] for i, k in enumerate(grid.keys)},
                "num_cells": len(grid), "seeds_per_cell": len(seeds), "cell_of_seed": grid.cell_of_seeds(len(seeds)),
                "wall_time_s": output.result.wall_time_s, "execution": cells[0]["execution"], "cells": cells}
    write_json(out_dir / "metrics.json", document)
    rows = [job_row(str(c), {k: str(v) for k, v in grid.label(c).items()}, doc) for c, doc in enumerate(output.cells)]
    _, md = write_summary(out_dir, rows, rows_are="cells of one batch")
    figures = {p.stem: p for p in sweep_figures(rows, out_dir)} if cfg.figures else {}
    log_cells(cfg, out_dir, name, grid, output.cells, figures, len(seeds), n)
    write_json(out_dir / "run_info.json", run_info(cfg, seeds, document["execution"]))
    if output.result.interrupted:  # the caller says it stopped, and after how many samples
        return document
    diverged = sum(doc["diverged"] for doc in output.cells)
    log.info("grid of %d cells: summary %s; diverged %d/%d seeds, %.1f s wall", len(grid), md, diverged,
             len(grid) * len(seeds), output.result.wall_time_s)
    for cell in cells:
        warn_if_seeds_lost(cell, f"cell {cell['cell']} ({', '.join(f'{k}={v}' for k, v in cell['values'].items())})")
    return document


def log_cells(cfg: DictConfig, out_dir, controller: str, grid, cells: list[dict], figures: dict, seeds: int,
              n: int) -> None:
    """A grid in TensorBoard: each cell a session of the HParams dashboard (its swept values and its
    final metrics, in ``tensorboard/cell<c>``), the sweep figures in the first (``logger=none``:
    nothing). The scalars over time are a single run's: a cell's are in ``metrics.json``."""
    for c, doc in enumerate(cells):
        logger = build_logger(cfg, out_dir / "tensorboard" / f"cell{c}")
        if logger is None:
            return
        try:
            logger.start(0, seeds, n)
            if c == 0 and figures:
                logger.log_figures(figures)
            logger.log_hparams({"controller": controller, "num_seeds": seeds, **grid.label(c)},
                               headline_metrics(doc))
        finally:
            logger.close()


@hydra.main(version_base="1.3", config_path="../configs", config_name="run")
def main(cfg: DictConfig) -> float | None:
    """The run (or its grid); returns ``objective``'s value for a sweeper (None for a grid or a dry run)."""
    with Interrupts() as interrupts:  # SIGINT / SIGTERM: stop at a sample boundary, keep what was done
        if dry_run(cfg):  # debug=dry: the resolved config, nothing run
            return None
        document = guarded(lambda: resumed(cfg) or run(cfg, interrupts))  # resume=true: a complete job is skipped
    if document is None:  # a failed job of a multirun: the worst value for a sweeper that minimises
        return math.inf
    documents = document.get("cells", [document])  # a grid's cells, each a run's metrics
    exit_if_interrupted(interrupts, documents)
    exit_if_all_diverged(documents)
    if "cells" in document:  # a grid has a value per cell (its summary), no single objective
        return None
    value = guarded(lambda: objective(document, cfg.objective))  # what a sweeper (Optuna's) minimises
    return math.inf if value is None else value


if __name__ == "__main__":
    preflight("run")
    run_and_exit(main)
