# TensorBoard event files in the run directory: tracking/..., control/..., network/... scalars
# (mean, 5-95% band, a few seeds), the figures, and hparams for the HParams dashboard.
defaults:
  - logger_schema
  - _self_

_target_: neurosmc.loggers.TensorBoardLogger
_partial_: true
# every: log every k-th control sample; seeds_shown: the seeds drawn one by one beside the band;
# csv: true: the same scalars in scalars.csv too (a row per logged sample, for pandas).
# The numbers are TensorBoardLogger's defaults (--cfg job prints them).
