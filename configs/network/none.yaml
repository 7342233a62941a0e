# No network: the controller runs without q_n (controller=nsmc is then eq. (17), SMC, through the same code).
defaults:
  - none_schema
  - _self_

_target_: null
