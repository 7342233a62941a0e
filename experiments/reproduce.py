"""The paper reproduction: Tables 1-2 (SMC against neuro-SMC) and Figures 4-7.

    python experiments/reproduce.py                 # 32 seeds, 10 s, the paper's gains
    python experiments/reproduce.py sim.num_seeds=8 robot=three_link_point_masses

Writes tables.md, paired.md / paired.csv (the two on the same seeds: per-seed ratios with bootstrap
CIs, signed-rank tests, the fraction of seeds where neuro-SMC is better) and paired.png, metrics.json
({"smc", "nsmc", "paired", "paper"}), run_info.json and fig4..fig7 PNGs to
the Hydra run directory, TensorBoard events of each half into its tensorboard/smc and
tensorboard/nsmc (``logger=none`` to skip), and prints the tables.
"""

from __future__ import annotations  # noqa: I001 (experiments.startup first, below)

import experiments.startup  # noqa: F401 - first: Ctrl-C while torch and Hydra load is one line
import functools

import hydra
from omegaconf import DictConfig

from experiments.wiring import (
    ConfigError,
    FigureJob,
    build_controller,
    Interrupts,
    build_logger,
    dry_run,
    exit_if_all_diverged,
    exit_if_interrupted,
    guarded,
    headline_metrics,
    job_overrides,
    log,
    preflight,
    prepare,
    record_every,
    resumed,
    run_dir,
    run_and_exit,
    run_info,
    side_by_side,
    warn_if_seeds_lost,
    write_json,
    write_text,
)
from neurosmc.experiment import run_comparison
from neurosmc.metrics.paired import paired_tables, write_paired
from neurosmc.metrics.tables import comparison_tables
from neurosmc.paper import paper_values
from neurosmc.plots import animate_arm, figure_compensation, figure_desired_trajectory, figure_tracking
from neurosmc.plots.paired import figure_paired
from neurosmc.progress import Progress


def comparison_controller(cfg: DictConfig, parts: dict):
    """The configured controller (neuro-SMC by default, or any law with a network: a user's variant,
    ``controller=torque_nn``): its SMC half runs it at learning rate 0, its neuro-SMC half learns. A
    controller without a network has no such pair and is refused (run.py runs it alone)."""
    controller = build_controller(cfg, parts)
    if not controller.uses_network:
        raise ConfigError(f"reproduce.py compares a neuro-SMC law's SMC half (learning rate 0) with its learning "
                          f"half, and {type(controller).__name__} (controller._target_={cfg.controller._target_}) "
                          "uses no network: experiments/run.py runs it on its own")
    return controller


def reproduce(cfg: DictConfig, stop=None) -> dict:
    out_dir = run_dir()
    parts, controller = prepare(cfg, comparison_controller)  # built and checked before the loggers write a file
    settings, seeds = parts["settings"], parts["seeds"]
    log.info("SMC and neuro-SMC on %d seeds each (one batch of %d), %.3g s, output %s", len(seeds),
             2 * len(seeds), settings.duration, out_dir)
    loggers = {half: build_logger(cfg, out_dir / "tensorboard" / half) for half in ("smc", "nsmc")}
    try:
        smc, nsmc = run_comparison(
            parts["plant_for"], parts["reference"], controller, settings, parts["q0"], seeds,
            parts["network_factory"], parts["learning"], record_every=record_every(cfg, settings.num_samples),
            progress_for=functools.partial(Progress, duration=settings.duration),
            smc_observers=[loggers["smc"]] if loggers["smc"] else [],
            nsmc_observers=[loggers["nsmc"]] if loggers["nsmc"] else [], metrics=parts["metrics"](), stop=stop,
        )
        tables = comparison_tables(smc.metrics, nsmc.metrics)
        paired = paired_tables(smc.metrics, nsmc.metrics)  # the same seeds: per-seed ratios and tests
        document = {"smc": smc.metrics, "nsmc": nsmc.metrics, "paired": paired, "paper": paper_values()}
        write_json(out_dir / "metrics.json", document)  # before the figures: a finished run keeps its numbers
        write_text(out_dir / "tables.md", tables)
        paired_md = write_paired(out_dir, paired)
        figures = {"smc": {}, "nsmc": {}}
        if cfg.figures and not smc.result.interrupted:  # a stopped run exits at once, its metrics written
            jobs = {
                "fig5_smc": FigureJob(figure_tracking, smc.recording, "Fig. 5: sliding mode control",
                                      path=out_dir / "fig5_smc.png"),
                "fig6_nsmc": FigureJob(figure_tracking, nsmc.recording, "Fig. 6: neuro-sliding mode control",
                                       path=out_dir / "fig6_nsmc.png"),
                "fig4_trajectory": FigureJob(figure_desired_trajectory, parts["robot"], parts["q0"],
                                             parts["reference"].position, path=out_dir / "fig4_trajectory.png"),
                "fig7_compensation": FigureJob(figure_compensation, nsmc.recording,
                                               path=out_dir / "fig7_compensation.png"),
                "paired": FigureJob(figure_paired, smc.metrics["rms_cartesian_error"]["per_seed"],
                                    nsmc.metrics["rms_cartesian_error"]["per_seed"], path=out_dir / "paired.png"),
            }
            if cfg.animation:
                jobs["arm"] = FigureJob(animate_arm, parts["robot"], [("SMC", smc.recording), ("neuro-SMC",
                                        nsmc.recording)], path=out_dir / "arm.gif")
            paths = side_by_side(jobs)
            figures["smc"] = {name: paths[name] for name in ("fig4_trajectory", "fig5_smc")}
            figures["nsmc"] = {name: paths[name] for name in ("fig6_nsmc", "fig7_compensation")}
        for half, logger in loggers.items():
            if logger is not None:
                logger.log_figures(figures[half])
                logger.log_hparams({"controller": half, "num_seeds": len(seeds), **job_overrides()},
                                   headline_metrics(document[half]))
    finally:
        for logger in loggers.values():
            if logger is not None:
                logger.close()
    write_json(out_dir / "run_info.json", run_info(cfg, seeds, smc.metrics["execution"]))  # last: the run is complete
    if smc.result.interrupted:  # no tables that read like a finished run: the caller says it stopped
        return document
    print(tables)
    print(paired_md)
    print(f"Written to {out_dir}")
    warn_if_seeds_lost(smc.metrics, "SMC")
    warn_if_seeds_lost(nsmc.metrics, "neuro-SMC")
    return document


@hydra.main(version_base="1.3", config_path="../configs", config_name="reproduce")
def main(cfg: DictConfig) -> None:
    with Interrupts() as interrupts:  # SIGINT / SIGTERM: stop at a sample boundary, keep what was done
        if dry_run(cfg):  # debug=dry: the resolved config, nothing run
            return None
        document = guarded(lambda: resumed(cfg) or reproduce(cfg, interrupts))  # resume=true: complete, skipped
    if document is not None:
        exit_if_interrupted(interrupts, [document["smc"], document["nsmc"]])
        exit_if_all_diverged([document["smc"], document["nsmc"]])


if __name__ == "__main__":
    preflight("reproduce")
    run_and_exit(main)
