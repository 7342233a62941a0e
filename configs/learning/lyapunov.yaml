# Eq. (35), the law of the paper's stability proof: dW/dt = Gamma lam Kc psi s^T, through the network's own VJP,
# discretised over the control sample (driven by s, no momentum).
defaults:
  - lyapunov_schema
  - _self_

_target_: neurosmc.learning.LyapunovLearning
# gamma: Gamma >= 0 (0: the network stays at its initial weights, as learning=fixed)
dt: ${sim.dt}     # the control period the law is discretised over
