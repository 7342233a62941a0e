"""One configuration over B seeds: metrics.json and figures in the Hydra run directory.

    python experiments/run.py controller=smc sim.num_seeds=8 sim.duration=2
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig
from wiring import build_components, guarded, log, run_dir, run_info, write_json

from neurosmc.experiment import run_configuration
from neurosmc.plots import figure_compensation, figure_tracking
from neurosmc.progress import Progress


def run(cfg: DictConfig) -> dict:
    """Run the configuration; returns the metrics document (also written to metrics.json)."""
    out_dir = run_dir()
    parts = build_components(cfg)
    controller = hydra.utils.instantiate(cfg.controller)
    settings, seeds = parts["settings"], parts["seeds"]
    log.info("%s on %d seeds, %.3g s at dt=%g, output %s", controller, len(seeds), settings.duration,
             settings.dt, out_dir)
    output = run_configuration(
        parts["plant_for"](seeds), parts["reference"], controller, settings, parts["q0"], seeds,
        network_factory=parts["network_factory"], learning=parts["learning"], record_every=int(cfg.record_every),
        progress=Progress(type(controller).__name__, settings.duration),
    )
    document = {"controller": cfg.controller._target_.rsplit(".", 1)[-1], **output.metrics}
    write_json(out_dir / "run_info.json", run_info(cfg))
    write_json(out_dir / "metrics.json", document)  # before the figures: a finished run keeps its numbers
    if cfg.figures:
        figure_tracking(output.recording, f"{document['controller']} (seed {seeds[0]})", out_dir / "tracking.png")
        if "q_n" in output.recording:
            figure_compensation(output.recording, out_dir / "compensation.png")
    rms = document["rms_joint_error"]["mean"]
    shown = [f"{x:.3g}" if x is not None else "n/a" for x in rms] if isinstance(rms, list) else "n/a"
    log.info("RMS joint error %s rad, diverged %d/%d, %.1f s wall", shown, document["diverged"],
             document["num_seeds"], document["wall_time_s"])
    return document


@hydra.main(version_base="1.3", config_path="../configs", config_name="run")
def main(cfg: DictConfig) -> float | None:
    document = guarded(lambda: run(cfg))
    cart = document.get("rms_cartesian_error", {}).get("mean")
    return cart  # the swept metric for Hydra multirun


if __name__ == "__main__":
    main()
