# @package _global_
# Each seed its own arm: the model-error mix of perturbation=uncertain (masses, payloads, one picked up
# during the run, friction, sensor noise), the controllers' models left nominal.
defaults:
  - override /perturbation: uncertain
