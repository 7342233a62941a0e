"""How each layout of run saves its tables and figures (:meth:`neurosmc.run.Report.save` writes
metrics.json before and run_info.json after these)."""

from __future__ import annotations

from pathlib import Path

from neurosmc.plots import animate_arm, figure_compensation, figure_desired_trajectory, figure_tracking
from neurosmc.plots.jobs import FigureJob, side_by_side


def _logged(logger, figures: dict, values: dict, document: dict) -> None:
    """A logger's figures and its HParams session (``values`` against the run's final metrics)."""
    from neurosmc.run.report import headline_metrics

    if logger is not None:
        logger.log_figures(figures)
        logger.log_hparams(values, headline_metrics(document))


def save_single(report, out_dir: Path, loggers: dict, hparams: dict) -> dict[str, Path]:
    """tracking.png, compensation.png (with a network), arm.gif (``animation``)."""
    spec, part = report.spec, report.slices[0]
    figures: dict[str, Path] = {}
    title = f"{spec.label} (seed {spec.seeds[0]})"
    if spec.figures and not report.interrupted:
        figures["tracking"] = figure_tracking(part.recording, title, out_dir / "tracking.png")
        if "q_n" in part.recording:
            figures["compensation"] = figure_compensation(part.recording, out_dir / "compensation.png")
        if spec.animation:
            animate_arm(spec.robot, [(title, part.recording)], out_dir / "arm.gif")
    document = report.document()
    _logged(loggers.get(part.label), figures, {"controller": spec.label, "num_seeds": len(spec.seeds), **hparams},
            document)
    return figures


def save_comparison(report, out_dir: Path, loggers: dict, hparams: dict) -> dict[str, Path]:
    """tables.md, paired.md / paired.csv, Figures 4-7 (fig4_trajectory.png, fig5_smc.png,
    fig6_nsmc.png, fig7_compensation.png), paired.png and arm.gif (``animation``)."""
    from neurosmc.plots.paired import figure_paired

    spec, smc, nsmc = report.spec, report["smc"], report["nsmc"]
    report.write_tables(out_dir)
    paths: dict[str, Path] = {}
    if spec.figures and not report.interrupted:
        jobs = {
            "fig5_smc": FigureJob(figure_tracking, smc.recording, "Fig. 5: sliding mode control",
                                  path=out_dir / "fig5_smc.png"),
            "fig6_nsmc": FigureJob(figure_tracking, nsmc.recording, "Fig. 6: neuro-sliding mode control",
                                   path=out_dir / "fig6_nsmc.png"),
            "fig4_trajectory": FigureJob(figure_desired_trajectory, spec.robot, spec.q0, report.reference.position,
                                         path=out_dir / "fig4_trajectory.png"),
            "fig7_compensation": FigureJob(figure_compensation, nsmc.recording, path=out_dir / "fig7_compensation.png"),
            "paired": FigureJob(figure_paired, smc.metrics["rms_cartesian_error"]["per_seed"],
                                nsmc.metrics["rms_cartesian_error"]["per_seed"], path=out_dir / "paired.png"),
        }
        if spec.animation:
            jobs["arm"] = FigureJob(animate_arm, spec.robot, [("SMC", smc.recording), ("neuro-SMC", nsmc.recording)],
                                    path=out_dir / "arm.gif")
        paths = side_by_side(jobs)
    halves = {"smc": ("fig4_trajectory", "fig5_smc"), "nsmc": ("fig6_nsmc", "fig7_compensation")}
    for half, names in halves.items():
        _logged(loggers.get(half), {name: paths[name] for name in names if name in paths},
                {"controller": half, "num_seeds": len(spec.seeds), **hparams}, report[half].metrics)
    return paths


def save_grid(report, out_dir: Path, loggers: dict, hparams: dict) -> dict[str, Path]:
    """summary.csv / summary.md (a row per cell), sweep_<key>.png per swept key, and each cell a
    session of TensorBoard's HParams dashboard (``tensorboard/cell<c>``; the sweep figures in the
    first). The scalars over time are a single run's: a cell's are in metrics.json."""
    from neurosmc.metrics.sweep import job_row, write_summary
    from neurosmc.plots.sweep import sweep_figures

    spec = report.spec
    first = spec.grid.first  # (a shard's cells numbered as in the whole grid)
    rows = [job_row(str(first + c), {k: str(v) for k, v in part.values.items()}, part.metrics)
            for c, part in enumerate(report.slices)]
    write_summary(out_dir, rows, rows_are="cells of one batch")
    figures = {p.stem: p for p in sweep_figures(rows, out_dir)} if spec.figures else {}
    if spec.logger is not None:
        for c, part in enumerate(report.slices):
            logger = spec.logger(out_dir / "tensorboard" / f"cell{first + c}")
            try:
                logger.start(0, len(spec.seeds), spec.robot.n_joints)
                _logged(logger, figures if c == 0 else {}, {"controller": spec.label, "num_seeds": len(spec.seeds),
                                                            **hparams, **part.values}, part.metrics)
            finally:
                logger.close()
    return figures


SAVERS = {"single": save_single, "comparison": save_comparison, "grid": save_grid}
