# Tuning: for each study, Hydra's Optuna sweeper tunes its search space on the tuning seeds
# (configs/experiment/tuning/<study>.yaml: an architecture's eta', alpha and width, or a controller's gains;
# run.py's objective), then the default and the tuned setting run on held-out seeds, compared seed by seed:
#   python experiments/tune.py
#   python experiments/tune.py trials=5 'studies=[rbf_like]' 'overrides=["sim.duration=2"]'
#   python experiments/tune.py 'studies=[smc,super_twisting]' tuned_variants=baselines   (the baselines study)
#   python experiments/tune.py 'studies=[smc]' trials=24 workers=4   (4 searches at once on one shared study)
defaults:
  - tune_schema
  - _self_

studies: [rbf_like, gaussian_rbf, mlp]   # each a file configs/experiment/tuning/<name>.yaml
trials: 20             # Optuna trials per architecture (hydra.sweeper.n_trials)
workers: 1             # N > 1: N searches at once, each its share of the trials, on one Optuna study in a SQLite
                       # file (<out>/<study>/search/study.db); worker i samples with seed i, so they do not repeat
tuning_seeds: 8        # the search's seeds: 0 .. tuning_seeds - 1
held_out:              # the evaluation seeds, disjoint from the tuning seeds
  seed: 1000
  num_seeds: 32
overrides: []          # given to every run, search and evaluation alike (e.g. ["sim.duration=2"]; not the seeds)
findings: null         # a directory tuning.md / .csv / .png are also copied into (docs/findings/tuning)
tuned_variants: null   # a directory of configs/variant/ holding <study>.yaml: <study>_tuned.yaml written there

hydra:
  run:
    dir: outputs/tune/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
  job_logging:
    handlers:
      file:
        delay: true
