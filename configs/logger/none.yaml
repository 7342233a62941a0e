# No dashboard: metrics.json and the figures only.
defaults:
  - logger_schema
  - _self_

_target_: null
