# The paper reproduction: SMC and neuro-SMC with the same gains (controller.*) on the same seeds.
defaults:
  - run
  - _self_

compare: true               # the controller's SMC half (learning rate 0) beside its learning half, on the same seeds
animation: true             # arm.gif: SMC and neuro-SMC side by side following the circle (with figures=true)

hydra:
  run:
    dir: outputs/reproduce/${now:%Y-%m-%d_%H-%M-%S}
