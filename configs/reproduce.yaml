# The paper reproduction: SMC and neuro-SMC with the same gains (controller.*) on the same seeds.
defaults:
  - run
  - _self_

animation: true             # arm.gif: SMC and neuro-SMC side by side following the circle (with figures=true)

hydra:
  run:
    dir: outputs/reproduce/${now:%Y-%m-%d_%H-%M-%S}
