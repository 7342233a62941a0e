"""The paper reproduction: Tables 1-2 (SMC against neuro-SMC) and Figures 4-7.

    python experiments/reproduce.py                 # 32 seeds, 10 s, the paper's gains
    python experiments/reproduce.py sim.num_seeds=8 robot=three_link_point_masses

Writes tables.md, paired.md / paired.csv (the two on the same seeds: per-seed ratios with bootstrap
CIs, signed-rank tests, the fraction of seeds where neuro-SMC is better) and paired.png, metrics.json
({"smc", "nsmc", "paired", "paper"}), run_info.json and fig4..fig7 PNGs to the Hydra run directory,
TensorBoard events of each half into its tensorboard/smc and tensorboard/nsmc (``logger=none`` to
skip), and prints the tables. The configured controller is any law with a network (neuro-SMC by
default): its SMC half runs it at learning rate 0 (``compare: true`` in configs/reproduce.yaml).
"""

from __future__ import annotations  # noqa: I001 (startup first, below)

import startup  # noqa: F401 - first: Ctrl-C while torch and Hydra load is one line

import hydra
from omegaconf import DictConfig

from lifecycle import (Interrupts, dry_run, execute, exit_if_all_diverged, exit_if_interrupted, guarded,
                                   preflight, resumed, run_and_exit, runs_of)
from neurosmc.run import ConfigError


def reproduction(cfg: DictConfig, stop=None) -> dict:
    """The comparison (its tables, Figures 4-7); ``compare=false`` is run.py's job, refused here."""
    if not cfg.compare:
        raise ConfigError("reproduce.py runs the comparison (compare=true); experiments/run.py runs one "
                          "configuration (compare=false)")
    return execute(cfg, stop)


@hydra.main(version_base="1.3", config_path="../configs", config_name="reproduce")
def main(cfg: DictConfig) -> None:
    with Interrupts() as interrupts:  # SIGINT / SIGTERM: stop at a sample boundary, keep what was done
        if dry_run(cfg):  # debug=dry: the resolved config, nothing run
            return None
        document = guarded(lambda: resumed(cfg) or reproduction(cfg, interrupts))  # resume=true: complete, skipped
    if document is not None:
        exit_if_interrupted(interrupts, runs_of(document))
        exit_if_all_diverged(runs_of(document))


if __name__ == "__main__":
    preflight("reproduce")
    run_and_exit(main)
