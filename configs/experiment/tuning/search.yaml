# @package _global_
# What every architecture's tuning shares (included by rbf_like.yaml, gaussian_rbf.yaml, mlp.yaml): Hydra's
# Optuna sweeper (TPE, seeded) minimising run.py's objective, the Cartesian RMS error over the tuning seeds
# (inf where a seed diverged), on the nominal plant at the paper's gains. The held-out evaluation is
# experiments/tune.py's.
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - override /logger: none

seed: 0            # the tuning seeds 0 .. num_seeds - 1 (tune.py evaluates on others)
sim:
  num_seeds: 8
figures: false
objective: rms_cartesian_error
hydra:
  sweeper:
    direction: minimize
    n_trials: 20
    n_jobs: 1
    sampler:
      seed: 0
