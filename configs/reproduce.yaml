# The paper reproduction: SMC and neuro-SMC with the same gains (controller.*) on the same seeds.
defaults:
  - run
  - _self_

hydra:
  run:
    dir: outputs/reproduce/${now:%Y-%m-%d_%H-%M-%S}
