# Study 8, tuning: for each architecture, Hydra's Optuna sweeper tunes eta', alpha and the hidden width on
# the tuning seeds (configs/experiment/tuning/<architecture>.yaml, run.py's objective), then the default and
# the tuned setting run on held-out seeds and are compared seed by seed:
#   python experiments/tune.py
#   python experiments/tune.py trials=5 'architectures=[rbf_like]' 'overrides=["sim.duration=2"]'
defaults:
  - tune_schema
  - _self_

architectures: [rbf_like, gaussian_rbf, mlp]   # each a file configs/experiment/tuning/<name>.yaml
trials: 20             # Optuna trials per architecture (hydra.sweeper.n_trials)
tuning_seeds: 8        # the search's seeds: 0 .. tuning_seeds - 1
held_out:              # the evaluation seeds, disjoint from the tuning seeds
  seed: 1000
  num_seeds: 32
overrides: []          # given to every run, search and evaluation alike (e.g. ["sim.duration=2"]; not the seeds)
findings: null         # a directory tuning.md / .csv / .png are also copied into (docs/findings/tuning)

hydra:
  run:
    dir: outputs/tune/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
  job_logging:
    handlers:
      file:
        delay: true
