# Lewis, Yesildirek & Liu 1996's tuning laws: dW = F sigma r^T - F sigma' V^T x r^T - kappa F |r| W,
# dV = G x (sigma'^T W r)^T - kappa G |r| V, through the network's own VJP (and a JVP for the Taylor term),
# discretised over the control sample; r the surface weighed by the gain q_n enters tau through.
defaults:
  - lewis_schema
  - _self_

_target_: neurosmc.learning.LewisLearning
# output_rate: F > 0 (the output layer); hidden_rate: G > 0 (the inner layers); kappa >= 0 (e-modification).
dt: ${sim.dt}     # the control period the laws are discretised over
